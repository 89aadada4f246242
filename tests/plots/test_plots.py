"""The pictures a person checks: what each one must show, asserted on the figure objects
(the builders plot_* save) and on the files written."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from mpl_toolkits.mplot3d.axes3d import Axes3D

import ujtool
from ujtool.fit.problem import Scores
from ujtool.plots import plot_diagnose, plot_plan, plot_shape
from ujtool.plots.fit import break_at_gaps, screening_figure, step_figure
from ujtool.plots.runs import PLAN_TITLE, plan_figure
from ujtool.plots.shapes import shape_figure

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


# --- plot_shape -----------------------------------------------------------------------------

def test_shape_is_drawn_in_3d_beside_three_orthogonal_views(prototype, tmp_path):
    shape = ujtool.estimate(prototype, {"h1": 3.0, "p0": 1.5})
    fig = shape_figure([shape], title="t", tube_radius=7.5)
    axes = _axes(fig)
    assert {"3-D", "x-z", "y-z", "x-y"} <= set(axes)
    assert isinstance(axes["3-D"], Axes3D)
    for name in ("x-z", "y-z", "x-y"):
        ax = axes[name]
        assert ax.get_aspect() == 1.0, name                      # equal axes
        a, b = name.split("-")
        assert (ax.get_xlabel(), ax.get_ylabel()) == (f"{a} (mm)", f"{b} (mm)")
    assert "base frame" in fig.get_suptitle()
    # the file: one PNG, written atomically (nothing else left in the folder)
    out = plot_shape(tmp_path / "shape.png", [shape], title="t", tube_radius=7.5)
    assert out.read_bytes()[:8] == PNG and [p.name for p in tmp_path.iterdir()] == ["shape.png"]


def test_the_3d_view_keeps_the_tendons_with_their_tensions_and_slack_dotted(prototype):
    shape = ujtool.estimate(prototype, {"h1": 3.0, "p0": 1.5})     # h2 slack
    ax = _axes(shape_figure([shape], tube_radius=7.5))["3-D"]
    by_label = {line.get_label(): line for line in ax.get_lines()}
    assert by_label["h2 (slack)"].get_linestyle() == ":"
    assert by_label["h1 (T=1.00)"].get_linestyle() == "-"
    assert {"backbone", "joints", "tip", "p0 (T=0.50)"} <= set(by_label)
    rings = [line for line in ax.get_lines() if line.get_color() == "0.6"]
    assert len(rings) == 2 * prototype.n_joints                  # link outlines


def test_an_s_bend_that_looks_straight_in_x_z_shows_in_y_z(prototype):
    shape = _s_bend(prototype)
    bb = shape.backbone_mm
    excursion = np.ptp(bb[:, 1])
    assert excursion == pytest.approx(25, abs=1) and np.ptp(bb[:, 0]) < 1e-9  # in y-z
    fig = shape_figure([shape], tube_radius=7.5)
    fig.canvas.draw()
    axes = _axes(fig)
    for name, (a, b) in {"x-z": (0, 2), "y-z": (1, 2), "x-y": (0, 1)}.items():
        (line,) = _backbones(axes[name])
        np.testing.assert_allclose(line.get_xdata(), bb[:, a])
        np.testing.assert_allclose(line.get_ydata(), bb[:, b])
        (x0, x1), (y0, y1) = axes[name].get_xlim(), axes[name].get_ylim()
        assert x0 <= bb[:, a].min() and bb[:, a].max() <= x1, name   # all of it in view
        assert y0 <= bb[:, b].min() and bb[:, b].max() <= y1, name
    yz = _backbones(axes["y-z"])[0]
    assert np.ptp(yz.get_xdata()) == pytest.approx(excursion)      # the lateral excursion
    # equal axes: one mm is as long across as up, in pixels
    ax = axes["y-z"]
    width, height = ax.get_window_extent().width, ax.get_window_extent().height
    assert (width / np.ptp(ax.get_xlim())) == pytest.approx(height / np.ptp(ax.get_ylim()),
                                                             rel=0.02)


def test_many_shapes_are_coloured_by_sample_with_a_colour_bar(prototype):
    shapes = [dataclasses.replace(ujtool.estimate(prototype, {"p0": v}), sample=k)
              for k, v in zip((3, 10, 25, 40), (0.0, 1.0, 2.0, 3.0), strict=True)]
    fig = shape_figure(shapes)
    axes = _axes(fig)
    for name in ("3-D", "x-z", "y-z", "x-y"):
        lines = _backbones(axes[name])
        assert len(lines) == 4, name
        colours = {tuple(np.round(to_rgba(line.get_color()), 3))
                   for line in lines}
        assert len(colours) == 4, name                             # not all black
    bar = axes["colour bar"]
    assert "sample" in bar.get_xlabel()
    assert [t.get_text() for t in bar.get_xticklabels()] == ["3", "10", "25", "40"]
    # a single shape has no colour bar and a dark backbone
    one = _axes(shape_figure(shapes[:1]))
    assert "colour bar" not in one and _backbones(one["x-z"])[0].get_color() == "0.15"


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
    bars = [patch for patch in ax.patches if patch.get_height() > 0]
    assert len(bars) == 2 * 7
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


# --- plot_plan -------------------------------------------------------------------------------

def test_the_plan_has_a_title_and_three_tendons_on_one_trajectory_all_show(tmp_path):
    t = np.linspace(0, 3, 151)
    same = np.interp(t, [0, 1, 2, 3], [0, 3, 3, 0])
    plan = np.stack([same, same, same], axis=1)
    fig = plan_figure(t, plan, ["p0", "h1", "h2"], title="", limits_mm=[20, 20, 20])
    (ax,) = fig.axes
    assert ax.get_title() == PLAN_TITLE                              # a default title
    assert plan_figure(t, plan, ["p0", "h1", "h2"], title="seq.csv").axes[0].get_title() \
        == "seq.csv"
    lines = {line.get_label(): line for line in ax.get_lines()}
    tendons = [lines[k] for k in ("p0", "h1", "h2")]
    assert len({line.get_linestyle() for line in tendons}) == 3      # one dash pattern each
    widths = [line.get_linewidth() for line in tendons]
    orders = [line.get_zorder() for line in tendons]
    assert widths == sorted(widths, reverse=True) and len(set(widths)) == 3  # thinner on top
    assert orders == sorted(orders) and len(set(orders)) == 3
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legend = ax.get_legend().get_window_extent(renderer)
    assert not legend.overlaps(ax.get_window_extent(renderer))       # outside the axes
    assert fig.bbox.contains(legend.x1, legend.y1)
    out = plot_plan(tmp_path / "plan.png", t, plan, ["p0", "h1", "h2"])
    assert out.read_bytes()[:8] == PNG
