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
