"""The truth simulator: an independent implementation that agrees with the estimator where
their physics coincide, and adds the effects the estimator lacks with the right signs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.errors import InputError
from ujtool.io.dataset import read_dataset
from ujtool.model.kinematics import euler_xyz, link_frames, tip_position
from ujtool.truth.simulator import (
    Truth,
    TruthRobot,
    actuator_output,
    segment_bends,
    simulate,
    tendon_compliance,
    truth_with,
    write_dataset,
)

IDEAL = Truth(stiffness_scatter=0.0, stretch_mm_per_n=2e-3, noise_mm=0.0, noise_growth=0.0,
              sensor_position_mm=(0, 0, 0), sensor_rotation_deg=(0, 0, 0), arc_offset_mm=0.0)


def _tips(sim, robot):
    return np.array([tip_position(q, robot.link_lengths) for q in sim.joint_angles])


@pytest.mark.slow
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


@pytest.mark.parametrize("direction", [90.0, 200.0])
def test_a_rest_bend_is_where_the_slack_robot_rests(prototype, direction):
    """Tendons let out: the robot rests in its set bend, a plane arc of links each turned
    by the same share (the closed form: link k's axis at (k - 1/2 + 1/2) shares of the whole
    bend); pulled, it bends from there."""
    n, total = prototype.n_joints, 6.0
    truth = truth_with({"rest_bend": f"{total},{direction}"}, IDEAL)
    sim = simulate(prototype, np.full((1, 3), -5.0), truth)
    share, phi = np.radians(total) / n, np.radians(direction)
    theta = share * np.arange(1, n + 1)  # link k's axis after k joints
    lengths = prototype.link_lengths
    radial = float((lengths * np.sin(theta)).sum())
    expected = np.array([radial * np.cos(phi), radial * np.sin(phi),
                         float((lengths * np.cos(theta)).sum())])
    np.testing.assert_allclose(_tips(sim, prototype)[0], expected, atol=1e-3 * radial)
    # The estimator's equivalent (every joint's angle) puts the slack model there too.
    from ujtool.truth.simulator import estimator_equivalent
    fx = estimator_equivalent(truth, TruthRobot(prototype, truth))["model.effects"]
    est = ujtool.Estimator(prototype.with_updates({"model.effects": fx}))
    np.testing.assert_allclose(est.estimate(np.full(3, -5.0)).tip_mm, expected,
                               atol=1e-3 * radial)


@pytest.mark.slow
def test_joint_friction_agrees_with_the_estimator_and_makes_hysteresis(prototype):
    """Coulomb friction in the joints, two ways: the truth's regularized friction torque
    against the motion from the last sample (world-frame forces, scipy root) and the
    estimator's stick-or-slip joints (``mid(u - W, history, u + W)``, Newton) give the same
    shapes; with no tendon friction at all, a pull and its return differ at equal
    commands."""
    table = trajectory_preset("mixed", prototype.tendon_names, 4.0, steps=5)
    ideal = replace(IDEAL, friction=0.0)
    truth = truth_with({"joint_friction": "2"}, ideal)
    sim = simulate(prototype, table, truth)
    from ujtool.truth.simulator import estimator_equivalent
    eq = estimator_equivalent(truth, TruthRobot(prototype, truth))
    assert eq["model.effects"]["joint_friction"]["lag"] == pytest.approx(
        np.degrees(2.0 / truth.joint_stiffness_nmm_per_rad), rel=1e-5)
    stretch = truth.joint_stiffness_nmm_per_rad * truth.stretch_mm_per_n
    plain = prototype.with_updates({"model.stretch": stretch})
    with_friction = plain.with_updates({"model.effects": eq["model.effects"]})
    ours = np.array([s.tip_mm for s in ujtool.Estimator(with_friction).estimate_sequence(table)])
    without = np.array([s.tip_mm for s in ujtool.Estimator(plain).estimate_sequence(table)])
    truth_tips = _tips(sim, prototype)
    assert np.linalg.norm(truth_tips - without, axis=1).max() > 2.0  # the friction matters
    assert np.linalg.norm(truth_tips - ours, axis=1).max() < 0.05
    # Up and back down one tendon: the same command, two shapes, the return more bent (it
    # lags behind). The tendon's length holds the total bend, so the loop grows with its
    # compliance: joints can stick only as far as the tendon gives.
    ramp = np.zeros((9, 3))
    ramp[:, 0] = [0, 1, 2, 3, 4, 3, 2, 1, 0]
    loops = []
    for compliance in (0.02, 0.05):
        soft = replace(truth, stretch_mm_per_n=compliance)
        tips = _tips(simulate(prototype, ramp, soft), prototype)
        assert np.linalg.norm(tips[6, :2]) > np.linalg.norm(tips[2, :2])
        loops.append(float(np.linalg.norm(tips[2] - tips[6])))
    assert loops[1] > 0.3 and loops[1] > 2.0 * loops[0]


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
    # the commands, then what each tendon's servo reads (SPEC's optional <tendon>.current)
    assert list(act.columns) == ["sample", "time", "p0", "h1", "h2", "p0.current",
                                 "h1.current", "h2.current"]
    assert (act[["p0.current", "h1.current", "h2.current"]] >= 12).all().all()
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
    ({"tip_marker": "1,2"}, "tip_marker: expected 0 or 3 numbers"),
    ({"pretension": "1,-1"}, "pretension: expected numbers >= 0"),
    ({"bend_friction": "1,2"}, "bend_friction: expected one number"),
    ({"rest_bend": "1,2,3"}, "rest_bend: expected 1 or 2 numbers"),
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


# -- multi-segment robots ------------------------------------------------------------------

THREE = "designs/tdcr-3seg.yaml"
#: The realistic multi-segment recipe of docs/simulate.md (with --peak 8, --tip-only).
RECIPE = {"pretension": "1", "segment_stiffness": "1,0.7,0.5", "stiffness": "500",
          "stretch": "0.15", "segment_stretch": "0.5", "gravity": "1", "tip_marker": "3,0,12"}


@pytest.fixture(scope="module")
def three() -> ujtool.Robot:
    return ujtool.load(THREE)


def test_pretension_holds_the_robot_straight_until_a_pay_out_uses_it_up(three):
    truth = truth_with({"pretension": "1,0.8,0.6", "stretch": "0.05"}, IDEAL)
    preload = np.repeat([1.0, 0.8, 0.6], 3)
    take_up = TruthRobot(three, truth).take_up  # preload x compliance, mm
    np.testing.assert_allclose(take_up, preload * 0.05)
    table = np.zeros((3, 9))
    table[1, 0] = -0.5 * take_up[0]  # s1a paid out by half its take-up: still taut
    table[2, 0] = -5.0 * take_up[0]  # and by five times it: slack
    sim = simulate(three, table, truth)
    # At zero displacement the robot is straight and (parallel tendons: no wrap, so no
    # friction loss) every tendon carries its segment's preload, friction or not.
    assert np.abs(sim.joint_angles[0]).max() < 1e-12
    np.testing.assert_allclose(sim.tensions_n[0], preload, rtol=1e-9)
    assert 0.5 < sim.tensions_n[1, 0] < 1.0
    assert sim.tensions_n[2, 0] < 1e-6
    assert (sim.tensions_n[2, 1:] > 0.2).all()  # the others taut, bending it away


def test_pretension_and_segment_stiffness_counts_are_checked_against_the_robot(three):
    with pytest.raises(InputError, match=r"pretension: expected 1 or 3 numbers.*has 3 "
                                         r"segments\), got 2"):
        simulate(three, np.zeros((1, 9)), truth_with({"pretension": "1,2"}))
    with pytest.raises(InputError, match="segment_stiffness: expected 3 numbers"):
        simulate(three, np.zeros((1, 9)), truth_with({"segment_stiffness": "1,0.5"}))
    with pytest.raises(InputError, match="segment_stiffness: expected numbers > 0"):
        truth_with({"segment_stiffness": "1,0,1"})
    with pytest.raises(InputError, match="segment_stretch: expected a share from 0 to 1"):
        truth_with({"segment_stretch": "1.5"})


def test_halving_a_segments_stiffness_doubles_its_bend_per_tension(three):
    """Small bends, no friction: every joint a tendon crosses bends by T r / k_j (r = 4 mm
    the tendon's lever), so per unit of tension the softened segment bends twice as far,
    the one below it as before, and the one above (no load) not at all."""
    table = np.full((1, 9), -1.0)
    table[0, 3] = 0.5  # s2a pulled, every other tendon paid out (slack)
    per_tension = {}
    for relative in ("1,1,1", "1,0.5,1"):
        truth = truth_with({"segment_stiffness": relative, "stretch": "5", "friction": "0"},
                           IDEAL)
        sim = simulate(three, table, truth)
        q, tension = sim.joint_angles[0], sim.tensions_n[0, 3]
        bend = np.hypot(q[0::2], q[1::2])
        k = truth.joint_stiffness_nmm_per_rad * np.repeat([float(v) for v in
                                                          relative.split(",")], 10)
        np.testing.assert_allclose(bend[:20], tension * 4.0 / k[:20], rtol=1e-3)
        assert bend[20:].max() < 1e-12
        per_tension[relative] = bend / tension
    ratio = per_tension["1,0.5,1"][:20] / per_tension["1,1,1"][:20]
    np.testing.assert_allclose(ratio[10:], 2.0, rtol=1e-3)
    np.testing.assert_allclose(ratio[:10], 1.0, rtol=1e-3)


def test_segment_stretch_makes_compliance_grow_with_tendon_length(three):
    rest = TruthRobot(three, IDEAL).rest_lengths
    assert rest[6] > 2.9 * rest[0]  # the distal segment's tendons are three times as long
    uniform = tendon_compliance(truth_with({"segment_stretch": "0"}, IDEAL), rest)
    np.testing.assert_array_equal(uniform, IDEAL.stretch_mm_per_n)
    wire = tendon_compliance(truth_with({"segment_stretch": "1"}, IDEAL), rest)
    np.testing.assert_allclose(wire / rest, IDEAL.stretch_mm_per_n / rest.max())
    half = tendon_compliance(truth_with({"segment_stretch": "0.5"}, IDEAL), rest)
    np.testing.assert_allclose(half, (uniform + wire) / 2)
    # Every tendon pulled 0.1 mm: each segment's three pull alike, so the robot stays
    # straight, nothing wraps, and each tendon's tension is its stretch over its compliance.
    for share, c in (("0", uniform), ("1", wire)):
        sim = simulate(three, np.full((1, 9), 0.1), truth_with({"segment_stretch": share}, IDEAL))
        assert np.abs(sim.joint_angles).max() < 1e-9
        np.testing.assert_allclose(sim.tensions_n[0], 0.1 / c, rtol=1e-6)


def test_tip_only_writes_the_tracked_marker_in_the_tracker_frame(prototype, tmp_path):
    table = trajectory_preset("single", prototype.tendon_names, 4.0, steps=2)
    truth = truth_with({"tip_marker": "2,-1,10", "mocap_noise": "0"},
                       Truth(seed=4, tip_only=True))
    sim = simulate(prototype, table, truth)
    assert sim.fbg is None and list(sim.tip.columns) == ["sample", "x", "y", "z"]
    folder = write_dataset(sim, tmp_path / "ds", "designs/ujtdcr-170.yaml")
    assert (folder / "tip.csv").is_file() and not (folder / "fbg.csv").exists()
    data = read_dataset(folder, prototype.tendon_names)
    assert data.fbg is None and "fibre_ends_at_tip" not in data.meta
    R = euler_xyz(np.radians(truth.sensor_rotation_deg))
    p = np.array(truth.sensor_position_mm)
    for k, sample in enumerate(data.samples):
        frames, origins = link_frames(sim.joint_angles[k], prototype.link_lengths)
        marker = origins[-1] + frames[-1] @ np.array([2.0, -1.0, 10.0])
        # p_base = R p_tracker + t, the registration the fibre's sensor frame has
        np.testing.assert_allclose(R @ data.tip[int(sample)] + p, marker, atol=1e-4)
    truth_file = yaml.safe_load((folder / "truth.yaml").read_text())
    assert truth_file["tip_only"] is True
    assert truth_file["estimator_equivalent"]["model.effects"]["tip_marker"] == {
        "x": 2.0, "y": -1.0, "z": 10.0}
    noisy = simulate(prototype, table, replace(truth, mocap_noise_mm=0.3))
    spread = (noisy.tip[["x", "y", "z"]] - sim.tip[["x", "y", "z"]]).to_numpy().std()
    assert 0.2 < spread < 0.4
    # Written over with --force as an FBG dataset, the stale tip.csv goes.
    write_dataset(simulate(prototype, table, Truth(seed=4)), folder, None)
    assert (folder / "fbg.csv").is_file() and not (folder / "tip.csv").exists()


def test_bend_friction_grows_the_capstan_loss_with_the_wrap(three):
    """mu_i = mu (1 + K W_i), W_i the tendon's whole wrap: the anchor's share of the base
    tension is exp(-mu (1 + K W) W); K = 0 is the plain Capstan model."""
    q = np.random.default_rng(3).normal(0.0, 0.05, 60)
    for k in (0.0, 2.0):
        robot = TruthRobot(three, truth_with({"bend_friction": str(k)}, IDEAL))
        world, _, _, rel, _ = robot._paths(q, np.ones(9))
        for i, (end, _) in enumerate(three.segments[t] for t in robot.tendon_segment):
            d = np.diff(world[i, : 2 * end + 1], axis=0)
            a, b = d[1:], d[:-1]
            wrap = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), (a * b).sum(axis=1)).sum()
            mu = IDEAL.friction * (1.0 + k * wrap)
            assert rel[i, 2 * end - 1] == pytest.approx(np.exp(-mu * wrap), rel=1e-9)
    straight = np.zeros((1, 9))
    bent = np.full((1, 9), -0.5)
    bent[0, 0] = 1.0
    base = truth_with({"pretension": "1", "stretch": "0.05"}, IDEAL)
    plain = simulate(three, np.vstack([straight, bent]), base)
    off = simulate(three, np.vstack([straight, bent]), truth_with({"bend_friction": "0"}, base))
    np.testing.assert_array_equal(off.tensions_n, plain.tensions_n)
    np.testing.assert_array_equal(off.joint_angles, plain.joint_angles)
    on = simulate(three, np.vstack([straight, bent]), truth_with({"bend_friction": "3"}, base))
    np.testing.assert_array_equal(on.tensions_n[0], plain.tensions_n[0])  # straight: no wrap
    assert np.abs(on.tensions_n[1] - plain.tensions_n[1]).max() > 1e-3


@pytest.mark.slow
def test_segments_preset_bends_every_segment_past_60_degrees_with_reversals(three, prototype):
    """The documented recipe (docs/simulate.md), with fewer samples per ramp."""
    segments = [members for _, members in three.segments]
    table = trajectory_preset("segments", three.tendon_names, 8.0, steps=2, segments=segments)
    gamma = ujtool.motion_direction(table)
    assert (gamma < 0).any(axis=0).all()  # every tendon reverses
    assert table.min() == -4.0 and table.max() == 8.0  # antagonists paid out by half
    first = table[: len(table) // 12]  # s1a's turn: segments 2 and 3 held at 0
    assert (first[:, 3:] == 0).all() and (first[:, 1:3] == -0.5 * first[:, :1]).all()
    sim = simulate(three, table, truth_with(RECIPE, Truth(seed=5, tip_only=True)))
    bends = np.degrees(segment_bends(three, sim.joint_angles))
    assert (bends.max(axis=0) > 60).all(), bends.max(axis=0)
    one = trajectory_preset("segments", prototype.tendon_names, 4.0, steps=3)
    assert one.shape[1] == 3 and (ujtool.motion_direction(one) < 0).any()


@pytest.mark.slow
def test_cli_writes_a_tip_only_multi_segment_dataset(tmp_path, three):
    """The documented recipe's command line, with fewer samples per ramp."""
    out = tmp_path / "ds"
    effects = [a for name, value in RECIPE.items() for a in ("--effect", f"{name}={value}")]
    result = CliRunner().invoke(app, ["simulate", THREE, "--out", str(out), "--tip-only",
                                      "--trajectory", "segments", "--peak", "8", "--steps", "2",
                                      "--seed", "5", *effects, "--json"])
    assert result.exit_code == 0, result.output
    assert (out / "tip.csv").is_file() and not (out / "fbg.csv").exists()
    js = json.loads(result.stdout)
    assert js["tip_points"] == js["samples"] == len(read_dataset(out, three.tendon_names).tip)
    assert len(js["max_segment_bend_deg"]) == 3 and min(js["max_segment_bend_deg"]) > 60
    bad = CliRunner().invoke(app, ["simulate", THREE, "--out", str(tmp_path / "bad"),
                                   "--effect", "pretension=1,2"])
    assert bad.exit_code == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "--effect pretension: expected 1 or 3 numbers" in lines[0]
    assert not (tmp_path / "bad").exists()
