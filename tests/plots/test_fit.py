"""The pictures a person checks: what each one must show, asserted on the figure objects
(the builders plot_* save) and on the files written."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ujtool
from ujtool.fit.problem import Scores
from ujtool.plots import plot_diagnose
from ujtool.plots.fit import break_at_gaps, screening_figure, step_figure

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _axes(fig) -> dict:
    return {ax.get_label(): ax for ax in fig.axes}


def _backbones(ax) -> list:
    return [line for line in ax.get_lines() if line.get_gid() == "backbone"]


def _s_bend(prototype: ujtool.Robot, degrees: float = 3.45) -> ujtool.Shape:
    """The prototype bent into an S in the y-z plane (first half one way, second half back):
    straight seen in x-z, 25 mm of lateral excursion in y (the issue's example)."""
    shape = ujtool.estimate(prototype, {"p0": 0.0})
    n = prototype.n_joints
    q = np.zeros(2 * n)
    q[0:n:2], q[n::2] = np.radians(degrees), -np.radians(degrees)  # alpha of each half
    return dataclasses.replace(shape, equilibrium=dataclasses.replace(shape.equilibrium,
                                                                      joint_angles=q))


# --- plot_diagnose ---------------------------------------------------------------------------

def _scores(samples, tip) -> Scores:
    return Scores(np.asarray(samples), np.asarray(tip, dtype=float), 0.5,
                  np.linspace(10, 160, 10), np.linspace(0.1, 2.0, 10))


def _report() -> SimpleNamespace:
    # held-out blocks 40-47 and 48-55 touch; 72-79 stands apart; given out of order
    samples = np.r_[72:80, 40:56]
    rng = np.random.default_rng(0)
    first = SimpleNamespace(
        screened={"dead_band": 7e3, "payload": 2.3e3, "gravity": 2.2e3, "backlash": 300.0,
                  "stiffness_gradient": 8e3, "link_length": 16.0, "pretension": 0.0},
        accepted=SimpleNamespace(name="dead_band"),
        before=_scores(samples, rng.uniform(1, 4, samples.size)),
        after=_scores(samples, rng.uniform(0.2, 0.9, samples.size)))
    last = SimpleNamespace(screened={"gravity": 489.0, "payload": 101.0,
                                     "stiffness_gradient": 1.3e4},
                           accepted=None, before=first.after, after=None)
    return SimpleNamespace(steps=[first, last])


def test_the_screening_legend_hides_no_bar():
    fig = screening_figure(_report().steps)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (ax,) = fig.axes
    legend = ax.get_legend().get_window_extent(renderer)
    bars = [patch for patch in ax.patches if patch.get_width() > 0]
    assert len(bars) == 6 + 3      # a bar only for a candidate screened, with its score
    assert sorted(b.get_width() for b in bars) == sorted(
        v for step in _report().steps for v in step.screened.values() if v > 0)
    words = sorted(t.get_text() for t in ax.texts)   # the others say why they have none
    assert words == ["in model"] + ["not tried"] * 4  # dead_band added; 4 never screened
    for bar in bars:
        assert not legend.overlaps(bar.get_window_extent(renderer))
    assert fig.bbox.contains(legend.x0, legend.y0) and fig.bbox.contains(legend.x1, legend.y1)


def test_break_at_gaps_sorts_and_breaks_only_between_blocks_that_do_not_touch():
    xs, ys = break_at_gaps(np.array([7, 5, 6, 2, 1]), np.array([70.0, 50, 60, 20, 10]))
    np.testing.assert_array_equal(xs, [1, 2, np.nan, 5, 6, 7])
    np.testing.assert_array_equal(ys, [10, 20, np.nan, 50, 60, 70])


def test_the_step_plot_breaks_its_line_between_held_out_blocks(tmp_path):
    step = _report().steps[0]
    fig = step_figure(0, step)
    tip = fig.axes[1]
    for line in tip.get_lines():
        x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
        gaps = np.flatnonzero(np.isnan(y))
        assert len(gaps) == 1, line.get_label()                    # only 55 | 72
        assert (x[gaps[0] - 1], x[gaps[0] + 1]) == (55, 72)
        assert np.all(np.diff(x[~np.isnan(x)]) > 0)                  # in sample order
        assert np.count_nonzero(np.isfinite(y)) == 24 and line.get_marker() == "."
    # the report writes both pictures
    written = plot_diagnose(tmp_path, _report())
    assert [p.name for p in written] == ["screening.png", "step1_dead_band.png"]
    assert all(p.read_bytes()[:8] == PNG for p in written)


