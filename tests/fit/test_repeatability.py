"""The repeatability floor on simulated data of known noise and history."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.repeatability import repeatability
from ujtool.io.dataset import read_dataset
from ujtool.truth.simulator import Truth, simulate, write_dataset

ROBOT = Path(__file__).resolve().parents[2] / "designs" / "ujtdcr-170.yaml"
NOISE = 0.3


def _data(tmp_path: Path, **truth):
    robot = ujtool.load(ROBOT)
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, 6)
    table = np.vstack([table, table, table])  # the pattern three times: equal commands
    t = replace(Truth(seed=9), tip_only=True, mocap_noise_mm=NOISE, stiffness_scatter=0.0,
                **truth)
    folder = write_dataset(simulate(robot, table, t), tmp_path / "ds", ROBOT)
    return read_dataset(folder, robot.tendon_names)


def test_without_history_the_floor_is_the_noise(tmp_path):
    rep = repeatability(_data(tmp_path, friction=0.0, dead_band_mm=0.0, backlash_mm=0.0))
    assert rep.all.pairs > 50
    # two independent noisy tips: the RMS distance is sqrt(6) sigma, the floor sqrt(3) sigma
    assert rep.floor_mm == pytest.approx(math.sqrt(3) * NOISE, rel=0.2)
    assert rep.same_way.rms_mm == pytest.approx(rep.different_way.rms_mm, rel=0.35)


def test_with_friction_the_way_it_got_there_shows(tmp_path):
    rep = repeatability(_data(tmp_path, friction=0.12))
    assert rep.same_way.pairs > 10 and rep.different_way.pairs > 10
    # samples reached the other way differ by friction's hysteresis, far beyond the noise
    assert rep.different_way.rms_mm > 2.5 * rep.same_way.rms_mm
    assert rep.same_way.rms_mm < 2 * math.sqrt(6) * NOISE  # noise, and 0.3 mm of command
    assert rep.floor_mm > 2 * math.sqrt(3) * NOISE  # a model without history cannot reach it
    j = rep.to_json()
    assert j["pairs"] == rep.all.pairs and j["floor_rmse_mm"] == pytest.approx(rep.floor_mm,
                                                                             abs=1e-4)


# -- how much of the history a model reproduces -----------------------------------------------

def _scores(robot, dataset):
    from ujtool.fit.problem import CalibrationProblem

    problem = CalibrationProblem(robot, dataset)
    return problem.score(problem.initial, np.arange(len(dataset.samples)))


def test_the_true_description_reproduces_the_history_and_a_frictionless_one_none(tmp_path):
    from ujtool.fit.repeatability import history
    from ujtool.truth.simulator import estimator_equivalent

    truth = replace(Truth(seed=9), tip_only=True, mocap_noise_mm=NOISE, stiffness_scatter=0.0,
                    friction=0.12)
    robot = ujtool.load(ROBOT)
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, 6)
    folder = write_dataset(simulate(robot, np.vstack([table] * 3), truth), tmp_path / "ds",
                           ROBOT)
    data = read_dataset(folder, robot.tendon_names)
    eq = estimator_equivalent(truth)  # the description that matches the truth
    true = robot.with_updates({"model.friction": eq["model.friction"],
                               "model.stretch": eq["model.stretch_mm2"],
                               "sensor.position": eq["sensor.position"],
                               "sensor.rotation": eq["sensor.rotation"]})
    scores = _scores(true, data)
    seen = scores.history
    rep = repeatability(data)
    # the same pairs as the repeatability floor's, the same measured distances
    assert seen.pairs == rep.all.pairs > 50
    assert seen.measured_pair_diff_rms_mm == pytest.approx(rep.all.rms_mm, rel=1e-6)
    # what the noise allows: two independent noisy tips differ by sqrt(6) sigma RMS, which
    # no model explains
    allowed = 1 - 6 * NOISE ** 2 / seen.measured_pair_diff_rms_mm ** 2
    assert 0.8 < allowed < 1.0
    assert seen.fraction_explained > allowed - 0.05
    # the pairs of exactly equal commands: all their difference is history and noise; a
    # frictionless description has none of it
    def exact(s):
        return history(s.commanded_mm, s.model_tip_mm + s.tip_vec_mm, s.model_tip_mm,
                       tolerance_mm=1e-9)

    frictionless = exact(_scores(true.with_updates({"model.friction": 0.0}), data))
    with_friction = exact(scores)
    assert frictionless.pairs == with_friction.pairs > 50
    assert frictionless.model_pair_diff_rms_mm < 1e-6
    assert frictionless.fraction_explained == pytest.approx(0.0, abs=1e-9)
    assert with_friction.fraction_explained > 1 - 6 * NOISE ** 2 / (
        with_friction.measured_pair_diff_rms_mm ** 2) - 0.05


def test_history_by_hand():
    from ujtool.fit.repeatability import history

    commanded = np.array([[0.0, 1.0], [2.0, 0.0], [0.1, 1.1], [2.0, 0.2], [5.0, 5.0]])
    measured = np.array([[0, 0, 0], [5, 0, 0], [3, 0, 0], [5, 4, 0], [9, 9, 9.0]])
    model = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 2, 0], [0, 0, 0.0]])
    h = history(commanded, measured, model)
    # pairs (0, 2) and (1, 3): measured differences 3 and 4, the model's 1 and 2
    assert h.pairs == 2
    assert h.measured_pair_diff_rms_mm == pytest.approx(math.sqrt((9 + 16) / 2))
    assert h.model_pair_diff_rms_mm == pytest.approx(math.sqrt((1 + 4) / 2))
    assert h.unexplained_pair_diff_rms_mm == pytest.approx(math.sqrt((4 + 4) / 2))
    assert h.fraction_explained == pytest.approx(1 - 8 / 25)
    assert "2 pairs" in h.line() and "68 %" in h.line()
    assert history(commanded[:2], measured[:2], model[:2]).pairs == 0
