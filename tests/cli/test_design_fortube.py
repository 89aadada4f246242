"""`ujtool design for-tube` from the command line: the chosen design re-checked the way a
lab would (its parts in trimesh, its robot.yaml through `locomote` and the servo check), the
resume after a stop signal, and one line with exit code 2 for every bad input."""

from __future__ import annotations

import json
import signal
import time

import pandas as pd
import pytest
import trimesh

from tests.support.actuate import ROOT, start_ujtool, ujtool_streams, wait_until
from ujtool.io.description import load

ROBOT = "designs/locomotion-helix.yaml"
TUBE = ["--tube-inner-diameter", "21", "--slope", "30"]
#: A search of the bundled robot's own links around a setting known to climb 30 deg, so
#: that two trials find a design (each trial is a MuJoCo run and its half-step check).
CLIMBS = ["--fix", "links.count=20", "--fix", "links.length=8", "--fix",
          "pitch_in_window=0.54", "--fix", "amplitude_factor=1.34", "--fix", "frequency=0.3",
          "--vary", "actuators.servos.*.spool_radius=8..9"]


@pytest.mark.slow
def test_the_chosen_design_passes_every_check_when_rerun_and_a_second_run_resumes(tmp_path):
    out = tmp_path / "found"
    args = ["design", "for-tube", ROBOT, *TUBE, *CLIMBS, "--trials", "2", "--workers", "0",
            "--out", out]
    code, stdout, stderr = ujtool_streams(*args, "--plot", tmp_path / "pareto.png", "--json")
    assert code == 0, stderr
    report = json.loads(stdout)
    pick = report["chosen"]
    assert pick["feasible"] and pick["outcome"] == "advances"
    assert pick["torque_fraction"] <= 0.7 and pick["grip_margin"] >= 1.5
    assert abs(pick["numerics_change_pct"]) <= 5.0
    assert report["counts"] == {"feasible": 2} and report["computed"] == 2
    assert sorted(p.name for p in out.iterdir()) == [
        "gait.json", "locomotion.json", "parts", "robot.yaml", "study.journal",
        "trials.parquet"]
    # the parts, as a slicer reads them: every solid watertight
    for name in ("joint.stl", "link_01.stl", "base.stl", "assembly.stl"):
        mesh = trimesh.load_mesh(out / "parts" / name)
        assert mesh.is_watertight and mesh.volume > 0, name
    # robot.yaml and gait.json through `locomote`: the reported speed, the servos able
    robot = load(out / "robot.yaml")
    assert robot.n_joints == 20
    code, stdout, stderr = ujtool_streams("locomote", out / "robot.yaml", *TUBE,
                                          "--gait-from", out / "gait.json", "--json")
    assert code == 0, stderr
    again = json.loads(stdout)
    assert again["outcome"] == "advances" and again["servo_feasible"]
    assert again["speed_mm_s"] == pytest.approx(pick["speed_mm_s"], rel=0.02)
    assert again["max_servo_torque_nm"] <= 0.7 * again["servo_torque_limit_nm"]
    assert json.loads((out / "locomotion.json").read_text())["speed_mm_s"] == \
        pytest.approx(again["speed_mm_s"], rel=1e-9)
    trials = pd.read_parquet(out / "trials.parquet")
    assert list(trials["trial"]) == [0, 1] and trials["feasible"].all()
    assert (tmp_path / "pareto.png").stat().st_size > 10_000
    # the same request again: nothing computed, the same design
    code, stdout, stderr = ujtool_streams(*args, "--json")
    assert code == 0, stderr
    resumed = json.loads(stdout)
    assert (resumed["computed"], resumed["resumed"]) == (0, 2)
    assert resumed["chosen"]["values"] == pick["values"]


#: Trials that end before MuJoCo (a 5 Hz gait is beyond any spool): a search of seconds.
QUICK = [ROBOT, *TUBE, "--fix", "frequency=5", "--trials", "8", "--seed", "4"]


def _completed(out) -> int:
    """Trials the search's journal holds finished, read while the search writes it."""
    from ujtool.study.climb_search import finished_trials

    return finished_trials(out)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "search"
    code, _, stderr = ujtool_streams("design", "for-tube", *QUICK, "--workers", "0",
                                     "--out", out)
    assert code == 2 and "no design of the 8 trials" in stderr  # none climbs at 5 Hz
    return pd.read_parquet(out / "trials.parquet")


@pytest.mark.slow
@pytest.mark.parametrize("sig, name, workers, code", [(signal.SIGINT, "Ctrl-C", "0", 130),
                                                      (signal.SIGTERM, "SIGTERM", "2", 143)])
def test_a_stopped_search_resumes_to_the_uninterrupted_result(tmp_path, uninterrupted, sig,
                                                              name, workers, code):
    out = tmp_path / "search"
    proc = start_ujtool("design", "for-tube", *QUICK, "--workers", workers, "--out", out,
                        cwd=ROOT)
    wait_until(lambda: _completed(out) >= 2, proc, "two trials", timeout=120)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert proc.returncode == code, stderr
    assert lines[-1].startswith(f"error: interrupted ({name})"), stderr
    assert not any("Traceback" in line for line in lines), stderr
    stopped = _completed(out)
    assert 2 <= stopped < 8
    started = time.monotonic()
    code2, _, stderr = ujtool_streams("design", "for-tube", *QUICK, "--workers", "0",
                                      "--out", out)
    assert code2 == 2, stderr
    assert f"{8 - stopped} computed now, {stopped} from before" in stderr
    resumed = pd.read_parquet(out / "trials.parquet")
    keys = ["trial", "links.count", "links.length", "pitch_in_window", "amplitude_factor",
            "actuators.servos.*.spool_radius", "reason"]
    pd.testing.assert_frame_equal(resumed[keys], uninterrupted[keys])
    assert time.monotonic() - started < 120


@pytest.mark.parametrize("extra, message", [
    (["--tube-inner-diameter", "14"], "narrower than any design the bounds allow"),
    (["--tube-inner-diameter", "21", "--vary", "links.count=30..10"], "LOW must be below"),
    (["--tube-inner-diameter", "21", "--vary", "joint.bend_limit=10..95"],
     "joint.bend_limit: must be greater than 0 and less than 90"),
    (["--tube-inner-diameter", "21", "--vary", "links.colour=1..2"], "unknown key"),
    (["--tube-inner-diameter", "21", "--trials", "0"], "--trials: expected 1..100000"),
    (["--tube-inner-diameter", "21", "--slope", "95"], "--slope"),
    (["--tube-inner-diameter", "21", "--tube-material", "glass"], "--tube-material"),
    (["--tube-inner-diameter", "21", "--workers", "2", "--scheduler", "tcp://x:1"],
     "--workers: not with --scheduler"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, extra, message):
    code, stdout, stderr = ujtool_streams("design", "for-tube", ROBOT, *extra,
                                          "--out", tmp_path / "out")
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert code == 2, stderr
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / "out").exists()


def test_a_gait_file_drives_locomote_and_actuate_and_is_not_given_twice(tmp_path):
    gait = tmp_path / "gait.json"
    gait.write_text(json.dumps({"name": "helical-roll", "amplitude_mm": 20.0,
                                "frequency_hz": 0.25, "cycles": 2}))
    code, stdout, stderr = ujtool_streams("actuate", ROBOT, "--gait-from", gait, "--dry-run",
                                          "--json")
    assert code == 0, stderr
    assert "0.25 Hz, amplitude 20 mm" in json.loads(stdout)["source"]
    for args in (["locomote", ROBOT, "--tube-inner-diameter", "21"],
                 ["actuate", ROBOT, "--dry-run"]):
        code, _, stderr = ujtool_streams(*args, "--gait-from", gait, "--frequency", "1")
        assert code == 2 and "not with --frequency" in stderr, stderr
    gait.write_text(json.dumps({"name": "helical-roll", "amplitude_mm": 20.0,
                                "frequency_hz": -1}))
    code, _, stderr = ujtool_streams("locomote", ROBOT, "--tube-inner-diameter", "21",
                                     "--gait-from", gait)
    assert code == 2 and "frequency_hz: expected a number of Hz > 0" in stderr, stderr
