"""`ujtool evaluate`: a description scored against a dataset, with both published figures
(tip RMSE raw and with the mean offset removed), checked against a simulation of known
noise and against the invariance that defines the second figure."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.io.description_text import dump_description
from ujtool.truth.simulator import Truth, estimator_equivalent, simulate, write_dataset

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"
NOISE = 0.3  # mm, per coordinate of the tracked tip


@pytest.fixture(scope="module")
def tip_data(tmp_path_factory):
    """Tip-only data of a robot the estimator describes exactly (no scatter, no friction
    or stretch beyond what the description says), and that description."""
    folder = tmp_path_factory.mktemp("ev")
    robot = ujtool.load(ROBOT)
    truth = replace(Truth(seed=2), stiffness_scatter=0.0, tip_only=True, mocap_noise_mm=NOISE)
    sim = simulate(robot, trajectory_preset("mixed", robot.tendon_names, 4.0, 6), truth)
    data = write_dataset(sim, folder / "ds", ROBOT)
    eq = estimator_equivalent(truth)
    described = robot.with_updates({"model.friction": eq["model.friction"],
                                    "model.stretch": eq["model.stretch_mm2"],
                                    "sensor.position": eq["sensor.position"],
                                    "sensor.rotation": eq["sensor.rotation"]})
    return data, described, folder


def _run(robot, data, folder, name: str) -> dict:
    path = folder / f"{name}.yaml"
    path.write_text(dump_description(robot))
    result = runner.invoke(app, ["evaluate", str(path), str(data), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_the_true_description_scores_at_the_noise(tip_data):
    data, robot, folder = tip_data
    r = _run(robot, data, folder, "true")
    expected = math.sqrt(3) * NOISE  # RMS length of the 3-D noise vector
    assert r["tip_rmse_mm"] == pytest.approx(expected, rel=0.25)
    assert r["tip_rmse_offset_removed_mm"] <= r["tip_rmse_mm"]
    assert r["tip_rmse_pct"] == pytest.approx(100 * r["tip_rmse_mm"] / 170.0)
    assert r["measured"] == "tip" and r["samples"] == len(
        (data / "actuation.csv").read_text().splitlines()) - 1


def test_a_constant_offset_moves_only_the_raw_figure(tip_data):
    data, robot, folder = tip_data
    base = _run(robot, data, folder, "true")
    x, y, z = robot.sensor.position
    shifted = _run(robot.with_updates({"sensor.position": [x + 5.0, y, z]}), data, folder,
                   "shifted")
    assert shifted["tip_rmse_offset_removed_mm"] == pytest.approx(
        base["tip_rmse_offset_removed_mm"], abs=1e-9)
    assert shifted["tip_rmse_mm"] > base["tip_rmse_mm"] + 3.0
    assert shifted["mean_offset_mm"][0] == pytest.approx(base["mean_offset_mm"][0] + 5.0,
                                                         abs=1e-9)


def test_the_table_says_both_figures(tip_data):
    data, robot, folder = tip_data
    path = folder / "true.yaml"
    path.write_text(dump_description(robot))
    result = runner.invoke(app, ["evaluate", str(path), str(data)])
    assert result.exit_code == 0 and "with the mean offset removed" in result.stdout
    bad = runner.invoke(app, ["evaluate", str(path), str(folder / "missing")])
    assert bad.exit_code == 2 and bad.stderr.startswith("error:")


def test_estimate_input_of_a_dataset_scores_it_like_evaluate(tip_data):
    """`estimate --input` of a dataset's actuation.csv (tip.csv beside it) gives both
    figures too, equal to `evaluate`'s; a bare actuation table gets none."""
    data, robot, folder = tip_data
    scored = _run(robot, data, folder, "true")
    path = folder / "true.yaml"
    result = runner.invoke(app, ["estimate", str(path), "--input",
                                 str(data / "actuation.csv"), "--json"])
    assert result.exit_code == 0, result.output
    measured = json.loads(result.stdout)["measured"]
    for key in ("tip_rmse_mm", "tip_rmse_offset_removed_mm", "tip_rmse_pct", "mean_offset_mm"):
        assert measured[key] == pytest.approx(scored[key], abs=1e-9), key
    text = runner.invoke(app, ["estimate", str(path), "--input", str(data / "actuation.csv"),
                               "--out", str(folder / "shapes.csv")])
    assert "with the mean offset removed" in text.stdout
    bare = folder / "bare"
    bare.mkdir()
    (bare / "actuation.csv").write_text((data / "actuation.csv").read_text())
    alone = runner.invoke(app, ["estimate", str(path), "--input", str(bare / "actuation.csv"),
                                "--json"])
    assert alone.exit_code == 0 and "measured" not in json.loads(alone.stdout)
