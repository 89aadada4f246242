"""`design parts`' pictures: assembly.png (its views, equal axes, the model's tendon paths,
the joint close-up) and joint.png (the cut pattern's dimensions, read against joint.dxf)."""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.text import Text
from PIL import Image

import ujtool
from ujtool.design.export import export_dxf
from ujtool.design.joint import SEAM
from ujtool.design.parts import build_design
from ujtool.design.parts_output import write_parts
from ujtool.design.pictures import (
    assembly_figure,
    close_up_joint,
    joint_figure,
    pattern_dimensions,
    placements,
)
from ujtool.io.description import tendon_way_points
from ujtool.model.kinematics import link_frames, rot_y, world_way_points

ROOT = Path(__file__).resolve().parents[2]
FAB = ROOT / "designs" / "ujtdcr-170-fab.yaml"
VIEWS = {"view-3d", "view-front", "view-side", "close-up"}
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def robot() -> ujtool.Robot:
    return ujtool.load(FAB)


@pytest.fixture(scope="module")
def design(robot):
    return build_design(robot, str(FAB))


@pytest.fixture(scope="module")
def pose(robot) -> np.ndarray:
    """A pose whose most bent joint is joint 6 (not the first, not the last)."""
    rng = np.random.default_rng(3)
    q = np.radians(rng.uniform(-4.0, 4.0, 2 * robot.n_joints))
    q[10], q[11] = math.radians(14.0), math.radians(-9.0)
    return q


@pytest.fixture(scope="module")
def figure(design, pose):
    fig = assembly_figure(design, pose)
    fig.canvas.draw()  # lay out: the transforms below are the drawn ones
    yield fig
    plt.close(fig)


def _axes(fig) -> dict:
    return {ax.get_label(): ax for ax in fig.axes if ax.get_label() in VIEWS}


def _tendon_lines(ax) -> dict:
    return {line.get_gid().split(":", 1)[1]: line for line in ax.get_lines()
            if (line.get_gid() or "").startswith("tendon:")}


def _model_way_points(robot, q) -> dict[str, np.ndarray]:
    wp = world_way_points(q, robot.link_lengths, tendon_way_points(robot))
    return {t.name: wp[i][~np.isnan(wp[i]).any(axis=1)] for i, t in enumerate(robot.tendons)}


# -- the files ---------------------------------------------------------------------------------

@pytest.mark.slow
def test_design_parts_writes_both_pictures_as_sensible_pngs(robot, tmp_path):
    from ujtool.shapes.forward import estimate

    q = np.radians(estimate(robot, {"p0": 3.0}).joint_angles_deg)
    written, _ = write_parts(robot, tmp_path / "parts", str(FAB), joint_angles=q)
    names = [p.name for p, _ in written]
    assert names.index("joint.png") == names.index("joint.svg") + 1
    assert "assembly.png" in names
    for name, (min_w, min_h) in {"assembly.png": (1000, 600), "joint.png": (1000, 400)}.items():
        path = tmp_path / "parts" / name
        assert path.read_bytes()[:8] == PNG
        assert path.stat().st_size > 30_000, name  # a drawing, not an empty canvas
        with Image.open(path) as im:
            assert im.format == "PNG"
            w, h = im.size
        assert min_w <= w <= 2600 and min_h <= h <= 1400, (name, w, h)


# -- the assembly --------------------------------------------------------------------------------

def test_assembly_has_a_3d_view_two_side_views_and_a_close_up(figure):
    assert set(_axes(figure)) == VIEWS
    axes = _axes(figure)
    assert axes["view-3d"].name == "3d" and axes["close-up"].name == "3d"
    assert axes["view-front"].name == "rectilinear" and axes["view-side"].name == "rectilinear"
    assert axes["view-front"].get_xlabel() == "x (mm)"
    assert axes["view-side"].get_xlabel() == "y (mm)"
    for name, ax in axes.items():
        assert ax.collections, name  # the shaded parts
        assert len(_tendon_lines(ax)) == 3, name


def test_every_view_has_equal_axes(figure):
    axes = _axes(figure)
    scales = []
    for name in ("view-front", "view-side"):
        ax = axes[name]
        assert ax.get_aspect() == 1.0
        (x0, y0), (x1, y1) = ax.transData.transform([(0.0, 0.0), (10.0, 10.0)])
        assert (x1 - x0) == pytest.approx(y1 - y0, rel=1e-6), name
        scales.append(x1 - x0)
    assert scales[0] == pytest.approx(scales[1], rel=1e-3)  # both side views at one scale
    for name in ("view-3d", "close-up"):
        ax = axes[name]
        ranges = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
        ratio = np.asarray(ax.get_box_aspect()) / ranges
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9, err_msg=name)


def test_tendons_drawn_are_the_models_posed_way_points(figure, robot, pose):
    model = _model_way_points(robot, pose)
    axes = _axes(figure)
    lines = _tendon_lines(axes["view-3d"])
    assert set(lines) == set(model)
    for name, pts in model.items():
        assert len(pts) == 2 * robot.n_joints + 1
        np.testing.assert_allclose(np.column_stack(lines[name].get_data_3d()), pts, atol=1e-9)
    for view, axis in (("view-front", 0), ("view-side", 1)):
        for name, line in _tendon_lines(axes[view]).items():
            np.testing.assert_allclose(line.get_xdata(), model[name][:, axis], atol=1e-9)
            np.testing.assert_allclose(line.get_ydata(), model[name][:, 2], atol=1e-9)


def test_close_up_tendons_are_the_crossing_of_that_joint(figure, robot, pose):
    """Between link k-1's distal and link k's proximal way point (the model's segment across
    the joint), continued along the model's segments to the close-up's edge."""
    model = _model_way_points(robot, pose)
    k = close_up_joint(pose) - 1
    for name, line in _tendon_lines(_axes(figure)["close-up"]).items():
        drawn = np.column_stack(line.get_data_3d())
        pts = model[name]
        assert len(drawn) == 4
        np.testing.assert_allclose(drawn[1:3], pts[2 * k: 2 * k + 2], atol=1e-9)
        for end, (a, b) in ((drawn[0], (pts[2 * k], pts[2 * k - 1])),
                            (drawn[-1], (pts[2 * k + 1], pts[2 * k + 2]))):
            t = np.dot(end - a, b - a) / np.dot(b - a, b - a)
            assert 0.0 < t < 1.0
            np.testing.assert_allclose(end, a + t * (b - a), atol=1e-9)


def test_close_up_is_the_most_bent_joint_and_small(figure, robot, design, pose):
    assert close_up_joint(pose) == 6
    assert close_up_joint(np.zeros(2 * robot.n_joints)) == 1
    ax = _axes(figure)["close-up"]
    assert "joint 6" in ax.get_title()
    centre = link_frames(pose, robot.link_lengths)[1][5]
    limits = [ax.get_xlim(), ax.get_ylim(), ax.get_zlim()]
    for c, (lo, hi) in zip(centre, limits, strict=True):
        assert lo < c < hi
    whole = _axes(figure)["view-3d"]
    robot_size = max(np.ptp(whole.get_xlim()), np.ptp(whole.get_ylim()),
                     np.ptp(whole.get_zlim()))
    sizes = [hi - lo for lo, hi in limits]
    assert max(sizes) < 0.15 * robot_size
    # ... but the whole module and a little of both links: the tube's diameter, 2 x half_gap
    g = design.geometry
    assert max(sizes) >= 2 * g.face and min(sizes) >= 2 * g.r_outer * 0.9


def test_straight_assembly_shows_joint_1(design):
    fig = assembly_figure(design)
    try:
        axes = _axes(fig)
        assert "joint 1" in axes["close-up"].get_title()
        assert "straight" in fig.get_suptitle()
    finally:
        plt.close(fig)


def test_placed_links_carry_the_models_way_points(design, pose):
    """Each placed link takes its own-frame way points (the channels' ends) to where the
    model's kinematics puts them, and each module sits between its two links: R_{k-1}
    Rx(alpha_k), turned on by Ry(beta_k) into R_k."""
    robot = design.robot
    placed = placements(design, pose)
    links = [p for p in placed if p.kind == "link"]
    modules = [p for p in placed if p.kind == "joint"]
    assert len(links) == len(modules) == robot.n_joints
    local = tendon_way_points(robot)
    world = world_way_points(pose, robot.link_lengths, local)
    for k, link in enumerate(links):
        for j in (2 * k + 1, 2 * k + 2):
            np.testing.assert_allclose(local[:, j] @ link.rotation.T + link.origin,
                                       world[:, j], atol=1e-9)
        beta = pose[2 * k + 1]
        np.testing.assert_allclose(modules[k].rotation @ rot_y(beta), link.rotation, atol=1e-12)
        np.testing.assert_allclose(modules[k].origin, link.origin, atol=1e-12)


# -- the joint module's pattern ---------------------------------------------------------------

@pytest.fixture(scope="module")
def pattern(design):
    fig = joint_figure(design.geometry)
    yield fig
    plt.close(fig)


def _texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(Text) if t.get_text()]


def _dxf(geom, tmp_path: Path):
    path = tmp_path / "joint.dxf"
    export_dxf(geom, path)
    msp = ezdxf.readfile(path).modelspace()
    outline = [np.array([(x, y) for x, y, *_ in e.get_points()])
               for e in msp.query("LWPOLYLINE") if e.dxf.layer == "CUT"]
    seams = sorted(e.dxf.start[0] for e in msp.query("LINE") if e.dxf.layer == "SEAM")
    return outline, seams


def test_pattern_is_the_dxf_outline(pattern, design, tmp_path):
    outline, _ = _dxf(design.geometry, tmp_path)
    drawn = [np.column_stack(line.get_data()) for ax in pattern.axes for line in ax.get_lines()
             if line.get_gid() == "outline"]
    assert len(drawn) == len(outline) == 1
    np.testing.assert_allclose(drawn[0][:-1], outline[0], atol=1e-4)  # closed: last = first


def test_pattern_labels_circumference_and_ring_height_of_the_dxf(pattern, design, tmp_path):
    g = design.geometry
    outline, seams = _dxf(g, tmp_path)
    texts = _texts(pattern)
    circumference = math.pi * design.robot.tube.outer_diameter
    assert seams[-1] - seams[0] == pytest.approx(circumference, abs=1e-9)
    assert any("\N{GREEK SMALL LETTER PI}D" in t and f"{circumference:.2f}" in t for t in texts)
    assert f"{circumference:.2f}" == "31.42"  # the 10 mm tube
    ring = float(np.ptp(np.vstack(outline)[:, 1]))  # the DXF part's extent along the tube
    assert ring == pytest.approx(pattern_dimensions(g)["ring_height"], abs=1e-4)
    assert any("ring height" in t and f"{ring:.2f}" in t for t in texts), texts
    assert 2 * g.face / math.cos(g.bend_limit) - 2 * g.r_outer * math.sin(g.bend_limit) < ring


def test_pattern_labels_pivots_and_slots(pattern, design):
    g = design.geometry
    texts = " | ".join(_texts(pattern))
    for deg in (0, 90, 180, 270):
        u = g.r_outer * ((math.radians(deg) - SEAM) % (2 * math.pi))
        assert f"{deg}\N{DEGREE SIGN} (" in texts and f"u = {u:.2f}" in texts
    d = pattern_dimensions(g)
    # the slot widths, measured on the outline itself around the 90 deg pivot: where the
    # slot leaves the socket (the outline's crossings of z = slot_neck_z) and at its mouth
    # (the outline's highest corners)
    outline = np.vstack(g.outline())
    u90 = g.r_outer * math.pi / 2  # outline u runs from R_o * SEAM, like theta
    a, b = outline, np.roll(outline, -1, axis=0)
    z = d["slot_neck_z"]
    cross = (a[:, 1] - z) * (b[:, 1] - z) < 0
    u = a[cross, 0] + (z - a[cross, 1]) / (b[cross, 1] - a[cross, 1]) * (b[cross, 0] - a[cross, 0])
    assert u[u > u90].min() - u[u < u90].max() == pytest.approx(d["slot_width_pattern"],
                                                                 abs=0.02)
    near = np.abs(outline[:, 0] - u90) < g.r_outer * math.pi / 4
    top = outline[near & (outline[:, 1] > outline[near, 1].max() - 1e-3), 0]
    mouth = top[top > u90].min() - top[top < u90].max()
    assert mouth == pytest.approx(d["slot_mouth_pattern"], abs=0.02)
    assert f"neck slot {d['slot_width_pattern']:.2f}" in texts
    assert f"{d['slot_width_bore']:.2f} at the bore" in texts
    assert f"{2 * g.neck_half_width:.2f} neck" in texts
    assert f"slot mouth {d['slot_mouth_pattern']:.2f}" in texts
    assert f"web {g.socket_web_realized:.2f}" in texts
