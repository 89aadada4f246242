"""Tendons outside the joint module: links wider than the tube, crossings in free space.

The bundled buildable designs carry their tendons on printed links wider than the laser-cut
joint tube. Their crossings must touch nothing at any pose up to the bend limit; that is
checked here against the solids `design parts` writes (the crossings as cylinders of the
channel diameter, posed by the model's kinematics), with the bore route as the negative
control that shows why.
"""

from __future__ import annotations

import math

import manifold3d as mf
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from tests.support.design import PROTOTYPE, bore_routed, link_volume_estimate, with_tendon
from ujtool.cli import app
from ujtool.design.channels import channel_limits, passage_of
from ujtool.design.checks import check_design
from ujtool.design.crossings import EXTREMES, crossing_clearance, outside_clear_radius
from ujtool.design.joint import JointGeometry
from ujtool.design.links import _frame, link_specs
from ujtool.design.parts import build_design, placements
from ujtool.design.parts_output import summary
from ujtool.errors import DescriptionError
from ujtool.io.description import tendon_way_points
from ujtool.model.kinematics import world_way_points

DESIGNS = PROTOTYPE.parent
FAB = DESIGNS / "ujtdcr-170-fab.yaml"
BUILDABLE = ["ujtdcr-170-fab", "locomotion-helix"]
SEGMENTS = 32


@pytest.fixture(scope="module", params=BUILDABLE)
def built(request):
    robot = ujtool.load(DESIGNS / f"{request.param}.yaml")
    return build_design(robot, request.param)


def _check(robot, source="x.yaml"):
    g = JointGeometry.from_robot(robot)
    return check_design(robot, g, link_specs(robot, g), source)


def crossing_solid(a, b, toward_a, toward_b, radius, inset=0.01):
    """The free part of a tendon crossing: a cylinder about the line a -> b, cut by the two
    link faces' planes (moved ``inset`` into the gap); ``toward_a`` / ``toward_b`` are the
    faces' normals pointing into the gap. Circumscribed facets: never thinner than
    ``radius``."""
    axis = (b - a) / np.linalg.norm(b - a)
    length = float(np.linalg.norm(b - a))
    wide = radius / math.cos(math.pi / SEGMENTS)
    cyl = mf.Manifold.cylinder(length + 4 * wide, wide, quality=SEGMENTS).transform(
        _frame(axis, a - 2 * wide * axis))
    cyl = cyl.trim_by_plane(tuple(toward_a), float(toward_a @ a) + inset)
    return cyl.trim_by_plane(tuple(toward_b), float(toward_b @ b) + inset)


def crossing_overlaps(design, q, radius=None):
    """Volume (mm^3) each tendon crossing shares with its joint module and with the two
    links whose faces it spans, at joint angles ``q``: {(tendon, joint, part): volume}."""
    robot = design.robot
    r = radius or robot.manufacturing.tendon_channel_diameter / 2
    placed = placements(design, q)
    solids = [p.solid() for p in placed]  # base, module 1, link 1, module 2, link 2, ...
    wp = world_way_points(q, robot.link_lengths, tendon_way_points(robot))
    out = {}
    for k in range(robot.n_joints):
        before, module, after = 2 * k - 1 if k else 0, 2 * k + 1, 2 * k + 2
        into_gap_a = placed[before].rotation[:, 2]    # the face of link k-1 (or the base)
        into_gap_b = -placed[after].rotation[:, 2]    # the proximal face of link k
        for i, name in enumerate(robot.tendon_names):
            a, b = wp[i, 2 * k], wp[i, 2 * k + 1]
            if np.isnan(a).any():
                continue
            tendon = crossing_solid(a, b, into_gap_a, into_gap_b, r)
            for part in (before, module, after):
                out[(name, k + 1, placed[part].kind)] = (solids[part] ^ tendon).volume()
    return out


# -- the bundled designs ----------------------------------------------------------------------

def test_bundled_designs_report_their_crossings_clear_to_the_bend_limit(built):
    """design.json (``summary``): tendons outside the module, clear at every pose up to the
    bend limit; flanges that meet only far past the joint's stop."""
    info = summary(built)
    robot = built.robot
    assert info["tendon_passage"] == "outside" == passage_of(robot)
    assert info["tendon_passage_clear_to_deg"] == pytest.approx(robot.joint.bend_limit, abs=0.01)
    assert info["first_tendon_contact"] is None and info["notes"] == []
    assert info["link_outer_diameter_mm"] == robot.manufacturing.link_outer_diameter
    stop = math.degrees(math.acos(math.cos(built.findings.bend_limit) ** 2))
    assert info["link_flange_contact_deg"] > stop + 5
    # a larger moment arm than any tendon through the module's bore could have
    assert min(t.radius for t in robot.tendons) > robot.tube.outer_diameter / 2


@pytest.mark.slow
def test_crossings_touch_nothing_at_the_bend_limit(built):
    """Every joint at its limit, about each axis and both at once, both signs: each tendon
    crossing, as a cylinder of the channel diameter, shares no volume with its module or the
    two links it runs between."""
    limit = built.findings.bend_limit
    for signs in EXTREMES:
        q = np.tile(signs * limit, built.robot.n_joints)
        touching = {k: v for k, v in crossing_overlaps(built, q).items() if v > 0}
        assert touching == {}, (signs, touching)


def test_reported_clearance_is_the_solids_gap_or_less(built):
    """At the limit, the clearance the checks compute for the closest crossing is at most
    the gap between that crossing's centre line and the module's solid (manifold's
    min_gap), and not far below it: the checks are conservative, and tight."""
    robot = built.robot
    r = robot.manufacturing.tendon_channel_diameter / 2
    q = np.tile(np.array([1.0, -1.0]) * built.findings.bend_limit, robot.n_joints)
    spare, name, joint = crossing_clearance(robot, q, built.geometry)
    placed = placements(built, q)
    module = placed[2 * joint - 1].solid()
    wp = world_way_points(q, robot.link_lengths, tendon_way_points(robot))
    i = robot.tendon_names.index(name)
    a, b = wp[i, 2 * joint - 2], wp[i, 2 * joint - 1]
    before = placed[2 * joint - 3 if joint > 1 else 0].rotation[:, 2]
    after = -placed[2 * joint].rotation[:, 2]
    thin = crossing_solid(a, b, before, after, 0.005, inset=0.0)
    gap = module.min_gap(thin, 5.0) + 0.005
    assert 0 < spare <= gap - r + 0.01
    assert spare > gap - r - 0.15


def test_wide_links_volumes_match_their_closed_form(built):
    r = built.robot.manufacturing.tendon_channel_diameter / 2
    for spec, part in zip(built.specs, [built.base] + [built.links[i] for i in built.link_of],
                          strict=True):
        assert part.volume_mm3 == pytest.approx(link_volume_estimate(spec, built.geometry, r),
                                                rel=0.02), spec.name
        box = part.solid.bounding_box()
        assert box[3] - box[0] == pytest.approx(2 * built.geometry.r_link_outer, abs=0.01)


# -- negative controls: what the checks exist for ----------------------------------------------

def test_the_bore_route_bears_on_the_module_at_the_bend_limit():
    """Tendons through the module's open centre (4.0 mm in the 4.5 mm bore) do touch the
    module well before the bend limit: at the limit the crossings cut into the modules (and
    into the neighbouring links' pivot necks, which stand in the tube wall)."""
    design = build_design(bore_routed(), "bore-routed prototype")
    q = np.tile(np.array([1.0, 1.0]) * design.findings.bend_limit, design.robot.n_joints)
    touched = crossing_overlaps(design, q)
    assert max(v for (_, _, kind), v in touched.items() if kind == "joint") > 0.1


def test_tendons_too_near_the_module_are_refused_and_would_touch_it():
    robot = ujtool.load(FAB)
    near = robot.model_copy(update={"tendons": [t.model_copy(update={"radius": 6.6})
                                                for t in robot.tendons]})
    least = outside_clear_radius(JointGeometry.from_robot(robot), 0.4)
    with pytest.raises(DescriptionError, match=r"tendons\[\d\]: tendon \w+'s crossing of joint "
                       r"\d+ touches the joint module's outer surface past [\d.]+ deg of bend "
                       rf".*cross at least {least:.2f} mm from the axis") as info:
        _check(near)
    assert "\n" not in str(info.value)
    design = build_design(near, "near", check=False)
    q = np.tile(np.array([1.0, -1.0]) * design.findings.bend_limit, robot.n_joints)
    assert max(v for (_, _, kind), v in crossing_overlaps(design, q).items()
               if kind == "joint") > 0.01


def _two_links(width: float) -> ujtool.Robot:
    robot = ujtool.load(FAB)
    return robot.with_updates({"links.count": 2, "manufacturing.link_outer_diameter": width})


def _flanges_overlap(robot) -> float:
    design = build_design(robot, "flanges", check=False)
    limit = design.findings.bend_limit
    q = np.array([limit, limit, limit, limit])  # both axes on their stop: the largest tilt
    placed = placements(design, q)
    return (placed[2].solid() ^ placed[4].solid()).volume()  # link 1 and link 2


def test_link_flanges_meet_where_the_closed_form_says():
    """Neighbouring faces touch at tilt 2 atan(half_gap / R); the check names the widest
    links whose faces stay apart at the joint's stop (both axes on it), and the solids agree
    on either side of that width."""
    g = JointGeometry.from_robot(ujtool.load(FAB))
    stop = math.acos(math.cos(g.realized_bend_limit()) ** 2)
    widest = 2 * g.face / math.tan(stop / 2)
    assert 26 < widest < 28
    fits, too_wide = _two_links(widest - 0.5), _two_links(widest + 0.5)
    _check(fits)
    assert _flanges_overlap(fits) == 0
    with pytest.raises(DescriptionError, match=rf"manufacturing.link_outer_diameter: links "
                       rf"{widest + 0.5:g} mm wide touch each other at [\d.]+ deg of bend, "
                       rf"before the joint's stop .* at most {widest:.2f} mm wide"):
        _check(too_wide)
    assert _flanges_overlap(too_wide) > 0


# -- the passage: declared or inferred ------------------------------------------------------------

def test_the_passage_is_inferred_from_the_radii():
    fab = ujtool.load(FAB)
    undeclared = fab.with_updates({"manufacturing.tendon_passage": None})
    assert passage_of(undeclared) == "outside"        # every crossing beyond the 5 mm tube
    assert passage_of(bore_routed()) == "bore"
    mixed = with_tendon(undeclared, 0, radius=3.0)    # p0 through the bore, h1 and h2 outside
    assert passage_of(mixed) == "bore"
    with pytest.raises(DescriptionError, match=r"tendons\[1\]: tendon h1 crosses joint 1 at "
                       r"radius 7.15 mm, azimuth 20 deg, outside the joint module, but other "
                       r"tendons cross inside the tube"):
        _check(mixed)


@pytest.mark.parametrize("radius,words", [
    (7.3, "tendons[0]: the channel of tendon p0 in base leaves 0.300 mm to the link's outer "
          "surface (manufacturing.link_outer_diameter)"),
    (5.6, "tendons[0]: tendon p0 crosses joint 1 at radius 5.60 mm, azimuth 0 deg, too close "
          "to the joint module (4..5 mm); with the tendons outside the module "
          "(manufacturing.tendon_passage: outside) a tendon must cross 5.80..7.20 mm"),
    (4.5, "tendons[0]: tendon p0 crosses joint 1 at radius 4.50 mm, azimuth 0 deg, inside the "
          "joint module's wall"),
])
def test_channels_outside_keep_their_walls(radius, words):
    robot = with_tendon(ujtool.load(FAB), 0, radius=radius)
    lim = channel_limits(robot)
    assert (lim.cross_lo, lim.cross_hi) == pytest.approx((5.8, 7.2))
    with pytest.raises(DescriptionError) as info:
        _check(robot)
    assert words in str(info.value)


def _edited(tmp_path, **manufacturing):
    data = yaml.safe_load(FAB.read_text())
    data["manufacturing"].update(manufacturing)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("edit,words", [
    (dict(link_outer_diameter=9.0), "manufacturing.link_outer_diameter: must be at least "
                                    "tube.outer_diameter (10 mm)"),
    (dict(link_outer_diameter=None), "manufacturing.tendon_passage: outside needs links wider "
                                     "than the 10 mm tube"),
    (dict(link_outer_diameter=14.0), "tendons[0].radius: must lie within the robot (0 < radius "
                                     "<= 7 mm, the outer radius of the links"),
    (dict(link_outer_diameter=30.0), "manufacturing.link_outer_diameter: links 30 mm wide touch "
                                     "each other"),
])
def test_bad_wide_link_designs_are_one_line_errors_and_write_nothing(tmp_path, edit, words):
    out = tmp_path / "parts"
    result = CliRunner().invoke(app, ["design", "parts", str(_edited(tmp_path, **edit)),
                                      "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and words in lines[0], lines
    assert not out.exists()
