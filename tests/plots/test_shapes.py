"""The pictures a person checks: what each one must show, asserted on the figure objects
(the builders plot_* save) and on the files written."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from mpl_toolkits.mplot3d.axes3d import Axes3D

import ujtool
from ujtool.plots import plot_shape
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


