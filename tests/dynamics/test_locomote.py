"""The helical rolling gait in the tube, checked against physics: the no-slip kinematics
(derived, and recomputed from the chain's own frames), no friction no advance, the
reversed gait, a slope beyond the grip, very high friction, and determinism."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ujtool.design.helix import fit_helix
from ujtool.dynamics.locomote import (
    GaitRequest,
    Locomotion,
    check_tube,
    gait_series,
    helix_of,
    locomote,
    no_slip_per_cycle,
    spin_sense,
    tube_for,
)
from ujtool.errors import ArgumentError, InfeasibleArgumentError
from ujtool.model.estimate import solve
from ujtool.model.kinematics import link_frames

from .conftest import built

ROUTED = 23.3876  # `design routing --helix-pitch 75 --tube-inner-diameter 21`'s gait amplitude
PRESSING = 30.0   # the amplitude docs/locomote.md uses: a helix that presses on the wall


def _routed():
    """The bundled rolling robot routed for the 75 deg helix in the 21 mm tube."""
    from ujtool.dynamics.robot import physical_robot

    robot = built("locomotion-helix").robot
    routed = robot.with_updates({f"tendons.{t}.twist": 39.4784 for t in robot.tendon_names}
                                | {f"tendons.{t}.radius": 6.5042 for t in robot.tendon_names})
    return physical_robot(routed)


_PHYS = cache(_routed)


@cache
def run(amplitude: float = PRESSING, friction: float = 0.8, slope: float = 0.0,
        reverse: bool = False, cycles: float = 2.0) -> Locomotion:
    phys = _PHYS()
    gait = GaitRequest(0.33, amplitude, cycles, reverse)
    return locomote(phys, tube_for(phys.robot, 21.0, slope, friction, gait), gait)


def test_no_slip_formula_is_the_chains_own_kinematics() -> None:
    """Recompute the no-slip motion from the model's frames: between two nearby gait phases,
    the base motion that keeps every link's wall contact point still moves the centre of
    mass along the helix axis by 2 pi r cos(phi) per cycle, in the sense the derivation
    gives (-h s), within 3 % (the formula is for a continuous helix)."""
    phys = _PHYS()
    robot = phys.robot
    chain = robot.base_model().replace(friction=0.0)
    lengths = robot.link_lengths
    r = robot.outer_diameter / 2

    def state(theta: float):
        d = ROUTED * np.cos(theta - 2 * np.pi * np.arange(3) / 3)
        R, o = link_frames(solve(chain, d).joint_angles, lengths)
        return R, o[:-1] + R[:, :, 2] * (lengths[:, None] / 2), o

    advances = []
    for theta in (0.3, 0.8, 1.5):  # generic phases (at 0 two tendons are slack)
        R0, c0, o0 = state(theta)
        fit = fit_helix(o0)
        axis = fit.axis / np.linalg.norm(fit.axis)
        radial = c0 - fit.centre
        radial -= np.outer(radial @ axis, axis)
        contact = c0 + r * radial / np.linalg.norm(radial, axis=1)[:, None]
        local = np.einsum("kji,kj->ki", R0, contact - c0)
        step = 1e-3
        R1, c1, _ = state(theta + step)
        moved = c1 + np.einsum("kij,kj->ki", R1, local)

        def residual(x, moved=moved, contact=contact):
            B = Rotation.from_rotvec(x[:3]).as_matrix()
            return ((moved @ B.T + x[3:]) - contact).ravel()

        x = least_squares(residual, np.zeros(6)).x
        B = Rotation.from_rotvec(x[:3]).as_matrix()
        com = (c1 @ B.T + x[3:]).mean(axis=0) - c0.mean(axis=0)
        advances.append((float(com @ axis) / step * 2 * math.pi, fit.pitch_deg,
                         fit.handedness))
    sense = spin_sense(robot, ("t0", "t1", "t2"))
    hand, pitch = helix_of(robot, ROUTED, ("t0", "t1", "t2"))
    for value, phi, h in advances:
        assert h == hand and phi == pytest.approx(pitch, abs=1.0)
        # within 3 %: the formula is the continuous helix's, the chain a discrete one
        assert value == pytest.approx(-h * sense * no_slip_per_cycle(r, phi), rel=0.03)


@pytest.mark.slow
def test_it_rolls_forward_near_the_no_slip_advance() -> None:
    r = run()
    assert r.stable and r.servo_torque_limit_nm > r.max_servo_torque_nm
    assert r.advance_per_cycle_mm > 0.5 * r.no_slip_advance_per_cycle_mm
    assert 0.5 < r.slip_ratio < 1.2
    assert r.wall_normal_force_n > 10 * r.weight_n  # the helix presses on the wall


@pytest.mark.slow
def test_without_wall_friction_it_does_not_advance() -> None:
    assert abs(run(friction=0.0).advance_per_cycle_mm) < 0.05 * run().advance_per_cycle_mm


@pytest.mark.slow
def test_the_reversed_gait_reverses_the_advance() -> None:
    forward, backward = run(), run(reverse=True)
    assert backward.advance_per_cycle_mm < -0.5 * forward.advance_per_cycle_mm
    assert np.sign(backward.roll_deg_per_cycle) == -np.sign(forward.roll_deg_per_cycle)


@pytest.mark.slow
def test_beyond_its_grip_it_slides_back() -> None:
    """At the routed amplitude the helix only touches the bore: on a 60 deg slope its grip
    (wall friction x normal force) is below its weight's pull and it slides down."""
    r = run(amplitude=ROUTED, slope=60.0)
    assert r.grip_margin is not None and r.grip_margin < 1.0
    assert r.advance_mm < -10.0


@pytest.mark.slow
def test_with_very_high_friction_it_approaches_no_slip() -> None:
    r = run(friction=3.0)
    assert r.slip_ratio == pytest.approx(1.0, abs=0.1)


@pytest.mark.slow
def test_the_same_inputs_give_the_same_numbers() -> None:
    a = run(friction=0.0).to_json()
    phys = _PHYS()
    gait = GaitRequest(0.33, PRESSING, 2.0, False)
    b = locomote(phys, tube_for(phys.robot, 21.0, 0.0, 0.0, gait), gait).to_json()
    a.pop("realtime_factor"), b.pop("realtime_factor")
    assert a == b


@pytest.mark.parametrize(("diameter", "slope", "friction", "error"), [
    (15.0, 0.0, 0.8, InfeasibleArgumentError),   # no wider than the robot
    (21.0, 91.0, 0.8, ArgumentError),
    (21.0, 0.0, -0.1, ArgumentError),
    (float("nan"), 0.0, 0.8, InfeasibleArgumentError),
])
def test_bad_tubes_are_refused(diameter, slope, friction, error) -> None:
    with pytest.raises(error):
        check_tube(built("locomotion-helix").robot, diameter, slope, friction)
    check_tube(built("locomotion-helix").robot, 21.0, 0.0, 0.0)  # zero friction is allowed


def test_a_run_that_blows_up_is_reported_not_reset(tmp_path, monkeypatch) -> None:
    """At a 10 ms step the stiff tendons diverge within seconds. MuJoCo then resets the robot to its
    start and carries on, writing MUJOCO_LOG.TXT into the working folder: the run must stop
    at the blow-up, say so and leave the user's folder alone."""
    from ujtool.dynamics.mjcf import Numerics

    monkeypatch.chdir(tmp_path)
    phys = _PHYS()
    gait = GaitRequest(0.33, PRESSING, 0.5)
    r = locomote(phys, tube_for(phys.robot, 21.0, 0.0, 0.8, gait), gait,
                 Numerics(timestep=1e-2))
    assert not r.stable and "QACC" in r.divergence
    planned = gait_series(phys.robot, gait).time
    stop = len(r.time_s)  # the first control sample whose steps blew up
    assert 0 < stop < len(planned) and f"by t = {planned[stop]:.4g} s" in r.divergence
    assert math.isnan(r.advance_per_cycle_mm)
    assert r.to_json()["divergence"] == r.divergence and r.to_json()["stable"] is False
    assert list(tmp_path.iterdir()) == []
    assert run(friction=0.0).divergence is None
