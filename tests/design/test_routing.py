"""`ujtool design routing`: routings whose estimated shape is the requested helix in a tube.

A 15 mm robot pressing on the wall of a 21 mm tube has a centreline helix of about 3 mm
radius, so only steep helices fit within the joint limits. Each feasible target is designed
once (module fixture, through the CLI) and checked with an independent helix fit of the
shape `ujtool estimate` gives for the written description and actuation.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares
from typer.testing import CliRunner

import ujtool
from tests.support.design import crossing_clearance_through_the_chain
from ujtool.cli import app
from ujtool.design.channels import helical_radius_range
from ujtool.design.joint import JointGeometry
from ujtool.design.routing import Request, design_routing, friction_sensitivity, pitch_window

ROOT = Path(__file__).resolve().parents[2]
LOCOMOTION = ROOT / "designs" / "locomotion-helix.yaml"
TUBE = 21.0
runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def independent_helix_fit(points: np.ndarray, radius0: float, pitch0_deg: float):
    """All helix parameters at once, point k at parameter k: centre (on the axis), axis
    direction, radius, turn per point, phase, rise per point; least squares on the 3-D
    distances. Returns (pitch deg, radius mm, distance of each point from the axis)."""
    centred = points - points.mean(axis=0)
    axis0 = np.linalg.svd(centred)[2][0]  # over >1 turn, the long direction is the axis
    axis0 = axis0 if axis0 @ (points[-1] - points[0]) > 0 else -axis0
    rise0 = (points[-1] - points[0]) @ axis0 / (len(points) - 1)
    turn0 = rise0 / (radius0 * math.tan(math.radians(pitch0_deg)))

    def frame(theta, phi):
        a = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                      math.cos(theta)])
        e1 = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        return a, e1, np.cross(a, e1)

    k = np.arange(len(points))

    def model(x):
        cx, cy, cz, theta, phi, r, turn, phase, rise = x
        a, e1, e2 = frame(theta, phi)
        ang = phase + turn * k
        return (np.array([cx, cy, cz]) + r * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None]
                                              * e2) + (rise * k)[:, None] * a)

    best = None
    theta0, phi0 = math.acos(axis0[2]), math.atan2(axis0[1], axis0[0])
    for sign in (1, -1):
        for phase in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            centre0 = points.mean(axis=0) - axis0 * (rise0 * k.mean())
            x0 = [*centre0, theta0, phi0, radius0, sign * turn0, phase, rise0]
            fit = least_squares(lambda x: (model(x) - points).ravel(), x0, method="lm")
            if best is None or fit.cost < best.cost:
                best = fit
    cx, cy, cz, theta, phi, r, turn, phase, rise = best.x
    a, _, _ = frame(theta, phi)
    rel = points - np.array([cx, cy, cz])
    dist = np.linalg.norm(rel - np.outer(rel @ a, a), axis=1)
    pitch = math.degrees(math.atan2(abs(rise), abs(r * turn)))
    return pitch, abs(r), dist


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> dict[float, dict]:
    """One CLI run per feasible target: JSON, written description, report folder."""
    out = {}
    for pitch in (70.0, 75.0, 80.0):
        folder = tmp_path_factory.mktemp(f"routing{pitch:g}")
        new = folder / "routed.yaml"
        args = ["design", "routing", LOCOMOTION, "--helix-pitch", pitch,
                "--tube-inner-diameter", TUBE, "--out", new, "--json"]
        if pitch == 75.0:
            args += ["--report", folder / "report"]
        result = run(*args)
        assert result.exit_code == 0, result.output
        out[pitch] = {"json": json.loads(result.stdout), "yaml": new, "folder": folder,
                      "stderr": result.stderr}
    return out


@pytest.mark.slow
@pytest.mark.parametrize("pitch", [70.0, 75.0, 80.0])
def test_feasible_targets_form_the_helix_when_estimated_again(designed, pitch):
    """The written description with the printed displacements, estimated from scratch,
    is a helix of the requested pitch (independent fit) whose envelope fits the tube."""
    result = designed[pitch]["json"]
    robot = ujtool.load(designed[pitch]["yaml"])
    shape = ujtool.estimate(robot, result["displacements"])
    assert shape.feasible
    achieved, radius, dist = independent_helix_fit(shape.backbone_mm, 3.0, pitch)
    assert abs(achieved - pitch) < 2.0
    assert abs(result["pitch_deg"] - achieved) < 0.5  # the command reports what it made
    width = robot.manufacturing.link_outer_diameter  # the links are the widest part
    assert width == robot.outer_diameter == result["robot_diameter_mm"] == 15.0
    envelope = 2 * dist.max() + width
    assert envelope <= TUBE
    assert result["envelope_diameter_mm"] <= TUBE
    # pressing on the wall along the whole length, not only at the outermost vertex
    assert TUBE / 2 - (dist.min() + width / 2) < 0.5
    assert radius == pytest.approx(3.0, abs=0.3)


@pytest.mark.parametrize("pitch", [70.0, 75.0, 80.0])
def test_the_tendons_cross_clear_of_the_modules_at_the_helix(designed, pitch):
    """Where the straight-crossing model holds: at the helix, every tendon crossing
    (channel-wide) stays clear of its joint module, checked through the posed chain. The
    bundled robot's 15 mm links carry the tendons outside its 10 mm joint tube; the search
    tried the bore too and says why not."""
    result = designed[pitch]["json"]
    robot = ujtool.load(designed[pitch]["yaml"])
    q = np.radians(ujtool.estimate(robot, result["displacements"]).joint_angles_deg)
    geom = JointGeometry.from_robot(robot)
    spare = crossing_clearance_through_the_chain(robot, geom, q)
    assert result["tendon_crossing_clearance_mm"] == pytest.approx(spare, abs=1e-3)
    assert spare > 0 and "touches joint" not in designed[pitch]["stderr"]
    lo, hi = helical_radius_range(robot, result["routing"]["twist_deg"])
    assert lo <= result["routing"]["radius_mm"] <= hi
    assert result["tendon_passage"] == "outside" == robot.manufacturing.tendon_passage
    assert result["routing"]["radius_mm"] > robot.tube.outer_diameter / 2
    bore = result["passages"]["bore"]
    assert not bore["feasible"] and bore["no_radius_fits"]


def test_the_command_says_which_passage_it_chose_and_why(tmp_path):
    result = run("design", "routing", LOCOMOTION, "--helix-pitch", 75,
                 "--tube-inner-diameter", TUBE, "--out", tmp_path / "x.yaml")
    assert result.exit_code == 0, result.output
    text = " ".join(result.stdout.split())
    said = re.search(r"tendons cross the joints outside the joint modules "
                     r"\(manufacturing.tendon_passage: outside; radius ([\d.]+) mm", text)
    assert said, text
    written = ujtool.load(tmp_path / "x.yaml").tendons[0].radius
    assert float(said.group(1)) == pytest.approx(written, abs=0.005)
    assert "bore: no tendon radius fits its channels" in text


def test_json_has_what_estimate_and_actuate_need(designed):
    result = designed[75.0]["json"]
    for key in ("pitch_deg", "displacements", "helix_radius_mm", "envelope_diameter_mm",
                "gait_amplitude_mm", "routing", "friction_sensitivity"):
        assert key in result
    robot = ujtool.load(designed[75.0]["yaml"])
    assert set(result["displacements"]) == set(robot.tendon_names)
    lead = robot.tendon_names[0]
    assert result["gait_amplitude_mm"] == pytest.approx(result["displacements"][lead])


def test_the_gait_amplitude_rolls_the_same_helix(designed):
    """A sixth of a helical-roll period later two tendons share the pull; the shape is the
    same helix turned about the tube (what rolling needs)."""
    result = designed[75.0]["json"]
    robot = ujtool.load(designed[75.0]["yaml"])
    amp, k = result["gait_amplitude_mm"], len(robot.tendons)
    phase = 2 * math.pi / 6
    d = {name: amp * math.cos(phase - 2 * math.pi * i / k)
         for i, name in enumerate(robot.tendon_names)}
    achieved, _, dist = independent_helix_fit(ujtool.estimate(robot, d).backbone_mm, 3.0, 75.0)
    assert abs(achieved - 75.0) < 2.0
    assert 2 * dist.max() + robot.tube.outer_diameter <= TUBE + 0.1


def test_written_description_is_valid_and_keeps_the_robot(designed):
    original = ujtool.load(LOCOMOTION)
    for item in designed.values():
        robot = ujtool.load(item["yaml"])  # validation: raises on any bad key
        assert robot.n_joints == original.n_joints
        assert robot.tube == original.tube and robot.joint == original.joint
        assert robot.actuators == original.actuators  # same tendon names: servos still valid
        twists = {t.twist for t in robot.tendons}
        assert len(twists) == 1 and twists.pop() == pytest.approx(
            item["json"]["routing"]["twist_deg"], abs=1e-3)
        azimuths = sorted(t.azimuth for t in robot.tendons)
        assert np.diff(azimuths) == pytest.approx([120.0, 120.0])
        text = item["yaml"].read_text()
        assert "ujtool estimate" in text.splitlines()[3]  # the actuation, as a comment


def test_steeper_helices_need_less_twist_and_pull(designed):
    twist = [designed[p]["json"]["routing"]["twist_deg"] for p in (70.0, 75.0, 80.0)]
    pull = [designed[p]["json"]["gait_amplitude_mm"] for p in (70.0, 75.0, 80.0)]
    assert twist[0] > twist[1] > twist[2] and pull[0] > pull[1] > pull[2]


def test_report_has_the_comparison_the_friction_table_and_the_picture(designed):
    folder = designed[75.0]["folder"] / "report"
    text = (folder / "report.md").read_text()
    assert "| pitch angle (deg) | 75 |" in text
    assert "Sensitivity of the pitch to friction" in text and "| 0.1 |" in text
    png = (folder / "helix.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20000


def test_friction_tapers_the_helix():
    """Capstan losses along a twisted tendon bend the tip joints less: the same routing at
    higher friction is no longer one helix on the wall (the report's table)."""
    robot = ujtool.load(LOCOMOTION)
    design = design_routing(robot, Request(80.0, TUBE))
    rows = {r["friction"]: r for r in friction_sensitivity(design, [0.0, 0.05])}
    assert rows[0.0]["pitch_deg"] == pytest.approx(design.pitch_deg, abs=1e-6)
    assert rows[0.05]["fit_rms_mm"] > 10 * max(rows[0.0]["fit_rms_mm"], 0.01)


@pytest.mark.slow
@pytest.mark.parametrize("pitch", [70.0, 75.0, 80.0])
def test_design_parts_builds_the_routed_description(designed, pitch):
    """Every check of `design parts` passes (passages through the module's bore, channel
    walls, webs, bend limit) and the parts are solids."""
    from ujtool.design.parts import build_design

    robot = ujtool.load(designed[pitch]["yaml"])
    design = build_design(robot, str(designed[pitch]["yaml"]))
    assert design.findings.passage == "outside"
    assert design.findings.passage_clearance >= robot.manufacturing.min_wall - 1e-9
    assert design.findings.first_contact is None  # clear up to the bend limit
    assert design.findings.passage_clear_to == pytest.approx(design.findings.bend_limit)
    assert design.findings.min_wall >= robot.manufacturing.min_wall - 1e-9
    assert math.degrees(design.findings.bend_limit) == pytest.approx(
        robot.joint.bend_limit, abs=0.01)
    for part in (design.joint, design.base, *design.links):
        assert part.solid.volume() > 0 and part.solid.status().name == "NoError"


@pytest.mark.slow
def test_design_parts_command_accepts_the_routed_description(designed, tmp_path):
    result = run("design", "parts", designed[75.0]["yaml"], "--out", tmp_path / "parts")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "parts" / "design.json").exists()


@pytest.mark.slow
@pytest.mark.parametrize("passage", ["bore", "outside"])
@pytest.mark.parametrize("twist", [0.0, 27.0, 54.0])
def test_the_searched_radius_range_is_what_design_parts_accepts(twist, passage):
    """`design routing` searches the radius within ``radius_bounds``; both ends pass the
    checks of `design parts` and a little beyond either end fails (one rule for both).
    Outside the modules the low end is where the crossings stop touching the module at the
    bend limit."""
    from ujtool.design.checks import check_design
    from ujtool.design.joint import JointGeometry
    from ujtool.design.links import link_specs
    from ujtool.design.routing import Routing, radius_bounds, with_routing
    from ujtool.errors import DescriptionError

    robot = ujtool.load(LOCOMOTION).with_updates({"manufacturing.tendon_passage": passage})
    if passage == "bore":  # a printed wall around channels in the 8 mm bore
        robot = robot.with_updates({"manufacturing.link_inner_diameter": 4.0})
    lo, hi = radius_bounds(robot, twist)
    assert lo < hi

    def check(rho):
        new = with_routing(robot, Routing(twist, rho), list(robot.tendon_names))
        g = JointGeometry.from_robot(new)
        check_design(new, g, link_specs(new, g), "x")

    for rho in (lo + 1e-3, hi - 1e-3):
        check(rho)
    for rho in (lo - 0.02, hi + 0.02):
        with pytest.raises(DescriptionError, match="tendons"):
            check(rho)


def test_a_flat_helix_is_infeasible_and_names_the_closest_pitch(tmp_path):
    result = run("design", "routing", LOCOMOTION, "--helix-pitch", 30,
                 "--tube-inner-diameter", TUBE, "--out", tmp_path / "x.yaml")
    assert result.exit_code == 2
    line = result.output.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line
    assert "joint.bend_limit 20 deg" in line
    closest = float(line.split("closest achievable pitch: ")[1].split()[0])
    low, _ = pitch_window(ujtool.load(LOCOMOTION), 3.0, 1.0)
    assert low - 0.5 <= closest <= 70.0
    assert not (tmp_path / "x.yaml").exists()


def test_a_tube_narrower_than_the_robot_is_infeasible(tmp_path):
    result = run("design", "routing", LOCOMOTION, "--helix-pitch", 75,
                 "--tube-inner-diameter", 14, "--out", tmp_path / "x.yaml")
    assert result.exit_code == 2
    assert "15 mm wide (manufacturing.link_outer_diameter)" in result.output
    assert "closest achievable pitch is 90" in result.output
    assert len(result.output.strip().splitlines()) == 1


@pytest.mark.parametrize("args,words", [
    (["--helix-pitch", 95], "--helix-pitch: must be between 0 and 90"),
    (["--helix-pitch", 0], "--helix-pitch: must be between 0 and 90"),
    (["--helix-pitch", 75, "--tendon-count", 0], "--tendon-count: must be 1..12"),
])
def test_bad_options_are_one_line_errors(tmp_path, args, words):
    result = run("design", "routing", LOCOMOTION, "--tube-inner-diameter", TUBE,
                 "--out", tmp_path / "x.yaml", *args)
    assert result.exit_code == 2
    assert words in result.output and len(result.output.strip().splitlines()) == 1


def test_the_input_is_never_overwritten(tmp_path):
    copy = tmp_path / "robot.yaml"
    copy.write_text(LOCOMOTION.read_text())
    result = run("design", "routing", copy, "--helix-pitch", 75, "--tube-inner-diameter",
                 TUBE, "--out", copy)
    assert result.exit_code == 2 and "--out" in result.output
    assert copy.read_text() == LOCOMOTION.read_text()


def test_help_defines_the_pitch_angle():
    result = run("design", "routing", "--help")
    text = " ".join(result.output.replace("│", " ").split())
    assert "plane normal to the helix axis" in text and "90 deg straight" in text
