"""The pictures a person checks: what each one must show, asserted on the figure objects
(the builders plot_* save) and on the files written."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ujtool
from ujtool.plots import plot_plan
from ujtool.plots.runs import PLAN_TITLE, plan_figure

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
