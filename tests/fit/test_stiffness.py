"""The joint stiffness from the servos' currents, on simulated data of known stiffness: the
truth simulator works in newtons and its servos read currents through the datasheet's
torque per current."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.stiffness import stiffness_from_currents
from ujtool.io.dataset import read_dataset
from ujtool.truth.simulator import Truth, estimator_equivalent, simulate, write_dataset

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"


def _fit(tmp_path: Path, truth: Truth):
    robot = ujtool.load(ROBOT)
    sim = simulate(robot, trajectory_preset("mixed", robot.tendon_names, 4.0, 6), truth)
    folder = write_dataset(sim, tmp_path / f"k{truth.joint_stiffness_nmm_per_rad:g}", ROBOT)
    eq = estimator_equivalent(truth)  # the description that matches the truth
    described = robot.with_updates({"model.friction": eq["model.friction"],
                                    "model.stretch": eq["model.stretch_mm2"]})
    return stiffness_from_currents(described, read_dataset(folder, robot.tendon_names))


@pytest.mark.parametrize("stiffness", [150.0, 400.0])
def test_the_fitted_stiffness_is_the_simulators(tmp_path, stiffness):
    fit = _fit(tmp_path, replace(Truth(), joint_stiffness_nmm_per_rad=stiffness,
                                 stiffness_scatter=0.0))
    assert fit is not None and fit.tendons == ("p0", "h1", "h2")
    assert fit.joint_stiffness_nmm == pytest.approx(stiffness, rel=0.03)
    assert fit.idle_ma == {"p0": 12.0, "h1": 12.0, "h2": 12.0}
    assert fit.std_nmm < 0.05 * stiffness


def test_no_currents_no_fit(tmp_path):
    robot = ujtool.load(ROBOT)
    sim = simulate(robot, trajectory_preset("single", robot.tendon_names, 4.0, 4), Truth())
    plain = sim.actuation.drop(columns=[c for c in sim.actuation.columns
                                        if c.endswith(".current")])
    folder = write_dataset(replace(sim, actuation=plain), tmp_path / "plain", ROBOT)
    assert stiffness_from_currents(robot, read_dataset(folder, robot.tendon_names)) is None


@pytest.mark.slow
def test_calibrate_writes_the_stiffness_it_fits(tmp_path):
    """`calibrate` fits friction, stretch and the sensor pose, then the stiffness from the
    training samples' currents with the calibrated model, and writes it."""
    from ujtool.fit.calibrate import calibrate

    truth = replace(Truth(seed=5), stiffness_scatter=0.0)
    robot = ujtool.load(ROBOT)
    sim = simulate(robot, trajectory_preset("mixed", robot.tendon_names, 4.0, 6), truth)
    folder = write_dataset(sim, tmp_path / "ds", ROBOT)
    result = calibrate(robot, read_dataset(folder, robot.tendon_names), baseline=False)
    assert result.updates["physics.joint_stiffness"] == pytest.approx(400.0, rel=0.05)
    assert result.to_json()["joint_stiffness"]["samples"] < len(sim.actuation) * 3
    # and the dataset's repeatability floor beside it (fit.repeatability)
    rep = result.to_json()["repeatability"]
    assert rep["pairs"] > 0 and rep["tolerance_mm"] == 0.3 and rep["floor_rmse_mm"] > 0
