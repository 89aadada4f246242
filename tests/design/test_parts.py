"""`design parts`: meshes, closed forms, the mechanical stop, the flat pattern, channels."""

from __future__ import annotations

import math

import ezdxf
import manifold3d as mf
import numpy as np
import pytest

import ujtool
from tests.support.design import (
    PROTOTYPE,
    bore_routed,
    link_volume_estimate,
    module_volume_estimate,
)
from ujtool.design.joint import SEAM
from ujtool.design.parts import build_design, pose_assembly
from ujtool.errors import DescriptionError
from ujtool.io.description import tendon_way_points
from ujtool.model.kinematics import rot_x, rot_y


@pytest.fixture(scope="module")
def robot() -> ujtool.Robot:
    return bore_routed()


@pytest.fixture(scope="module")
def design(robot):
    return build_design(robot, "bore-routed prototype")


def _pose(solid: mf.Manifold, rot: np.ndarray) -> mf.Manifold:
    return solid.transform(np.column_stack([rot, np.zeros(3)]))


def test_every_part_is_one_watertight_body_with_its_genus(design):
    m = len(design.robot.tendons)
    assert design.joint.solid.genus() == 1  # a ring; the keyholes open onto its edges
    assert len(design.joint.solid.decompose()) == 1
    for part in [design.base, *design.links]:
        assert part.solid.status() == mf.Error.NoError
        assert len(part.solid.decompose()) == 1
        # a tube ring plus one through-hole per tendon channel
        assert part.solid.genus() == 1 + m, part.name
        from ujtool.design.export import to_trimesh
        assert to_trimesh(part.solid).is_watertight


def test_volumes_match_closed_forms(design):
    assert design.joint.volume_mm3 == pytest.approx(module_volume_estimate(design.geometry),
                                                    rel=0.02)
    r = design.robot.manufacturing.tendon_channel_diameter / 2
    for spec, part in zip(design.specs, [design.base] + [design.links[i] for i in
                                                          design.link_of], strict=True):
        assert part.volume_mm3 == pytest.approx(link_volume_estimate(spec, design.geometry, r),
                                                rel=0.02), spec.name


@pytest.mark.parametrize("axis", ["x", "y"])
def test_bend_limit_is_a_mechanical_stop(design, axis):
    lam = math.radians(design.robot.joint.bend_limit)
    module = design.joint.solid
    if axis == "x":  # module turns about x against the proximal link (the base here)
        fixed, moving, turn = design.base.solid, module, rot_x
    else:  # distal link turns about the module's y
        fixed, moving, turn = module, design.links[design.link_of[0]].solid, rot_y
    for sign in (1, -1):
        below = (fixed ^ _pose(moving, turn(sign * (lam - math.radians(0.5))))).volume()
        past = (fixed ^ _pose(moving, turn(sign * (lam + math.radians(1.0))))).volume()
        assert below == 0.0
        assert past > 1e-3
    assert math.degrees(design.findings.bend_limit) == pytest.approx(
        design.robot.joint.bend_limit, abs=0.05)


def test_dxf_reloads_and_wraps_onto_the_solids_cut_edges(design, tmp_path):
    from ujtool.design.export import export_dxf, to_trimesh

    g = design.geometry
    export_dxf(g, tmp_path / "joint.dxf")
    doc = ezdxf.readfile(tmp_path / "joint.dxf")
    assert doc.units == ezdxf.units.MM
    outlines = [e for e in doc.modelspace() if e.dxftype() == "LWPOLYLINE"]
    assert outlines and all(e.closed and e.dxf.layer == "CUT" for e in outlines)
    def wrap(pts: np.ndarray) -> np.ndarray:
        theta = pts[:, 0] / g.r_outer + SEAM
        return np.column_stack([g.r_outer * np.cos(theta), g.r_outer * np.sin(theta),
                                pts[:, 1]])

    circumference = 2 * math.pi * g.r_outer
    vertices, dense = [], []
    for e in outlines:
        loop = np.array(e.get_points("xy"))
        vertices.append(loop)
        for a, b in zip(loop, np.roll(loop, -1, axis=0), strict=True):
            if abs(a[0] - b[0]) < 1e-9 and min(abs(a[0]), abs(a[0] - circumference)) < 1e-6:
                continue  # a seam edge: joined by the rotary axis, not cut
            dense.append(a + (b - a) * np.linspace(0, 1, 50)[:, None])
    wrapped, wrapped_dense = wrap(np.vstack(vertices)), wrap(np.vstack(dense))
    mesh = to_trimesh(design.joint.solid)
    v = mesh.vertices
    on_outer = np.abs(np.hypot(v[:, 0], v[:, 1]) - g.r_outer) < 1e-3
    # the solid's cut edges: the outer-surface ends of the cut faces, which run through the
    # wall (their corners at different radii); faces of the outer surface span none. Face
    # normals would not tell them apart: the outer surface may be triangulated in slivers
    radii = np.hypot(v[:, 0], v[:, 1])[mesh.faces]
    through = np.ptp(radii, axis=1) > 0.1 * (g.r_outer - g.r_inner)
    corners = np.unique(mesh.faces[through])
    edge_pts = v[corners[on_outer[corners]]]
    # the solid is wrapped in two halves joined at SEAM + pi; their union leaves sub-micron
    # steps there and at the seam which this face-normal test would count as cuts
    az = np.mod(np.arctan2(edge_pts[:, 1], edge_pts[:, 0]) - SEAM + math.pi / 2,
                math.pi) - math.pi / 2  # from the nearer of SEAM and SEAM + pi
    edge_pts = edge_pts[np.abs(az) > math.radians(0.5)]
    az = np.mod(np.arctan2(wrapped[:, 1], wrapped[:, 0]) - SEAM + math.pi / 2,
                math.pi) - math.pi / 2
    wrapped = wrapped[np.abs(az) > math.radians(1.5)]
    from scipy.spatial import cKDTree

    d_pattern, _ = cKDTree(edge_pts).query(wrapped)
    d_solid, _ = cKDTree(wrapped_dense).query(edge_pts)
    assert d_pattern.max() < 0.02  # every pattern vertex is on a cut edge of the solid
    far = edge_pts[d_solid > 0.02]
    assert d_solid.max() < 0.02, (np.degrees(np.arctan2(far[:, 1], far[:, 0]))[:5], far[:5, 2])


def _hole_centre(solid: mf.Manifold, z: float, guess: np.ndarray) -> np.ndarray:
    loops = [p for p in solid.slice(z).to_polygons() if len(p) < 144]  # not the tube walls
    best = min(loops, key=lambda p: np.linalg.norm(p.mean(axis=0) - guess[:2]))
    # area centroid: the vertex mean is biased where a boolean left the loop unevenly sampled
    x, y = best[:, 0], best[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * area)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * area)
    return np.array([cx, cy, z])


@pytest.mark.parametrize("which", ["p0", "h1", "h2"])  # parallel and helical
def test_channels_pass_through_their_way_points(design, which):
    robot = design.robot
    i = robot.tendon_names.index(which)
    wp = tendon_way_points(robot)
    for k, spec in enumerate(design.specs[1:]):
        solid = design.links[design.link_of[k]].solid
        p, q = wp[i, 2 * k + 1], wp[i, 2 * k + 2]
        # the last link's chord ends at its last way point (an axial anchor bore follows)
        z0, z1 = spec.body[0] + 0.3, min(spec.body[1] - 0.3, q[2] - 0.1)
        a = _hole_centre(solid, z0, p + (q - p) * (z0 - p[2]) / (q[2] - p[2]))
        b = _hole_centre(solid, z1, p + (q - p) * (z1 - p[2]) / (q[2] - p[2]))
        axis = (b - a) / np.linalg.norm(b - a)
        for w in (p, q):
            off = (w - a) - ((w - a) @ axis) * axis
            assert np.linalg.norm(off) < 0.05, (which, k)


def test_assembly_posed_by_the_estimate_stays_apart(robot, design):
    shape = ujtool.estimate(robot, {"p0": 2.0})
    q = np.radians(shape.joint_angles_deg)
    assembly = pose_assembly(design, q)
    n = robot.n_joints
    assert len(assembly.decompose()) == 2 * n + 1
    assert assembly.volume() == pytest.approx(
        design.base.volume_mm3 + n * design.joint.volume_mm3
        + sum(design.links[i].volume_mm3 for i in design.link_of), rel=1e-6)


def test_link_faces_sit_at_half_gap(design):
    """The SPEC way points (z = half_gap) lie on the printed faces: model = hardware."""
    hg = design.robot.joint.half_gap
    g = design.geometry
    assert g.face == hg and tendon_way_points(design.robot)[:, 1, 2] == pytest.approx(hg)
    full = math.pi * (g.r_outer ** 2 - g.r_link_inner ** 2)
    for k in (0, len(design.link_of) - 2):  # a first and an inner link: the proximal face
        solid = design.links[design.link_of[k]].solid
        assert solid.slice(hg + 0.01).area() > 0.9 * full  # the whole annulus: the body
        assert solid.slice(hg - 0.01).area() < 0.2 * full  # only the two pivot necks
        length = design.robot.link_lengths[k]
        assert solid.slice(length - hg - 0.01).area() > 0.9 * full  # distal face
        assert solid.slice(length - hg + 0.01).area() < 0.2 * full
    base = design.base.solid
    assert base.slice(-hg - 0.01).area() > 0.9 * full > 5 * base.slice(-hg + 0.01).area()


def _segment_solid(a: np.ndarray, b: np.ndarray, radius: float) -> mf.Manifold:
    from ujtool.design.links import _frame

    cyl = mf.Manifold.cylinder(float(np.linalg.norm(b - a)), radius, quality=24)
    return cyl.transform(_frame(b - a, a))


def test_every_tendon_crosses_every_joint_clear_of_the_module(design):
    """At the straight pose each crossing segment (link k-1's distal way point to link k's
    proximal one), thickened to the channel, misses the module and the neighbouring links'
    material: it runs in the module's open centre."""
    from ujtool.design.checks import crossing_segments

    robot, g = design.robot, design.geometry
    r = robot.manufacturing.tendon_channel_diameter / 2
    seg = crossing_segments(robot)
    assert np.isfinite(seg).all()
    # the segment ends on the faces: proximal at -half_gap, distal at +half_gap
    assert seg[:, :, 0, 2] == pytest.approx(-g.face) and seg[:, :, 1, 2] == pytest.approx(g.face)
    for i in range(len(robot.tendons)):
        for k in range(robot.n_joints):
            a, b = seg[i, k]
            tube_of_tendon = _segment_solid(a, b, r)
            assert (design.joint.solid ^ tube_of_tendon).volume() == 0.0, (i, k)
    assert design.findings.passage_clearance >= robot.manufacturing.pivot_clearance - 1e-9


def test_a_tendon_in_the_wall_would_run_through_module_material(design):
    """Why the check exists: the bundled routing (radius 6 mm, mid-wall) crosses material."""
    g = design.geometry
    for azimuth, least in ((0.0, 0.1), (45.0, 1.0)):  # on a pivot: its socket web blocks it
        c = 6.0 * np.array([math.cos(math.radians(azimuth)), math.sin(math.radians(azimuth))])
        a, b = np.array([*c, -g.face]), np.array([*c, g.face])
        assert (design.joint.solid ^ _segment_solid(a, b, 0.4)).volume() > least, azimuth


def test_too_small_half_gap_is_refused_with_the_minimum(robot):
    from ujtool.design.checks import check_design
    from ujtool.design.joint import JointGeometry
    from ujtool.design.links import link_specs

    small = robot.model_copy(update={"joint": robot.joint.model_copy(update={"half_gap": 5.0})})
    g = JointGeometry.from_robot(small)
    with pytest.raises(DescriptionError, match=r"joint.half_gap: 5 mm is too small for a 25 deg "
                       r"bend in a 15 mm tube with this joint module; need at least 5.21 mm"):
        check_design(small, g, link_specs(small, g), "x.yaml")
    assert g.min_face == pytest.approx(5.2088, abs=1e-4)


def test_a_larger_half_gap_keeps_the_stop_exact(robot):
    wide = robot.model_copy(update={"joint": robot.joint.model_copy(update={"half_gap": 6.0})})
    d = build_design(wide, "wide")
    assert d.geometry.socket_web_realized > wide.manufacturing.socket_web
    assert math.degrees(d.findings.bend_limit) == pytest.approx(25.0, abs=0.05)


def _check(path):
    from ujtool.design.checks import check_design
    from ujtool.design.joint import JointGeometry
    from ujtool.design.links import link_specs

    robot = ujtool.load(path)
    g = JointGeometry.from_robot(robot)
    return robot, check_design(robot, g, link_specs(robot, g), str(path))


@pytest.mark.parametrize("name", ["ujtdcr-170-fab", "locomotion-helix"])
def test_the_bundled_fabrication_designs_build(name):
    """They pass every check, with the margins the checks promise: the stop where the
    description puts it, webs, walls and tendon crossings no thinner than allowed."""
    robot, found = _check(PROTOTYPE.parent / f"{name}.yaml")
    man = robot.manufacturing
    assert math.degrees(found.bend_limit) == pytest.approx(robot.joint.bend_limit, abs=0.05)
    assert found.min_web >= man.min_web - 1e-9
    assert found.min_wall >= man.min_wall - 1e-9
    assert found.passage_clearance > 0  # straight, every crossing clears the module's bore


@pytest.mark.parametrize("name,words", [
    ("ujtdcr-170", "joint.half_gap: 1.5 mm is too small"),
    ("multisegment-30", "manufacturing.pivot_radius: 1.2 mm pivots .* do not fit a 6 mm bore"),
])
def test_model_only_designs_are_refused_with_what_to_change(name, words):
    """The SPEC-example geometry (half_gap 1.5 mm, tendons mid-wall) is a model, not a
    buildable robot: `design parts` says which key stops it instead of writing parts."""
    with pytest.raises(DescriptionError, match=words) as info:
        _check(PROTOTYPE.parent / f"{name}.yaml")
    assert "\n" not in str(info.value)


@pytest.mark.slow
def test_a_lobe_is_held_only_by_a_slot_narrower_than_it():
    """Where the neck slot leaves its socket, at the bore (the narrowest place of a radial
    cut), it must be narrower than the lobe or the lobe slides out: design.json says by how
    much it is held, and notes a slot that would let it go."""
    from ujtool.design.parts_output import summary

    wide_neck = build_design(bore_routed(), "bore-routed prototype")  # 1.8 mm necks
    fab = build_design(ujtool.load(PROTOTYPE.parent / "ujtdcr-170-fab.yaml"), "fab")
    for design, held in ((wide_neck, False), (fab, True)):
        g = design.geometry
        info = summary(design)
        slot = _narrowest_above_the_pivot(g)
        assert info["narrowest_slot_mm"] == pytest.approx(slot, abs=2e-3)
        assert info["lobe_retention_mm"] == pytest.approx(2 * g.lobe_radius - slot, abs=2e-3)
        assert (info["lobe_retention_mm"] > 0) == held
        assert any("held in its socket only while" in n for n in info["notes"]) != held


def _narrowest_above_the_pivot(g) -> float:
    """The keyhole of the 90 deg pivot (opening up), cut by levels z from the pivot's centre
    line to the module's edge: its narrowest chord at the bore, 2 R_i sin(dtheta / 2)."""
    poly = g.keyhole(1)
    a, b = poly, np.roll(poly, -1, axis=0)
    widths = []
    for z in np.linspace(1e-3, 1.5, 3000):
        cross = (a[:, 1] - z) * (b[:, 1] - z) < 0
        t = (z - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
        theta = a[cross, 0] + t * (b[cross, 0] - a[cross, 0])
        widths.append(2 * g.r_inner * math.sin((theta.max() - theta.min()) / 2))
    return float(min(widths))
