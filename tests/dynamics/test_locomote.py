"""The helical rolling gait in the tube, checked against physics: the no-slip kinematics
(derived, and recomputed from the chain's own frames), converged numerics, a slide against
its closed form, rolling and the base's roll at high friction, slopes and honest outcomes,
the tether, the wall's compliance, the servos' speed, no friction no advance, the reversed
gait, and determinism."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ujtool.design.helix import fit_helix
from ujtool.dynamics.locomote import (
    GaitRequest,
    Options,
    check_numerics,
    check_request,
    locomote,
    measure,
    prepare,
    simulate,
)
from ujtool.dynamics.mjcf import Numerics
from ujtool.dynamics.report import Locomotion
from ujtool.dynamics.rolling import base_roll_per_cycle, helix_of, no_slip_per_cycle, spin_sense
from ujtool.dynamics.tube import Tube
from ujtool.errors import ArgumentError, InfeasibleArgumentError
from ujtool.model.estimate import solve
from ujtool.model.kinematics import link_frames

from .conftest import built

ROUTED = 23.3876  # `design routing --helix-pitch 75 --tube-inner-diameter 21`'s gait amplitude
PRESSING = 30.0   # the amplitude docs/locomote.md uses: a helix that presses on the wall


def _routed(updates: tuple[tuple[str, float], ...] = ()):
    """The bundled rolling robot routed for the 75 deg helix in the 21 mm tube."""
    from ujtool.dynamics.robot import physical_robot

    robot = built("locomotion-helix").robot
    routed = robot.with_updates({f"tendons.{t}.twist": 39.4784 for t in robot.tendon_names}
                                | {f"tendons.{t}.radius": 6.5042 for t in robot.tendon_names}
                                | dict(updates))
    return physical_robot(routed)


_PHYS = cache(_routed)


@cache
def run(amplitude: float = PRESSING, friction: float = 0.8, slope: float = 0.0,
        reverse: bool = False, cycles: float = 2.0, frequency: float = 0.33,
        material: str = "rubber", tether: bool = False,
        updates: tuple[tuple[str, float], ...] = ()) -> Locomotion:
    phys = _PHYS(updates)
    gait = GaitRequest(frequency, amplitude, cycles, reverse)
    return locomote(phys, Tube(21.0, slope, material, friction), gait,
                    Options(tether=tether, snapshots=0))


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


def test_the_base_roll_formula_is_one_turn_less_the_helixs() -> None:
    """The links' material turns once backwards about their axes each cycle while the helix
    turns forward by r sin(phi) / R turns: 360 (1 - (r / R) sin phi) degrees; the paper's
    robot's 117 deg per cycle measured against 114 from this formula."""
    assert base_roll_per_cycle(7.5, 10.5, 73.0) == pytest.approx(114.1, abs=0.1)
    assert base_roll_per_cycle(7.5, 10.5, 90.0) == pytest.approx(360 * (1 - 7.5 / 10.5))
    assert base_roll_per_cycle(7.5, 10.5, 0.0) == 360.0


@pytest.mark.slow
def test_halving_the_time_step_changes_the_readme_run_by_at_most_5_percent() -> None:
    phys = _PHYS()
    gait = GaitRequest(0.33, PRESSING, 3.0)
    tube = Tube(21.0)
    r = check_numerics(phys, tube, gait, locomote(phys, tube, gait, Options(snapshots=0)))
    check = r.numerics_check
    assert check is not None and check.timestep_s == Numerics().timestep / 2
    assert abs(check.change_pct) <= 5.0 and check.converged
    assert r.to_json()["numerics_check"]["converged"] is True


@pytest.mark.slow
def test_a_straight_robot_slides_down_as_a_block_on_a_slope_would() -> None:
    """The real masses and gravity: the straight robot (amplitude 0: no helix, no-slip 0)
    lying in a tube at 30 deg slides, once let go, at g (sin 30 - mu cos 30) for a wall
    friction of 0.3, within 5 %; at 0.8 (above tan 30) it stays put and spins in place."""
    slide = run(amplitude=0.0, friction=0.3, slope=30.0)
    assert slide.helix_pitch_deg is None and slide.no_slip_advance_per_cycle_mm == 0.0
    after = slide.time_s > 0.5 / 0.33 + 0.1  # let go at the end of the ramp in
    t, x = slide.time_s[after], slide.axial_mm[after]
    acceleration = 2 * np.polyfit(t, x, 2)[0]  # mm/s^2
    closed = -9810 * (math.sin(math.radians(30)) - 0.3 * math.cos(math.radians(30)))
    assert acceleration == pytest.approx(closed, rel=0.05)
    assert slide.outcome in ("slides_back", "left_the_tube")
    held = run(amplitude=0.0, friction=0.8, slope=30.0)
    assert held.outcome == "spins_in_place" and abs(held.advance_mm) < 0.1


@pytest.mark.slow
def test_at_high_friction_it_rolls_without_slip_and_the_base_rolls_as_derived() -> None:
    r = run(friction=1.5)
    assert r.outcome == "advances" and 0.9 <= r.slip_ratio <= 1.02
    assert r.roll_deg_per_cycle == pytest.approx(r.no_slip_roll_deg_per_cycle, rel=0.10)
    assert not [w for w in r.warnings if w.startswith("numerics")]


@pytest.mark.slow
def test_it_rolls_forward_pressing_on_the_wall() -> None:
    r = run()
    assert r.outcome == "advances" and r.stable
    assert r.servo_torque_limit_nm > r.max_servo_torque_nm and r.servo_feasible
    assert 0.9 < r.slip_ratio <= 1.02
    assert r.wall_normal_force_n > 10 * r.weight_n  # the helix presses on the wall
    assert r.wall_normal_force_peak_n >= r.wall_normal_force_n
    assert r.max_tendon_tension_n >= max(r.tension_mean_n.values())


@pytest.mark.slow
def test_without_wall_friction_the_gait_propels_nothing() -> None:
    """A frictionless wall pushes only radially: once let go, the centre of mass keeps the
    velocity it had (a straight line in time, within microns), whatever the gait does."""
    still = run(friction=0.0)
    after = still.time_s > 0.5 / 0.33 + 0.05
    t, x = still.time_s[after], still.axial_mm[after]
    line = np.polyval(np.polyfit(t, x, 1), t)
    assert np.abs(x - line).max() < 0.05
    assert run().advance_per_cycle_mm > 10.0


@pytest.mark.slow
def test_the_reversed_gait_reverses_the_advance() -> None:
    forward, backward = run(), run(reverse=True)
    assert backward.advance_per_cycle_mm < -0.5 * forward.advance_per_cycle_mm
    assert np.sign(backward.roll_deg_per_cycle) == -np.sign(forward.roll_deg_per_cycle)
    assert backward.outcome == "advances"  # in its own sense: down the tube


@pytest.mark.slow
def test_the_routed_pull_barely_touches_and_does_not_climb_60_degrees() -> None:
    """At the routed pull the helix only touches the bore: the wall carries the robot's
    weight and no more (a warning says so), and at 60 deg it slides out of the tube: an
    honest outcome, not ``advances``, and not ``stable``."""
    level = run(amplitude=ROUTED)
    assert level.wall_normal_force_n < 1.5 * level.weight_n
    assert any("barely touches the wall" in w for w in level.warnings)
    steep = run(amplitude=ROUTED, slope=60.0)
    assert steep.outcome in ("left_the_tube", "slides_back")
    if steep.outcome == "left_the_tube":
        assert not steep.stable and steep.to_json()["stable"] is False


@pytest.mark.slow
def test_a_tether_that_weighs_and_twists_nothing_is_no_tether() -> None:
    inert = (("tether.mass_per_length", 0.0), ("tether.torsional_stiffness", 0.0))
    a, b = run(tether=True, updates=inert, cycles=1.0), run(tether=False, cycles=1.0)
    assert a.tether is None and a.tether_drag_n == 0.0
    assert a.advance_per_cycle_mm == pytest.approx(b.advance_per_cycle_mm, abs=1e-9)


@pytest.mark.slow
def test_more_tether_drag_lowers_the_advance() -> None:
    """A tether as heavy as 0, 700 and 2100 g/m drags at 0, about 1 and 3 N (friction 0.3,
    half a metre): the advance falls with it, and the report's drag follows."""
    runs = [run(tether=True, cycles=1.0, updates=(("tether.mass_per_length", m),
                                                  ("tether.torsional_stiffness", 0.0)))
            for m in (0.0, 700.0, 2100.0)]
    advances = [r.advance_per_cycle_mm for r in runs]
    assert advances[0] > advances[1] > advances[2]
    assert runs[1].tether_drag_n < runs[2].tether_drag_n
    assert runs[2].tether_drag_n == pytest.approx(runs[2].tether.drag_n(0.0), rel=0.2)


@pytest.mark.slow
def test_a_softer_wall_indents_more() -> None:
    rubber, pvc = run(cycles=1.0), run(cycles=1.0, material="pvc", friction=0.8)
    assert rubber.wall_indentation_mm > 2 * pvc.wall_indentation_mm > 0
    # rubber's indentation is Hertz's at its contact force, within a quarter
    assert rubber.wall_indentation_mm == pytest.approx(rubber.wall_hertz_indentation_mm,
                                                       rel=0.25)


@pytest.mark.slow
def test_a_gait_faster_than_the_servos_is_followed_at_their_speed() -> None:
    """At 1 Hz the 30 mm gait asks 188 mm/s of the spools; the servos turn them at 65: the
    run follows what the spools do, never faster, says how far they lagged and that the
    servos cannot do it."""
    r = run(frequency=1.0, cycles=1.0)
    assert r.servo_speed_mm_s > r.servo_speed_limit_mm_s
    assert not r.servo_feasible and r.servo_lag_mm > 1.0
    speed = np.abs(np.diff(r.spool_mm, axis=0)).max() / np.diff(r.time_s).min()
    assert speed <= r.servo_speed_limit_mm_s * 1.01
    assert any("the run follows the servos" in w for w in r.warnings)


@pytest.mark.slow
def test_a_pull_that_bends_the_joints_to_their_stops_says_so() -> None:
    """At 40 mm the joints rest on their stops for half the steady cycles (at 30 mm never):
    the run says so, with the share."""
    hard = run(amplitude=40.0, cycles=1.0)
    assert hard.at_bend_limit_fraction > 0.2
    assert any(w.startswith("joints at their bend limit") for w in hard.warnings)
    assert run().at_bend_limit_fraction == 0.0
    assert not any(w.startswith("joints at their bend limit") for w in run().warnings)


@pytest.mark.slow
def test_the_same_inputs_give_the_same_numbers() -> None:
    a = run(friction=0.0).to_json()
    phys = _PHYS()
    gait = GaitRequest(0.33, PRESSING, 2.0, False)
    b = locomote(phys, Tube(21.0, 0.0, "rubber", 0.0), gait, Options(tether=False)).to_json()
    a.pop("realtime_factor"), b.pop("realtime_factor")
    assert a == b


@pytest.mark.parametrize(("diameter", "slope", "friction", "error"), [
    (21.0, 91.0, 0.8, ArgumentError),
    (21.0, 0.0, -0.1, ArgumentError),
    (float("nan"), 0.0, 0.8, ArgumentError),
    (1e6, 0.0, 0.8, ArgumentError),       # beyond a metre
    (1e308, 0.0, 0.8, ArgumentError),
])
def test_a_tube_refuses_numbers_that_are_not_a_tube(diameter, slope, friction, error) -> None:
    with pytest.raises(error):
        Tube(diameter, slope, "rubber", friction)
    assert Tube(21.0, 0.0, "rubber", 0.0).friction == 0.0  # zero friction is allowed
    assert Tube(21.0).friction == 0.8 and Tube(21.0, material="steel").friction == 0.3


def test_a_tube_no_wider_than_the_robot_and_a_pull_beyond_the_servos_are_refused() -> None:
    robot = built("locomotion-helix").robot
    with pytest.raises(InfeasibleArgumentError, match="wider than the robot"):
        check_request(robot, Tube(15.0), GaitRequest(0.33, PRESSING))
    with pytest.raises(ArgumentError, match="at most 45 mm"):
        check_request(robot, Tube(21.0), GaitRequest(0.33, 50.0))
    check_request(robot, Tube(1000.0), GaitRequest(0.33, PRESSING))  # a metre is a tube


def test_a_run_that_blows_up_is_reported_not_reset(tmp_path, monkeypatch) -> None:
    """A run whose integration blows up (MuJoCo resets the robot to its start and carries on,
    writing MUJOCO_LOG.TXT into the working folder) must stop at the blow-up, say so and
    leave the user's folder alone: joints a million times stiffer than the robot's diverge
    at once."""
    monkeypatch.chdir(tmp_path)
    phys = _PHYS()
    gait = GaitRequest(0.33, PRESSING, 1.0)
    setup = prepare(phys, Tube(21.0), gait, Options(snapshots=0))
    k = phys.physical.stiffness[0]
    stiff = setup.scene_xml.replace(f'stiffness="{k:.10g}"', f'stiffness="{k * 1e6:.10g}"')
    assert stiff != setup.scene_xml
    r = measure(setup, simulate(replace(setup, scene_xml=stiff)))
    assert r.outcome == "unstable" and not r.stable and "QACC" in r.divergence
    stop = len(r.time_s)  # the first control sample whose steps blew up
    assert 0 < stop < len(setup.plan.time)
    assert f"by t = {setup.plan.time[stop]:.4g} s" in r.divergence
    assert math.isnan(r.advance_per_cycle_mm)
    assert r.to_json()["divergence"] == r.divergence and r.to_json()["stable"] is False
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_run_at_a_step_far_too_coarse_is_unstable_not_a_result() -> None:
    r = locomote(_PHYS(), Tube(21.0), GaitRequest(0.33, PRESSING, 1.0),
                 Options(numerics=Numerics(timestep=1e-2), snapshots=0))
    assert r.outcome == "unstable" and not r.stable and r.instability is not None


def test_numerics_halved_is_half_the_step() -> None:
    n = Numerics()
    assert n.halved().timestep == n.timestep / 2 and replace(n).impratio == n.impratio
