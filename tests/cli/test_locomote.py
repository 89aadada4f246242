"""`ujtool locomote` from the command line: its files as a lab reads them, its JSON, the
grip test, and one line with exit code 2 for every bad input."""

from __future__ import annotations

import json

import mujoco
import pandas as pd
import pytest
from typer.testing import CliRunner

from ujtool.cli import app

runner = CliRunner()
ROBOT = "designs/locomotion-helix.yaml"
GAIT = ["--frequency", "0.33", "--amplitude", "20", "--cycles", "1"]


@pytest.mark.slow
def test_json_and_the_files_it_writes(tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "21", *GAIT,
                                 "--out", str(out), "--plot", str(tmp_path / "p.png"),
                                 "--animation", str(tmp_path / "a.gif"), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    for key in ("outcome", "warnings", "advance_mm", "advance_per_cycle_mm", "speed_mm_s",
                "roll_deg_per_cycle", "no_slip_roll_deg_per_cycle",
                "no_slip_advance_per_cycle_mm", "slip_ratio", "wall_normal_force_n",
                "wall_normal_force_peak_n", "wall_indentation_mm", "grip_margin",
                "tendon_tension_mean_n", "max_tendon_tension_n", "max_servo_torque_nm",
                "servo_torque_limit_nm", "servo_feasible", "servo_lag_mm",
                "at_bend_limit_fraction", "tether", "tether_drag_n", "tether_twist_turns",
                "joint_stiffness_source", "stable", "contacts_mean", "realtime_factor",
                "mujoco_version", "max_slope_deg", "numerics", "numerics_check"):
        assert key in report
    assert report["outcome"] in ("advances", "slides_back", "spins_in_place",
                                 "left_the_tube", "unstable")
    assert report["mujoco_version"] == mujoco.__version__
    assert report["joint_stiffness_source"] == "default"  # no physics.joint_stiffness
    assert report["tube"]["material"] == "rubber" and report["tube"]["wall_friction"] == 0.8
    # in a level tube only the tether's drag pulls: the grip holds it many times over
    assert report["tether"]["weight_n"] > 0 and report["grip_margin"] > 10
    assert report["numerics"]["masses"] == "the robot's own"
    assert sorted(p.name for p in out.iterdir()) == ["locomotion.json", "scene.xml",
                                                    "trajectory.csv"]
    saved = json.loads((out / "locomotion.json").read_text())
    assert saved["advance_mm"] == report["advance_mm"]
    table = pd.read_csv(out / "trajectory.csv")
    assert list(table.columns[:10]) == ["time_s", "t0_mm", "t1_mm", "t2_mm", "t0_tension_n",
                                       "t1_tension_n", "t2_tension_n", "t0_spool_mm",
                                       "t1_spool_mm", "t2_spool_mm"]
    assert table["axial_mm"].iloc[-1] == pytest.approx(report["advance_mm"], abs=1e-3)
    assert (table[["t0_tension_n", "t1_tension_n", "t2_tension_n"]] >= 0).all().all()
    mujoco.MjModel.from_xml_path(str(out / "scene.xml"))  # the scene that ran, as MuJoCo reads it
    assert (tmp_path / "p.png").stat().st_size > 10_000
    from PIL import Image

    with Image.open(tmp_path / "a.gif") as gif:  # as an image viewer reads it
        assert gif.format == "GIF" and gif.n_frames == 80


@pytest.mark.slow
def test_the_summary_starts_with_the_outcome_and_names_the_stiffness_guess():
    result = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "21", *GAIT,
                                 "--no-tether"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith("outcome: ")
    assert any("the default guess" in line and "the grip rests on it" in line
               for line in lines)
    assert not any(line.startswith("tether drag") for line in lines)


@pytest.mark.slow
def test_the_straight_robot_and_a_wide_tube_run():
    """Amplitude 0 is the straight robot: no helix, no-slip 0, and in a level tube it spins
    in place; a 70 mm tube is a tube (the robot lies on its bottom)."""
    result = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "21",
                                 "--frequency", "0.33", "--amplitude", "0", "--cycles", "1",
                                 "--json"])
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    assert r["helix_pitch_deg"] is None and r["no_slip_advance_per_cycle_mm"] == 0.0
    assert r["slip_ratio"] is None and r["outcome"] == "spins_in_place"
    wide = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "70", *GAIT,
                               "--json"])
    assert wide.exit_code == 0, wide.output
    assert json.loads(wide.stdout)["outcome"] in ("advances", "slides_back", "spins_in_place")


@pytest.mark.slow
def test_the_pull_out_test_and_its_friction_fit():
    result = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "21",
                                 "--amplitude", "20", "--pull-out", "--json"])
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    assert r["test"] == "pull-out" and r["pull_out_force_n"] > 0
    assert r["pull_out_peak_n"] >= r["pull_out_force_n"]
    assert 0.5 < r["friction_share"] <= 1.05  # friction x normal force bounds the force
    measured = r["pull_out_force_n"] / 2
    fit = runner.invoke(app, ["locomote", ROBOT, "--tube-inner-diameter", "21",
                              "--amplitude", "20", "--pull-out-measured", f"{measured:.4f}"])
    assert fit.exit_code == 0, fit.output
    assert "the wall friction that reproduces" in fit.stdout and "pass --wall-friction" in \
        fit.stdout


@pytest.mark.parametrize(("args", "says"), [
    (["--tube-inner-diameter", "15", *GAIT], "--tube-inner-diameter 15 mm: must be wider"),
    (["--tube-inner-diameter", "1e6", *GAIT], "--tube-inner-diameter: must be a bore"),
    (["--tube-inner-diameter", "1e308", *GAIT], "at most 1000 mm"),
    (["--tube-inner-diameter", "21", "--slope", "95", *GAIT], "--slope: must be within"),
    (["--tube-inner-diameter", "21", "--wall-friction", "-0.1", *GAIT],
     "--wall-friction: must be within 0..100"),
    (["--tube-inner-diameter", "21", "--tube-material", "glass", *GAIT],
     "--tube-material: must be one of rubber, pvc, steel"),
    (["--tube-inner-diameter", "21", "--frequency", "0", "--amplitude", "20"],
     "--frequency: must be > 0"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33"], "needs --amplitude"),
    (["--tube-inner-diameter", "21", "--amplitude", "20"], "--frequency HZ is needed"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33", "--amplitude", "46"],
     "--amplitude: must be at most 45 mm"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33", "--amplitude", "1e308"],
     "--amplitude: must be at most 45 mm"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33", "--amplitude", "20",
      "--cycles", "1e-9"], "--cycles: must be at least 1"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33", "--amplitude", "20",
      "--gait", "walk"], "--gait: must be helical-roll"),
    (["--tube-inner-diameter", "21", "--amplitude", "20", "--pull-out", "--frequency", "1"],
     "--pull-out holds the gait's pose"),
    (["--tube-inner-diameter", "21", "--amplitude", "20", "--pull-out-measured", "-1"],
     "--pull-out-measured: must be a force > 0 N"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, says):
    result = runner.invoke(app, ["locomote", ROBOT, *args, "--out", str(tmp_path / "o")]
                           if "--pull-out" not in " ".join(args) else ["locomote", ROBOT, *args])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and says in lines[0], lines
    assert not (tmp_path / "o").exists()


def test_a_design_parts_refuses_is_refused(tmp_path):
    result = runner.invoke(app, ["locomote", "designs/ujtdcr-170.yaml",
                                 "--tube-inner-diameter", "21", *GAIT])
    assert result.exit_code == 2 and "joint.half_gap" in result.stderr


def test_export_mjcf_and_urdf_read_back(tmp_path):
    import trimesh

    xml = tmp_path / "robot.xml"
    result = runner.invoke(app, ["export", "mjcf", ROBOT, "--out", str(xml),
                                 "--tube-inner-diameter", "21", "--slope", "10",
                                 "--tube-material", "pvc"])
    assert result.exit_code == 0, result.output
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.nu == 3 and model.actuator("t0").forcerange[1] == 0.0
    assert model.geom("link1").friction[0] == pytest.approx(0.4)  # pvc's
    result = runner.invoke(app, ["export", "urdf", ROBOT, "--out", str(tmp_path / "u")])
    assert result.exit_code == 0, result.output
    meshes = sorted((tmp_path / "u" / "meshes").glob("*.stl"))
    assert meshes and all(trimesh.load(m).is_watertight for m in meshes)
    bad = runner.invoke(app, ["export", "mjcf", ROBOT, "--out", str(tmp_path / "r.txt")])
    assert bad.exit_code == 2 and "--out" in bad.stderr


@pytest.mark.parametrize(("args", "says"), [
    (["--slope", "30"], "--slope describes the tube: give --tube-inner-diameter too"),
    (["--tube-inner-diameter", "70"], None),
    (["--tube-inner-diameter", "1e308"], "at most 1000 mm"),
    (["--tube-inner-diameter", "14"], "must be wider than the robot"),
])
def test_export_mjcf_tubes(tmp_path, args, says):
    xml = tmp_path / "robot.xml"
    result = runner.invoke(app, ["export", "mjcf", ROBOT, "--out", str(xml), *args])
    if says is None:
        assert result.exit_code == 0, result.output
        mujoco.MjModel.from_xml_path(str(xml))
    else:
        assert result.exit_code == 2 and says in result.stderr, result.output
        assert len(result.stderr.strip().splitlines()) == 1 and not xml.exists()
