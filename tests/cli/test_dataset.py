"""From the instruments' own files to a calibration, on the command line.

``simulate --instruments`` writes what a bench run leaves behind (an actuate log with
holds, an FBGS Illumisense log at 100 Hz on a clock 3.217 s ahead in UTC+1 with a cut last
line and flagged samples, a Motive export on a clock 1.84 s behind in UTC-5 with gaps);
``dataset`` makes a SPEC dataset of it and ``calibrate`` must then recover the truth as
well as it does from the SPEC dataset the truth simulator writes for the same held
commands directly. The last test runs the README's chain: actuate on the servo emulator,
the instruments simulated for that log, dataset, calibrate.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.model.kinematics import euler_xyz

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"
SAMPLE_S = 0.01  # one FBGS sample at 100 Hz


def cli(*args: object) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def calibrated(dataset: Path, out: Path) -> dict:
    code, stdout, stderr = cli("calibrate", ROBOT, dataset, "--out", out, "--no-baseline",
                               "--json")
    assert code == 0, stderr
    return json.loads(stdout)


def subset(dataset: Path, folder: Path, measured: str) -> Path:
    """A copy of ``dataset`` with one of its measurements (fbg.csv or tip.csv)."""
    folder.mkdir()
    for name in ("actuation.csv", measured, "meta.yaml"):
        (folder / name).write_bytes((dataset / name).read_bytes())
    return folder


@pytest.fixture(scope="module")
def bench(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bench") / "bench"
    code, _, stderr = cli("simulate", ROBOT, "--instruments", "--hold", "1.0", "--steps", "4",
                          "--out", folder)
    assert code == 0, stderr
    return folder


@pytest.fixture(scope="module")
def built(bench, tmp_path_factory) -> tuple[Path, dict, str]:
    out = tmp_path_factory.mktemp("ds") / "ds"
    code, stdout, stderr = cli("dataset", ROBOT, "--run", bench / "run", "--fbgs",
                               bench / "shapes.txt", "--fbgs-utc-offset", "1", "--mocap",
                               bench / "take.csv", "--mocap-utc-offset", "-5", "--out", out,
                               "--plot", out.parent / "alignment.png", "--json")
    assert code == 0, stderr
    return out, json.loads(stdout), stderr


@pytest.mark.slow
def test_the_instruments_defects_are_warned_about_in_counts(built) -> None:
    _, _, stderr = built
    assert "skipped the last line" in stderr and "cut short" in stderr
    assert "non-zero error status" in stderr
    assert "not tracked (empty or NaN cells, lines " in stderr
    assert "Traceback" not in stderr


def test_one_sample_per_hold_and_both_clocks_within_one_fbgs_sample(bench, built) -> None:
    out, summary, _ = built
    truth = yaml.safe_load((bench / "truth.yaml").read_text())["clocks"]
    fbgs, mocap = summary["alignment"]
    assert fbgs["offset_s"] == pytest.approx(truth["fbgs_clock_offset_s"], abs=SAMPLE_S)
    assert mocap["offset_s"] == pytest.approx(truth["mocap_clock_offset_s"], abs=SAMPLE_S)
    assert not fbgs["ambiguous"] and not mocap["ambiguous"]
    names = list(ujtool.load(ROBOT).tendon_names)
    poses = trajectory_preset("mixed", names, 4.0, 4)  # what simulate's bench ran
    poses = poses[np.r_[True, np.any(np.diff(poses, axis=0) != 0, axis=1)]]
    table = pd.read_csv(out / "actuation.csv")
    assert summary["samples"] == summary["holds"] == len(table) == len(poses)
    np.testing.assert_allclose(table[names].to_numpy(), poses, atol=1e-4)
    fbg = pd.read_csv(out / "fbg.csv")
    assert set(fbg["sample"]) == set(table["sample"])
    assert np.diff(fbg[fbg["sample"] == 0]["s"]).min() == pytest.approx(1.0)  # mm, not cm
    assert len(pd.read_csv(out / "tip.csv")) == len(table)
    meta = yaml.safe_load((out / "meta.yaml").read_text())
    assert meta["robot"] == str(ROBOT) and "start_utc" in meta
    assert (out.parent / "alignment.png").stat().st_size > 10_000
    # the dataset reads as any other (calibrate's reader, strict)
    ujtool.io.dataset.read_dataset(out, names)


@pytest.mark.slow
def test_calibrate_recovers_the_truth_as_from_the_spec_dataset(bench, built, tmp_path) -> None:
    """Friction, stretch and sensor pose from the instruments' files, against the same
    fit on the truth simulator's SPEC dataset of the held commands (its own noise)."""
    out, _, _ = built
    ours = calibrated(subset(out, tmp_path / "fbg-only", "fbg.csv"), tmp_path / "ours.yaml")
    holds = pd.read_csv(out / "actuation.csv")[["sample", "time", "p0", "h1", "h2"]]
    holds.to_csv(tmp_path / "holds.csv", index=False)
    spec = tmp_path / "spec"
    code, _, stderr = cli("simulate", ROBOT, "--trajectory", tmp_path / "holds.csv", "--out",
                          spec)
    assert code == 0, stderr
    direct = calibrated(spec, tmp_path / "direct.yaml")
    p, q = ours["parameters"], direct["parameters"]
    assert p["model.friction"] == pytest.approx(0.12, abs=0.005)
    assert p["model.friction"] == pytest.approx(q["model.friction"], abs=0.003)
    assert p["model.stretch"] == pytest.approx(q["model.stretch"], rel=0.1)
    np.testing.assert_allclose(p["sensor.position"][:2], [1.5, -1.0], atol=0.05)
    np.testing.assert_allclose(p["sensor.rotation"], [1.0, -1.5, 12.0], atol=0.2)
    assert ours["test"]["tip_error_mm"]["mean"] <= direct["test"]["tip_error_mm"]["mean"]


@pytest.mark.slow
def test_a_fibre_along_x_calibrates(tmp_path) -> None:
    """The FBGS frame often has the fibre along x: a 90 deg misregistration about y."""
    bench = tmp_path / "bench"
    code, _, stderr = cli("simulate", ROBOT, "--instruments", "--hold", "1.0", "--steps", "3",
                          "--effect", "sensor_pose=1.5,-1,0.5,0,90,12,2", "--out", bench)
    assert code == 0, stderr
    code, _, stderr = cli("dataset", ROBOT, "--run", bench / "run", "--fbgs",
                          bench / "shapes.txt", "--fbgs-utc-offset", "1", "--out",
                          tmp_path / "ds", "--fibre-ends-at-tip")
    assert code == 0, stderr
    fbg = pd.read_csv(tmp_path / "ds" / "fbg.csv")
    straight = fbg[fbg["sample"] == 0]
    assert np.ptp(straight["x"]) > 100 > 5 > np.ptp(straight["z"])  # along x, not z
    result = calibrated(tmp_path / "ds", tmp_path / "cal.yaml")
    p = result["parameters"]
    fitted = euler_xyz(np.radians(p["sensor.rotation"]))
    true = euler_xyz(np.radians([0.0, 90.0, 12.0]))
    angle = np.degrees(np.arccos(np.clip((np.trace(fitted.T @ true) - 1) / 2, -1, 1)))
    assert angle < 0.3
    assert p["model.friction"] == pytest.approx(0.12, abs=0.01)
    assert result["test"]["tip_error_mm"]["mean"] < 0.3


def test_motion_capture_alone_calibrates(bench, built, tmp_path) -> None:
    """tip.csv from the Motive export alone: friction from a tracked tip."""
    out, _, _ = built
    result = calibrated(subset(out, tmp_path / "tip-only", "tip.csv"), tmp_path / "cal.yaml")
    assert result["parameters"]["model.friction"] == pytest.approx(0.12, abs=0.02)
    assert result["test"]["tip_error_mm"]["mean"] < 0.5


@pytest.mark.parametrize("args, words", [
    (["--mocap", "{b}/shapes.txt"], "not a motion-capture export"),
    (["--fbgs", "{b}/take.csv"], "expected a date"),
    (["--fbgs", "{b}/shapes.txt"], "does not overlap the run in time.*--fbgs-utc-offset 1"),
    (["--mocap", "{b}/take.csv", "--mocap-utc-offset", "-5", "--settle", "-1"], "--settle"),
    (["--fbgs", "{b}/shapes.txt", "--fbgs-utc-offset", "20"], "--fbgs-utc-offset"),
    ([], "give --fbgs SHAPES.txt and/or --mocap"),
    (["--mocap", "{b}/take.csv", "--fibre-ends-at-tip"], "--fibre-ends-at-tip goes with"),
])
def test_bad_input_is_one_line_and_writes_nothing(bench, tmp_path, args, words) -> None:
    import re

    out = tmp_path / "ds"
    code, stdout, stderr = cli("dataset", ROBOT, "--run", bench / "run", "--out", out,
                               *[a.format(b=bench) for a in args])
    assert code == 2 and stdout == ""
    errors = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and re.search(words, errors[0]), stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_the_readme_chain_on_the_servo_emulator(tmp_path) -> None:
    """actuate --trajectory --hold on the emulator, the instruments simulated for that log,
    dataset, calibrate: every hold a sample, the clock found."""
    from tests.support.actuate import robot_file
    from tests.support.emulator import Emulator

    with Emulator([1, 2, 3], taut_at=0.0, stiffness=0.5) as emu:
        robot = robot_file(tmp_path, emu.port)
        code, _, stderr = cli("actuate", robot, "--trajectory", "single", "--peak", "4",
                              "--steps", "4", "--hold", "0.6", "--rate", "100", "--log",
                              tmp_path / "run")
        assert code == 0, stderr
    code, _, stderr = cli("simulate", robot, "--instruments", "--run", tmp_path / "run",
                          "--out", tmp_path / "bench")
    assert code == 0, stderr
    assert not (tmp_path / "bench" / "run").exists()
    code, stdout, stderr = cli("dataset", robot, "--run", tmp_path / "run", "--fbgs",
                               tmp_path / "bench" / "shapes.txt", "--fbgs-utc-offset", "1",
                               "--out", tmp_path / "ds", "--json")
    assert code == 0, stderr
    summary = json.loads(stdout)
    assert summary["alignment"][0]["offset_s"] == pytest.approx(3.217, abs=SAMPLE_S)
    assert summary["samples"] == summary["holds"] == 19 and not summary["dropped"]
    result = calibrated(tmp_path / "ds", tmp_path / "cal.yaml")
    assert result["parameters"]["model.friction"] == pytest.approx(0.12, abs=0.02)


def test_force_over_an_earlier_dataset_leaves_no_stale_measurements(bench, tmp_path) -> None:
    """A tip-only dataset rewritten with --force from the FBGS log: its old tip.csv goes
    (it would be read with the new samples)."""
    out = tmp_path / "ds"
    common = ["dataset", ROBOT, "--run", bench / "run", "--out", out]
    assert cli(*common, "--mocap", bench / "take.csv", "--mocap-utc-offset", "-5")[0] == 0
    assert (out / "tip.csv").is_file()
    code, _, stderr = cli(*common, "--fbgs", bench / "shapes.txt", "--fbgs-utc-offset", "1")
    assert code == 2 and "not empty" in stderr
    assert cli(*common, "--fbgs", bench / "shapes.txt", "--fbgs-utc-offset", "1",
               "--force")[0] == 0
    assert sorted(p.name for p in out.iterdir()) == ["actuation.csv", "fbg.csv", "meta.yaml"]


def test_a_vicon_take_without_wall_clock_is_found_in_the_whole_recording(bench, tmp_path):
    """The same tip as a Vicon Nexus CSV (frame numbers only): the offset is where the run
    starts in the recording, found over every overlapping lag."""
    from ujtool.instruments import InstrumentWarning
    from ujtool.instruments.mocap import read_mocap, write_vicon

    with pytest.warns(InstrumentWarning, match="not tracked"):
        take = read_mocap(bench / "take.csv")
    write_vicon(tmp_path / "vicon.csv", np.arange(len(take.time)) / 120.0, take.points,
                rate_hz=120.0)
    code, stdout, stderr = cli("dataset", ROBOT, "--run", bench / "run", "--mocap",
                               tmp_path / "vicon.csv", "--out", tmp_path / "ds", "--json")
    assert code == 0, stderr
    (a,) = json.loads(stdout)["alignment"]
    # the simulated take starts 1.1 s before the run (host time)
    assert not a["absolute"] and a["offset_s"] == pytest.approx(1.1, abs=SAMPLE_S)
