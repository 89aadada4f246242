"""How a servo's spool follows its goals: a gait within its speed to microns and never as a
jump, one beyond it at the speed limit, its lag reported, its acceleration bounded."""

from __future__ import annotations

import numpy as np
import pytest

from ujtool.actuate.gaits import helical_roll
from ujtool.actuate.profile import ACCELERATION_TIME_S, follow

DT = 5e-4


def test_a_gait_within_the_servos_speed_is_followed_to_microns_without_a_jump():
    t, d = helical_roll(frequency_hz=0.33, amplitude_mm=30.0, cycles=1.0)
    spools = follow(t, d, np.full(3, 65.3), DT)
    assert spools.max_lag_mm < 0.01
    assert len(spools.time_s) == round(t[-1] / DT) + 1
    assert (np.abs(np.diff(spools.spool_mm, axis=0)) / DT).max() <= 65.3 * 1.0001


def test_a_gait_beyond_the_servos_speed_is_followed_at_it():
    t, d = helical_roll(frequency_hz=1.0, amplitude_mm=30.0, cycles=1.0)
    assert (np.abs(np.diff(d, axis=0)) * 50).max() > 180  # 188 mm/s asked
    spools = follow(t, d, np.full(3, 65.3), DT)
    speed = np.abs(np.diff(spools.spool_mm, axis=0)) / DT
    assert speed.max() == pytest.approx(65.3, rel=1e-6)
    assert spools.max_lag_mm > 10.0


def test_a_step_is_taken_at_the_servos_acceleration_and_speed_then_held():
    t = np.arange(51) / 50.0
    goal = np.where(t[:, None] >= 0.1, 5.0, 0.0)  # a 5 mm step at 0.1 s
    spools = follow(t, goal, np.array([65.0]), DT)
    v = np.diff(spools.spool_mm[:, 0]) / DT
    assert np.abs(np.diff(v)).max() / DT <= 65.0 / ACCELERATION_TIME_S * 1.0001
    assert np.abs(v).max() <= 65.0 * 1.0001
    assert spools.spool_mm[-1, 0] == pytest.approx(5.0, abs=1e-3)  # it arrives
    assert spools.spool_mm[:, 0].max() <= 5.0 + 0.05  # and barely overshoots
