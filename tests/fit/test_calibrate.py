"""Calibration on simulated data with known truth, tip-only data, and every bad input."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.errors import InputError
from ujtool.fit.calibrate import CalibrationWarning, Calibrator, block_split, calibrate
from ujtool.io.dataset import DataWarning, read_dataset
from ujtool.truth.simulator import Truth, simulate, write_dataset

ROBOT = "designs/ujtdcr-170.yaml"
# Known friction, stretch and sensor pose; no other effects (no stiffness scatter).
TRUTH = Truth(seed=11, stiffness_scatter=0.0, friction=0.12, stretch_mm_per_n=0.02,
              sensor_position_mm=(1.5, -1.0, 0.5), sensor_rotation_deg=(1.0, -1.5, 12.0),
              arc_offset_mm=2.0)
NOISE_FLOOR_TIP = TRUTH.noise_mm + TRUTH.noise_growth * 170.0  # FBG noise std at the tip


def _dataset(folder: Path, preset: str, truth: Truth = TRUTH, steps: int = 6) -> Path:
    robot = ujtool.load(ROBOT)
    sim = simulate(robot, trajectory_preset(preset, robot.tendon_names, 4.0, steps), truth)
    return write_dataset(sim, folder, ROBOT)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory) -> Path:
    return _dataset(tmp_path_factory.mktemp("mixed"), "mixed")


@pytest.fixture(scope="module")
def fitted(mixed):
    robot = ujtool.load(ROBOT)
    return calibrate(robot, read_dataset(mixed, robot.tendon_names))


@pytest.mark.slow
def test_recovers_friction_sensor_pose_and_reaches_the_noise_floor(fitted):
    p = fitted.params
    assert abs(p[0] - TRUTH.friction) < 0.10 * TRUTH.friction
    assert abs(p[7] - TRUTH.sensor_rotation_deg[2]) < 1.0          # fibre roll
    assert np.linalg.norm(p[2:5] - TRUTH.sensor_position_mm) < 0.5
    test_tip = fitted.after["test"].tip_mm.mean()
    assert test_tip < 2 * NOISE_FLOOR_TIP
    assert fitted.before["test"].tip_mm.mean() > 5 * test_tip


def test_friction_and_stretch_are_told_apart_with_reversals(fitted):
    """Friction is recovered (not absorbed into stretch) and stretch comes out of the right
    size. Stretch is the weaker signal (about 0.1 mm of tendon here), and the truth stretches
    with the mean tension along the tendon where the model uses the base tension, so its
    band is wider."""
    equivalent = TRUTH.stretch_mm_per_n * TRUTH.joint_stiffness_nmm_per_rad  # mm^2
    assert abs(fitted.params[0] - TRUTH.friction) < 0.10 * TRUTH.friction
    assert abs(fitted.params[1] - equivalent) < 0.40 * equivalent
    assert fitted.notes == ()
    assert abs(fitted.corr[0, 1]) < 0.95


def test_frictionless_baseline_is_worse_on_the_same_held_out_samples(fitted):
    np.testing.assert_array_equal(fitted.baseline["test"].samples, fitted.after["test"].samples)
    assert fitted.baseline["test"].tip_mm.mean() > 1.5 * fitted.after["test"].tip_mm.mean()


def test_uncertainties_are_finite_and_small(fitted):
    assert np.all(np.isfinite(fitted.std[fitted.free])) and fitted.std[0] < 0.01
    assert np.isnan(fitted.std[8])  # tied to the fibre's end, not fitted


def test_a_fibre_that_ends_at_the_tip_fixes_the_arc_offset(fitted):
    """meta.yaml fibre_ends_at_tip: the arc offset is the backbone's length minus the
    fibre's, so it is exact (the simulated fibre's last grating is at the tip)."""
    assert not fitted.free[8]
    assert fitted.params[8] == pytest.approx(TRUTH.arc_offset_mm, abs=1e-4)


def test_without_reversals_the_report_warns(tmp_path):
    folder = _dataset(tmp_path / "pull", "pull", steps=10)
    robot = ujtool.load(ROBOT)
    with pytest.warns(CalibrationWarning, match="cannot be told apart"):
        result = calibrate(robot, read_dataset(folder, robot.tendon_names), baseline=False)
    assert result.notes


def test_tip_only_tracking_data_calibrates(tmp_path, mixed):
    """A motion-capture marker at the tip (tip.csv in the tracker frame) instead of FBG."""
    folder = tmp_path / "tip"
    folder.mkdir()
    for name in ("actuation.csv", "meta.yaml"):
        (folder / name).write_text((mixed / name).read_text())
    fbg = pd.read_csv(mixed / "fbg.csv")
    at = 170.0 - TRUTH.arc_offset_mm
    tips = [{"sample": s, **{c: float(np.interp(at, g["s"], g[c])) for c in "xyz"}}
            for s, g in fbg.groupby("sample")]
    pd.DataFrame(tips).to_csv(folder / "tip.csv", index=False)
    robot = ujtool.load(ROBOT)
    data = read_dataset(folder, robot.tendon_names)
    assert data.fbg is None and data.tip is not None
    result = calibrate(robot, data, baseline=False)
    assert abs(result.params[0] - TRUTH.friction) < 0.15 * TRUTH.friction
    assert not result.free[8]  # the arc offset cannot be seen from the tip alone
    assert result.after["test"].tip_mm.mean() < 2 * NOISE_FLOOR_TIP


def test_a_tip_marker_beside_the_fibre_is_named_as_unused(tmp_path, mixed):
    """Nothing silently ignored: with fbg.csv and tip.csv both present the fit uses the
    fibre and says that the marker was not used."""
    folder = tmp_path / "both"
    folder.mkdir()
    for name in ("actuation.csv", "fbg.csv", "meta.yaml"):
        (folder / name).write_text((mixed / name).read_text())
    fbg = pd.read_csv(mixed / "fbg.csv")
    last = fbg.groupby("sample").tail(1)[["sample", "x", "y", "z"]]
    last.to_csv(folder / "tip.csv", index=False)
    robot = ujtool.load(ROBOT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = calibrate(robot, read_dataset(folder, robot.tendon_names), baseline=False)
    assert any("tip.csv is not used" in n for n in result.notes)
    assert result.free[2:8].all()  # the fibre's fit: the registration is free


def test_split_is_contiguous_reproducible_and_disjoint():
    a, b = block_split(100, 0.3, seed=5), block_split(100, 0.3, seed=5)
    assert a.test_blocks == b.test_blocks
    assert set(a.train).isdisjoint(a.test) and len(a.train) + len(a.test) == 100
    for block in a.blocks:
        assert np.all(np.diff(block) == 1)


@pytest.mark.slow
def test_cli_writes_the_calibrated_description_keeping_everything_else(tmp_path, mixed):
    out, report = tmp_path / "cal.yaml", tmp_path / "report"
    result = CliRunner().invoke(app, ["calibrate", ROBOT, str(mixed), "--out", str(out),
                                      "--report", str(report), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert set(data["parameters"]) >= {"model.friction", "sensor.position"}
    assert {"mean", "std"} <= set(data["train"]["tip_error_mm"])
    assert {"mean", "std"} <= set(data["test"]["tip_error_mm"]) and "mean" in data["test"][
        "tip_error_pct"]
    text = out.read_text()
    original = Path(ROBOT).read_text()
    assert "# The paper's 170 mm prototype" in text  # comments kept
    new, old = yaml.safe_load(text), yaml.safe_load(original)
    assert new["tendons"] == old["tendons"] and new["actuators"] == old["actuators"]
    assert new["model"]["friction"] == pytest.approx(data["parameters"]["model.friction"])
    assert ujtool.load(out).model.friction > 0
    for name in ("report.md", "shapes.png", "tip_error.png", "arc_error.png"):
        assert (report / name).is_file()
    md = (report / "report.md").read_text()
    assert "frictionless baseline" in md
    assert "| sensor.arc_offset | 2 | 2 | fibre end |" in md  # tied, and the report says why
    assert data["uncertainty"]["sensor.arc_offset"] is None


def test_refit_writes_the_model_fitted_on_every_sample(tmp_path, mixed, fitted):
    """--refit: the held-out figures stay the training fit's (the same as without it), the
    values written are the ones a fit of every sample reaches (an independent fit from the
    description, not from the training fit, lands there too), and the JSON says so."""
    out = tmp_path / "cal.yaml"
    result = CliRunner().invoke(app, ["calibrate", ROBOT, str(mixed), "--out", str(out),
                                      "--refit", "--no-baseline", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    samples = len(pd.read_csv(mixed / "actuation.csv"))
    assert data["refit"]["samples"] == samples and data["refit"]["converged"]
    assert data["refit"]["parameters"] == data["parameters"]
    assert data["test"]["tip_error_mm"]["mean"] == pytest.approx(
        float(fitted.after["test"].tip_mm.mean()))
    robot = ujtool.load(ROBOT)
    every = Calibrator().fit(robot, read_dataset(mixed, robot.tendon_names))
    model = ujtool.load(out).model
    written = np.array([model.friction, model.stretch])
    # the same optimum as a fit of every sample, closer to it than the training fit is
    np.testing.assert_allclose(written, every.params_[:2], rtol=0.02)
    relative = [np.abs(v / every.params_[:2] - 1).max() for v in (written, fitted.params[:2])]
    assert relative[0] < relative[1]


# -- bad input -----------------------------------------------------------------------------

@pytest.fixture()
def copy_of(tmp_path, mixed):
    def make(edit=None, drop=()) -> Path:
        folder = tmp_path / "ds"
        folder.mkdir(exist_ok=True)
        for name in ("actuation.csv", "fbg.csv", "meta.yaml"):
            if name not in drop:
                (folder / name).write_text((mixed / name).read_text())
        if edit:
            edit(folder)
        return folder
    return make


def _edit_csv(name, fn):
    def edit(folder):
        frame = pd.read_csv(folder / name)
        fn(frame).to_csv(folder / name, index=False)
    return edit


@pytest.mark.parametrize("drop,edit,words", [
    (("fbg.csv",), None, "needs fbg.csv"),
    (("actuation.csv",), None, "actuation.csv: file not found"),
    ((), _edit_csv("fbg.csv", lambda f: f.drop(columns=["z"])), "fbg.csv: missing column 'z'"),
    ((), _edit_csv("actuation.csv", lambda f: f.rename(columns={"h2": "h3"})),
     "missing column 'h2'"),
    ((), _edit_csv("fbg.csv", lambda f: f[f["sample"] < 40]), "disagree on"),
    ((), lambda d: (d / "meta.yaml").write_text("robot: x\ncolour: red\n"),
     "meta.yaml: colour: unknown key"),
    ((), lambda d: (d / "meta.yaml").write_text("fibre_ends_at_tip: 3\n"),
     "meta.yaml: fibre_ends_at_tip: expected true or false"),
])
def test_bad_datasets_are_one_line_errors(copy_of, drop, edit, words):
    folder = copy_of(edit, drop)
    with pytest.raises(InputError, match=words):
        read_dataset(folder, ujtool.load(ROBOT).tendon_names)


def test_isolated_bad_rows_are_named_and_excluded(copy_of):
    def edit(folder):
        _edit_csv("fbg.csv", lambda f: f[f["sample"] != 7])(folder)
        _edit_csv("actuation.csv", lambda f: f.assign(
            h1=f["h1"].where(f["sample"] != 9, np.nan)))(folder)
    folder = copy_of(edit)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data = read_dataset(folder, ujtool.load(ROBOT).tendon_names)
    text = " ".join(str(w.message) for w in caught if issubclass(w.category, DataWarning))
    assert "samples 9" in text and "7" in text
    assert 7 not in data.samples and 9 not in data.samples


def test_too_few_distinct_commands_is_an_error(copy_of):
    """Tip-only, three samples (two to train): 6 coordinates for 11 parameters (the base
    nine but the arc offset, and the tip marker's offset). The same three commands recorded
    twice more add no information: still refused."""
    robot = ujtool.load(ROBOT)
    folder = copy_of(_edit_csv("actuation.csv", lambda f: f[f["sample"] < 3]))
    fbg = pd.read_csv(folder / "fbg.csv")
    tips = (fbg[fbg["sample"] < 3].sort_values("s").groupby("sample").last()
            .reset_index()[["sample", "x", "y", "z"]])
    tips.to_csv(folder / "tip.csv", index=False)
    (folder / "fbg.csv").unlink()
    with pytest.raises(InputError, match="2 training samples measure 6 coordinates, too few"):
        calibrate(robot, read_dataset(folder, robot.tendon_names))
    act = pd.read_csv(folder / "actuation.csv")
    more = pd.concat([act, act.assign(sample=act["sample"] + 100),
                      act.assign(sample=act["sample"] + 200)])
    more.to_csv(folder / "actuation.csv", index=False)
    pd.concat([tips, tips.assign(sample=tips["sample"] + 100),
               tips.assign(sample=tips["sample"] + 200)]).to_csv(folder / "tip.csv", index=False)
    with pytest.raises(InputError, match="distinct commands measure .* too few"):
        calibrate(robot, read_dataset(folder, robot.tendon_names))


def test_parameters_the_data_cannot_see_are_named_and_forced_only_with_a_warning(copy_of):
    """A fibre whose every point sits at one place: a turn of the sensor about that point
    changes no residual. Calibration names the rotation and the rank and writes nothing;
    with ``force`` it goes on, warns, and gives the rotation an unbounded uncertainty
    (the identified position a finite one)."""
    robot = ujtool.load(ROBOT)
    folder = copy_of(_edit_csv("fbg.csv", lambda f: f.assign(x=0.0, y=0.0, z=0.0)))
    data = read_dataset(folder, robot.tendon_names)
    with pytest.raises(InputError, match=r"cannot identify sensor\.rotation\.x, "
                       r"sensor\.rotation\.y, sensor\.rotation\.z: .* rank 5 for 8"):
        calibrate(robot, data, baseline=False)
    with pytest.warns(CalibrationWarning, match="cannot identify sensor.rotation"):
        result = calibrate(robot, data, baseline=False, force=True)
    std = dict(zip(result.names, result.std, strict=True))
    assert all(np.isinf(std[f"sensor.rotation.{a}"]) for a in "xyz")
    assert all(np.isfinite(std[f"sensor.position.{a}"]) for a in "xyz")
    assert result.to_json()["uncertainty"]["sensor.rotation.x"] == float("inf")


def test_cli_bad_dataset_exit_2(tmp_path):
    result = CliRunner().invoke(app, ["calibrate", ROBOT, str(tmp_path / "nope"), "--out",
                                      str(tmp_path / "o.yaml")])
    assert result.exit_code == 2 and "not a dataset folder" in result.stderr
    assert not (tmp_path / "o.yaml").exists()


def test_cli_keeps_a_crlf_description_crlf(tmp_path):
    """The calibrated description of a CRLF file (saved on Windows) is CRLF throughout."""
    robot = tmp_path / "robot.yaml"
    robot.write_bytes(Path(ROBOT).read_text().replace("\n", "\r\n").encode())
    out = tmp_path / "cal.yaml"
    result = CliRunner().invoke(app, ["calibrate", str(robot), "calibration/example",
                                      "--out", str(out), "--no-baseline"])
    assert result.exit_code == 0, result.output
    data = out.read_bytes()
    assert data.count(b"\r\n") == data.count(b"\n") > 20
    assert ujtool.load(out).model.friction > 0


def test_samples_logged_before_the_servos_settled_are_reported(tmp_path, mixed):
    """Servo positions beside the commands (as actuate logs them): a sample whose measured
    position lags its command by more than 0.2 mm was taken while the robot moved."""
    folder = tmp_path / "lagging"
    folder.mkdir()
    for name in ("fbg.csv", "meta.yaml"):
        (folder / name).write_text((mixed / name).read_text())
    act = pd.read_csv(mixed / "actuation.csv")
    lag = np.zeros(len(act))
    lag[[10, 11, 40]] = [0.5, 0.3, 0.9]               # three samples still moving
    for t in ("p0", "h1", "h2"):
        act[f"{t}.position"] = act[t] - (lag if t == "h1" else 0.0)
    act.to_csv(folder / "actuation.csv", index=False)
    robot = ujtool.load(ROBOT)
    with pytest.warns(CalibrationWarning, match=r"3 of \d+ samples were not settled.*0\.90 mm"):
        result = calibrate(robot, read_dataset(folder, robot.tendon_names), baseline=False)
    js = result.to_json()
    assert js["settling"] == {"tolerance_mm": 0.2, "unsettled": 3, "max_lag_mm": 0.9,
                              "first": 10}
    assert js["convergence"]["converged"] and js["convergence"]["shapes_not_converged"] == 0


def test_a_dataset_without_servo_positions_says_nothing_of_settling(fitted):
    assert fitted.to_json()["settling"] is None
