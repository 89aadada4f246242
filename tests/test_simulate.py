"""The truth simulator: an independent implementation that agrees with the estimator where
their physics coincide, and adds the effects the estimator lacks with the right signs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import ujtool
from ujtool.data import read_dataset
from ujtool.errors import InputError
from ujtool.model.kinematics import euler_xyz, tip_position
from ujtool.simulate import (
    Truth,
    actuator_output,
    simulate,
    trajectory_preset,
    truth_with,
    write_dataset,
)

IDEAL = Truth(stiffness_scatter=0.0, stretch_mm_per_n=2e-3, noise_mm=0.0, noise_growth=0.0,
              sensor_position_mm=(0, 0, 0), sensor_rotation_deg=(0, 0, 0), arc_offset_mm=0.0)


def _tips(sim, robot):
    return np.array([tip_position(q, robot.link_lengths) for q in sim.joint_angles])


@pytest.mark.parametrize("mu", [0.0, 0.15])
def test_truth_agrees_with_the_estimator_where_the_physics_coincide(prototype, mu):
    """Two independent implementations (world-frame way-point forces + scipy root vs local
    per-joint terms + Newton) of the same physics give the same shapes."""
    table = trajectory_preset("single", prototype.tendon_names, 4.0, steps=4)
    truth = truth_with({"friction": str(mu)}, IDEAL)
    sim = simulate(prototype, table, truth)
    # The estimator's stretch (mm^2) is joint stiffness x tendon compliance.
    stretch = truth.joint_stiffness_nmm_per_rad * truth.stretch_mm_per_n
    est = ujtool.Estimator(prototype.with_updates({"model.friction": mu, "model.stretch": stretch}))
    shapes = list(est.estimate_sequence(table))
    gap = np.linalg.norm(_tips(sim, prototype) - np.array([s.tip_mm for s in shapes]), axis=1)
    # What remains: the truth stretches with the mean tension along the tendon, the
    # estimator with the base tension (SPEC 3.4).
    assert gap.max() < 0.05


def test_gravity_and_payload_bend_the_robot_along_gravity(prototype):
    table = np.full((1, 3), -5.0)  # tendons let out: only the load bends the robot
    for effect in ({"gravity": "1"}, {"payload": "0.1"}):
        sim = simulate(prototype, table, truth_with(effect, IDEAL))
        tip = _tips(sim, prototype)[0]
        assert tip[1] < -1.0 and abs(tip[0]) < 1e-6  # gravity is -y in the base frame
    light = simulate(prototype, table, truth_with({"payload": "0.02"}, IDEAL))
    heavy = simulate(prototype, table, truth_with({"payload": "0.04"}, IDEAL))
    ratio = _tips(heavy, prototype)[0, 1] / _tips(light, prototype)[0, 1]
    assert 1.8 < ratio < 2.2  # small deflections are linear in the load


def test_dead_band_and_backlash_act_at_the_actuator():
    cmd = np.array([[0.0], [1.0], [2.0], [1.5], [1.0], [2.0]])
    np.testing.assert_allclose(actuator_output(cmd, 0.5, 0.0)[:, 0], cmd[:, 0] - 0.5)
    out = actuator_output(cmd, 0.0, 0.4)[:, 0]
    # Play operator of width 0.4: lags 0.2 behind while moving, holds on reversal.
    np.testing.assert_allclose(out, [0.0, 0.8, 1.8, 1.7, 1.2, 1.8])


def test_noise_grows_along_the_fibre_and_the_pose_is_applied(prototype, tmp_path):
    table = np.zeros((30, 3))
    truth = truth_with({"noise": "0.05", "noise_growth": "0.004", "sensor_pose": "0"}, IDEAL)
    sim = simulate(prototype, table, truth)
    fbg = sim.fbg
    spread = fbg.groupby("s")[["x", "y"]].std().mean(axis=1)
    assert spread.iloc[-3:].mean() > 4 * spread.iloc[:3].mean()
    loose = np.full((1, 3), -5.0)
    posed = simulate(prototype, loose, truth_with({"sensor_pose": "5,0,0,0,0,90,0"}, IDEAL))
    # Base-frame point (0, 0, z) seen from a sensor at x = 5 rotated 90 deg about z.
    pts = posed.fbg[["x", "y", "z"]].to_numpy()
    np.testing.assert_allclose(pts[:, 0], 0.0, atol=1e-5)
    np.testing.assert_allclose(pts[:, 1], 5.0, atol=1e-5)


def test_written_dataset_follows_the_spec(prototype, tmp_path):
    table = trajectory_preset("combined", prototype.tendon_names, 3.0, steps=3)
    sim = simulate(prototype, table, Truth(seed=4))
    folder = write_dataset(sim, tmp_path / "ds", "designs/ujtdcr-170.yaml")
    act = pd.read_csv(folder / "actuation.csv")
    assert list(act.columns) == ["sample", "time", "p0", "h1", "h2"]
    assert list(pd.read_csv(folder / "fbg.csv").columns) == ["sample", "s", "x", "y", "z"]
    data = read_dataset(folder, prototype.tendon_names)
    assert len(data.samples) == len(table) and data.meta["robot"] == "designs/ujtdcr-170.yaml"
    assert (folder / "truth.yaml").is_file()


@pytest.mark.parametrize("error", [0.0, 0.15])
def test_the_fibre_ends_at_the_true_tip_as_meta_says(prototype, tmp_path, error):
    """What meta.yaml's fibre_ends_at_tip promises: the fibre's last point is the robot's
    tip, so last s + arc offset is the true length, link-length error included."""
    table = trajectory_preset("single", prototype.tendon_names, 3.0, steps=2)
    truth = Truth(seed=4, noise_mm=0.0, noise_growth=0.0, link_length_error=error)
    sim = simulate(prototype, table, truth)
    data = read_dataset(write_dataset(sim, tmp_path / "ds", None), prototype.tendon_names)
    assert data.meta["fibre_ends_at_tip"] is True
    rot = np.radians(truth.sensor_rotation_deg)
    R, p = euler_xyz(rot), np.array(truth.sensor_position_mm)
    true_lengths = prototype.link_lengths * (1 + error)
    for k, sample in enumerate(data.samples):
        s, pts = data.fbg[int(sample)]
        assert s[-1] + truth.arc_offset_mm == pytest.approx(true_lengths.sum(), abs=1e-4)
        tip = tip_position(sim.joint_angles[k], true_lengths)
        np.testing.assert_allclose(R @ pts[-1] + p, tip, atol=1e-4)


@pytest.mark.parametrize("effect,words", [
    ({"magic": "1"}, "unknown effect"), ({"gravity": "heavy"}, "expected a number"),
    ({"sensor_pose": "1,2"}, "expected 0 or 7 numbers"), ({"friction": "-1"}, ">= 0"),
])
def test_bad_effects_are_named(effect, words):
    with pytest.raises(InputError, match=words):
        truth_with(effect)


def test_presets_have_reversals_except_pull(prototype):
    names = prototype.tendon_names
    for preset in ("single", "combined", "mixed"):
        gamma = ujtool.motion_direction(trajectory_preset(preset, names, 4.0))
        assert (gamma < 0).any()
    assert (ujtool.motion_direction(trajectory_preset("pull", names, 4.0)) > 0).all()
