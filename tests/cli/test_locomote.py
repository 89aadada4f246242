"""`ujtool locomote` from the command line: its files as a lab reads them, its JSON, and
one line with exit code 2 for every bad input."""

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
    for key in ("advance_mm", "advance_per_cycle_mm", "speed_mm_s", "roll_deg_per_cycle",
                "no_slip_advance_per_cycle_mm", "slip_ratio", "wall_normal_force_n",
                "grip_margin", "max_tendon_tension_n", "max_servo_torque_nm",
                "servo_torque_limit_nm", "servo_feasible", "stable", "contacts_mean",
                "realtime_factor", "mujoco_version", "max_slope_deg"):
        assert key in report
    assert report["grip_margin"] is None and report["mujoco_version"] == mujoco.__version__
    assert sorted(p.name for p in out.iterdir()) == ["locomotion.json", "scene.xml",
                                                    "trajectory.csv"]
    saved = json.loads((out / "locomotion.json").read_text())
    assert saved["advance_mm"] == report["advance_mm"]
    table = pd.read_csv(out / "trajectory.csv")
    assert list(table.columns[:7]) == ["time_s", "t0_mm", "t1_mm", "t2_mm", "t0_tension_n",
                                      "t1_tension_n", "t2_tension_n"]
    assert table["axial_mm"].iloc[-1] == pytest.approx(report["advance_mm"], abs=1e-3)
    assert (table[["t0_tension_n", "t1_tension_n", "t2_tension_n"]] >= 0).all().all()
    mujoco.MjModel.from_xml_path(str(out / "scene.xml"))  # the scene that ran, as MuJoCo reads it
    assert (tmp_path / "p.png").stat().st_size > 10_000
    from PIL import Image

    with Image.open(tmp_path / "a.gif") as gif:  # as an image viewer reads it
        assert gif.format == "GIF" and gif.n_frames == 80


@pytest.mark.parametrize(("args", "says"), [
    (["--tube-inner-diameter", "15", *GAIT], "--tube-inner-diameter 15 mm: must be wider"),
    (["--tube-inner-diameter", "21", "--slope", "95", *GAIT], "--slope: must be within"),
    (["--tube-inner-diameter", "21", "--wall-friction", "-0.1", *GAIT],
     "--wall-friction: must be within 0..100"),
    (["--tube-inner-diameter", "21", "--frequency", "0", "--amplitude", "20"],
     "--frequency: must be > 0"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33"], "needs --amplitude"),
    (["--tube-inner-diameter", "21", "--frequency", "0.33", "--amplitude", "20",
      "--gait", "walk"], "--gait: must be helical-roll"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, says):
    result = runner.invoke(app, ["locomote", ROBOT, *args, "--out", str(tmp_path / "o")])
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
                                 "--tube-inner-diameter", "21", "--slope", "10"])
    assert result.exit_code == 0, result.output
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.nu == 3 and model.actuator("t0").forcerange[1] == 0.0
    result = runner.invoke(app, ["export", "urdf", ROBOT, "--out", str(tmp_path / "u")])
    assert result.exit_code == 0, result.output
    meshes = sorted((tmp_path / "u" / "meshes").glob("*.stl"))
    assert meshes and all(trimesh.load(m).is_watertight for m in meshes)
    bad = runner.invoke(app, ["export", "mjcf", ROBOT, "--out", str(tmp_path / "r.txt")])
    assert bad.exit_code == 2 and "--out" in bad.stderr
