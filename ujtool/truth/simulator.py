"""A higher-fidelity truth simulator that writes SPEC datasets (for tests, demos, checks).

It is deliberately *not* the estimator: physical units (joint stiffness in N mm/rad,
tension in N, tendon compliance in mm/N), per-joint stiffness scatter, tendons as one-sided
compliant springs whose elongation follows the mean Capstan tension along their length,
torques from the tension-difference force at every way point crossed in the world frame
(the paper's wording) rather than the estimator's per-joint identity, a different solver
(scipy ``root``), and effects the estimator lacks: gravity on the links, a tip payload,
a dead band and backlash at the actuators, a stiffness gradient, link lengths off nominal,
FBG misregistration and noise that grows along the fibre.

For multi-segment robots (``Robot.segments``) it adds what real ones have: a preload in
every tendon, segments of different stiffness, a compliance that grows with the tendon's
length, a motion-capture marker on a stalk at the tip (``tip.csv`` instead of the fibre),
and a friction that grows with the wrap (``bend_friction``), which the estimator's
library deliberately lacks so that a diagnosis must report it as unexplained.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, ConvergenceError, check_seed, show
from ..io.description import Robot, tendon_way_points
from ..io.yamlio import dump_yaml
from ..model.commands import motion_direction
from ..model.kinematics import cross, euler_xyz, joint_torques, link_frames, world_way_points

if TYPE_CHECKING:
    import pandas as pd

Array = NDArray[np.float64]
G = 9.81e-3  # N per gram
FRICTION_SLIP = 1e-6  # rad: the regularization of joint friction (stuck within a few of it)


@dataclass(frozen=True)
class Truth:
    """Physical parameters of the simulated robot and sensor (units in the field names).

    The defaults are the *base* effects of a realistic bench setup: friction, tendon
    stretch, a misregistered sensor, FBG noise and joint-stiffness scatter. The others are
    off until switched on with ``--effect NAME=VALUE``.
    """

    joint_stiffness_nmm_per_rad: float = 400.0
    stiffness_scatter: float = 0.05          # relative std of per-joint stiffness
    friction: float = 0.12                   # Capstan mu
    stretch_mm_per_n: float = 0.02           # whole-tendon compliance
    sensor_position_mm: tuple[float, float, float] = (1.5, -1.0, 0.5)
    sensor_rotation_deg: tuple[float, float, float] = (1.0, -1.5, 12.0)  # z: fibre roll
    arc_offset_mm: float = 2.0
    noise_mm: float = 0.05                   # FBG noise std at the fibre's zero
    noise_growth: float = 0.0015             # added std per mm of fibre
    fbg_spacing_mm: float = 2.0
    gravity_link_mass_g: float = 0.0         # mass of each link (0 = no gravity)
    gravity_direction: tuple[float, float, float] = (0.0, -1.0, 0.0)  # base frame
    payload_n: float = 0.0                   # tip force along gravity_direction
    dead_band_mm: float = 0.0                # slack each tendon takes up before it engages
    backlash_mm: float = 0.0                 # actuator play on reversal (total)
    stiffness_gradient: float = 0.0          # k_tip / k_base - 1 (linear along the chain)
    link_length_error: float = 0.0           # true length = nominal * (1 + error)
    # Multi-segment robots; all off by default (the datasets above are unchanged).
    pretension_n: tuple[float, ...] = ()     # preload per segment (one value: all), N
    segment_stiffness: tuple[float, ...] = ()  # relative joint stiffness per segment
    stretch_by_length: float = 0.0           # share of the compliance growing with length
    marker_offset_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)  # last link's frame
    tip_only: bool = False                   # record a tracked tip marker, not the fibre
    mocap_noise_mm: float = 0.3              # tracker noise std per axis
    bend_friction: float = 0.0               # mu (1 + K wrap); outside the estimator's library
    rest_bend_deg: float = 0.0               # the unloaded robot's whole bend, deg ...
    rest_bend_direction_deg: float = 90.0    # ... toward this direction of the base xy-plane
    joint_friction_nmm: float = 0.0          # Coulomb friction torque of every joint, N mm
    seed: int = 0

    def stiffness(self, n: int) -> Array:
        """Per-joint stiffness (n,), N mm/rad, with gradient and seeded scatter."""
        x = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        k = self.joint_stiffness_nmm_per_rad * (1.0 + self.stiffness_gradient * x)
        rng = np.random.default_rng(self.seed + 1)
        return k * np.exp(self.stiffness_scatter * rng.standard_normal(n))


#: --effect NAME -> (Truth field(s), unit, meaning); SPEC section 5 names plus simulator knobs.
EFFECTS: dict[str, tuple[str, str]] = {
    "friction": ("friction", "Capstan coefficient mu"),
    "stretch": ("stretch_mm_per_n", "tendon compliance, mm/N"),
    "sensor_pose": ("sensor_position_mm,sensor_rotation_deg,arc_offset_mm",
                    "x,y,z mm, rx,ry,rz deg (rz = fibre roll), arc offset mm; 0 = registered"),
    "gravity": ("gravity_link_mass_g", "link mass, g (direction: --gravity)"),
    "payload": ("payload_n", "tip force along the gravity direction, N"),
    "dead_band": ("dead_band_mm", "slack per tendon before it engages, mm"),
    "backlash": ("backlash_mm", "actuator play on reversal, mm"),
    "stiffness_gradient": ("stiffness_gradient", "k_tip / k_base - 1"),
    "link_length": ("link_length_error", "relative link length error"),
    "noise": ("noise_mm", "FBG noise std at the fibre's zero, mm"),
    "noise_growth": ("noise_growth", "FBG noise std added per mm of fibre"),
    "stiffness": ("joint_stiffness_nmm_per_rad", "joint stiffness, N mm/rad"),
    "stiffness_scatter": ("stiffness_scatter", "relative std of joint stiffness"),
    "pretension": ("pretension_n", "preload of every tendon at zero displacement, N: one "
                   "value, or one per segment base to tip"),
    "segment_stiffness": ("segment_stiffness", "relative joint stiffness, one per segment "
                          "base to tip, > 0"),
    "segment_stretch": ("stretch_by_length", "share of the compliance that grows with the "
                        "tendon's length, 0..1"),
    "tip_marker": ("marker_offset_mm", "x,y,z mm of the tracked marker from the tip, in the "
                   "last link's frame"),
    "mocap_noise": ("mocap_noise_mm", "tip tracker noise std per axis, mm (--tip-only)"),
    "bend_friction": ("bend_friction", "K of mu (1 + K wrap), per rad; not in the estimator"),
    "joint_friction": ("joint_friction_nmm", "Coulomb friction torque of every universal "
                       "joint, N mm"),
    "rest_bend": ("rest_bend_deg,rest_bend_direction_deg", "the unloaded robot's whole bend, "
                  "deg, spread evenly over the joints[, its direction in the base xy-plane, "
                  "deg from x]"),
}

#: Effects that take one number per segment (or, for pretension, one for all of them).
SEGMENT_EFFECTS = ("pretension", "segment_stiffness")


def truth_with(effects: dict[str, str], base: Truth | None = None) -> Truth:
    """Apply ``--effect NAME=VALUE`` settings; errors name the effect and valid values."""
    truth = base or Truth()
    changes: dict[str, Any] = {}
    for name, text in effects.items():
        if name not in EFFECTS:
            raise ArgumentError("effects", f"unknown effect; valid: {', '.join(EFFECTS)}", name)
        fields = EFFECTS[name][0].split(",")
        try:
            values = [float(v) for v in str(text).split(",")]
        except ValueError:
            raise ArgumentError("effects", f"expected a number ({EFFECTS[name][1]}), "
                                f"got {show(text)}", name) from None
        if name == "sensor_pose":
            if values == [0.0]:
                values = [0.0] * 7
            if len(values) != 7:
                raise ArgumentError("effects", f"expected 0 or 7 numbers "
                                    f"({EFFECTS[name][1]}), got {len(values)}", name)
            changes.update(sensor_position_mm=tuple(values[:3]),
                           sensor_rotation_deg=tuple(values[3:6]), arc_offset_mm=values[6])
            continue
        if name == "tip_marker":
            if values == [0.0]:
                values = [0.0] * 3
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                raise ArgumentError("effects", f"expected 0 or 3 numbers "
                                    f"({EFFECTS[name][1]}), got {len(values)}", name)
            changes[fields[0]] = tuple(values)
            continue
        if name == "rest_bend":
            if not 1 <= len(values) <= 2 or not all(math.isfinite(v) for v in values):
                raise ArgumentError("effects", f"expected 1 or 2 numbers "
                                    f"({EFFECTS[name][1]}), got {len(values)}", name)
            changes.update(zip(fields, values, strict=False))
            continue
        if name in SEGMENT_EFFECTS:
            # The count is checked against the robot's segments by TruthRobot.
            positive = name == "segment_stiffness"
            bad = [v for v in values if not math.isfinite(v) or v < 0 or (positive and v == 0)]
            if bad:
                raise ArgumentError("effects", f"expected numbers {'> 0' if positive else '>= 0'} "
                                    f"({EFFECTS[name][1]}), got {bad[0]:g}", name)
            changes[fields[0]] = tuple(values)
            continue
        if len(values) != 1 or not math.isfinite(values[0]):
            raise ArgumentError("effects", f"expected one number ({EFFECTS[name][1]})", name)
        if values[0] < 0 and name not in ("stiffness_gradient", "link_length"):
            raise ArgumentError("effects", f"must be >= 0, got {values[0]:g}", name)
        if name == "segment_stretch" and values[0] > 1:
            raise ArgumentError("effects", f"expected a share from 0 to 1, got {values[0]:g}",
                                name)
        changes[fields[0]] = values[0]
    return replace(truth, **changes)


def segment_values(truth: Truth, robot: Robot) -> tuple[Array, Array]:
    """Preload (N) and relative joint stiffness of every segment, (S,) each, from the
    per-segment effects; errors name the effect and the count the robot needs."""
    count = len(robot.segments)
    has = f"{robot.name} has {count} segment{'s' if count > 1 else ''}"
    preload, stiffness = np.zeros(count), np.ones(count)
    if truth.pretension_n:
        if len(truth.pretension_n) not in (1, count):
            valid = "1 number" if count == 1 else f"1 or {count} numbers"
            raise ArgumentError("effects", f"expected {valid} (preload, N: one for every "
                                f"segment or one per segment, base to tip; {has}), got "
                                f"{len(truth.pretension_n)}", "pretension")
        preload[:] = truth.pretension_n
    if truth.segment_stiffness:
        if len(truth.segment_stiffness) != count:
            valid = "1 number" if count == 1 else f"{count} numbers"
            raise ArgumentError("effects", f"expected {valid} (relative joint stiffness, one "
                                f"per segment, base to tip; {has}), got "
                                f"{len(truth.segment_stiffness)}", "segment_stiffness")
        stiffness[:] = truth.segment_stiffness
    return preload, stiffness


def tendon_compliance(truth: Truth, rest_lengths: Array) -> Array:
    """Compliance of every tendon (m,), mm/N: ``stretch_mm_per_n`` times a constant share
    (servo, spool, termination) plus a share that grows with the tendon's rest length (the
    wire), so the longest tendon has the full value and a distal segment's stretch more."""
    share = truth.stretch_by_length
    lengths = np.asarray(rest_lengths, dtype=float)
    c = max(truth.stretch_mm_per_n, 1e-3)  # stiffer than steel wire
    return c * ((1.0 - share) + share * lengths / lengths.max())


def segment_bends(robot: Robot, joint_angles: Array) -> Array:
    """Bend of every segment (N, S) for joint states (N, 2n), rad: the sum over its joints
    of each joint's bend angle hypot(alpha, beta) (how far the segment curls, any way)."""
    q = np.atleast_2d(np.asarray(joint_angles, dtype=float))
    bend = np.hypot(q[:, 0::2], q[:, 1::2])
    of = robot.link_segment  # joint k turns link k
    return np.stack([bend[:, of == s].sum(axis=1) for s in range(len(robot.segments))],
                    axis=1)


# -- the truth equilibrium ---------------------------------------------------------------------

@dataclass
class TruthRobot:
    """The simulated robot: true geometry, stiffness and tendons in physical units."""

    robot: Robot
    truth: Truth
    link_lengths: Array = field(init=False)
    way_points: Array = field(init=False)
    stiffness: Array = field(init=False)
    rest_lengths: Array = field(init=False)
    compliance: Array = field(init=False)
    preload: Array = field(init=False)

    def __post_init__(self) -> None:
        nominal = self.robot.link_lengths
        true = nominal * (1.0 + self.truth.link_length_error)
        robot = self.robot.with_updates({"links": {"lengths": [float(v) for v in true]}})
        preload, relative = segment_values(self.truth, self.robot)
        self.link_lengths = true
        self.way_points = tendon_way_points(robot)
        self.stiffness = self.truth.stiffness(len(true))
        if self.truth.segment_stiffness:
            self.stiffness = self.stiffness * relative[self.robot.link_segment]
        self.limit = math.radians(self.robot.joint.bend_limit)
        self.rest_lengths = self._paths(np.zeros(2 * len(true)),
                                        np.ones(len(self.way_points)))[1]
        self.compliance = tendon_compliance(self.truth, self.rest_lengths)
        self.tendon_segment = self.robot.tendon_segment
        # The preload shortens each tendon's free length by the stretch it causes, so at
        # the straight robot (parallel tendons: no wrap) every tendon carries its preload
        # and a pay-out leaves it taut until that stretch is used up.
        self.preload = preload[self.tendon_segment]
        self.take_up = self.preload * self.compliance
        g = np.asarray(self.truth.gravity_direction, dtype=float)
        self.gravity = g / max(np.linalg.norm(g), 1e-12)
        # Single-segment robots without the multi-segment effects keep the order of solves
        # the simulator always had (hybr, then the trust region at once), so their datasets
        # stay the same to the bit. The others take any state hybr ends at that balances,
        # and try a restart and sub-steps before the slow trust region (which the many
        # tendons going slack and taut in a multi-segment robot would call for often).
        t = self.truth
        self.old_order = len(self.robot.segments) == 1 and not (
            t.pretension_n or t.segment_stiffness or t.stretch_by_length or t.bend_friction
            or t.joint_friction_nmm)
        self.rest = rest_joint_angles(t, len(true))
        self.stuck_at: Array | None = None  # the joint angles friction holds (a sequence's)


    def _paths(self, q: Array, gamma: Array, frames: Array | None = None,
               origins: Array | None = None) -> tuple[Array, Array, Array, Array, Array]:
        """World-frame way points (m, 2n+1, 3), path lengths (m,), mean relative tension
        (m,), relative segment tensions (m, 2n) and unit segment directions (m, 2n, 3);
        ``frames``, ``origins``: ``link_frames`` of q when the caller has them."""
        world = world_way_points(q, self.link_lengths, self.way_points, frames, origins)
        seg = np.diff(world, axis=1)                              # NaN past a tendon's end
        valid = np.asarray(~np.isnan(seg).any(axis=2), dtype=bool)
        seg = np.where(valid[..., None], seg, 0.0)
        seg_len = np.linalg.norm(seg, axis=2)
        unit = seg / np.where(valid, seg_len, 1.0)[..., None]
        cos = np.einsum("mij,mij->mi", unit[:, 1:], unit[:, :-1])
        wrap = np.where(valid[:, 1:], np.arccos(np.clip(cos, -1.0, 1.0)), 0.0)
        # Capstan mu, growing with the tendon's whole wrap when bend_friction is on (a
        # tendon pressed harder into its channels the more it is bent round them).
        mu = self.truth.friction * (1.0 + self.truth.bend_friction * wrap.sum(axis=1))
        log_rel = -gamma[:, None] * mu[:, None] * np.cumsum(wrap, axis=1)
        rel = np.concatenate([np.ones((len(seg), 1)), np.exp(log_rel)], axis=1) * valid
        lengths = seg_len.sum(axis=1)
        return world, lengths, (rel * seg_len).sum(axis=1) / lengths, rel, unit

    def residual(self, q: Array, free_length: Array, gamma: Array) -> tuple[Array, Array]:
        """Torque balance (2n,), N mm, and base tensions (m,), N, at joint state q."""
        n = len(self.link_lengths)
        frames, origins = link_frames(q, self.link_lengths)
        world, lengths, means, rel, unit = self._paths(q, gamma, frames, origins)
        # One-sided spring, softened over 1 mN of tension so the root finder sees a slope
        # without a slack tendon carrying any tension worth the name.
        width = 1e-3 * self.compliance
        tension = width * np.logaddexp(0.0, (lengths - free_length) / width) / (
            self.compliance * means)
        pull = (tension[:, None] * rel)[..., None] * unit   # force of segment p on its end
        # Net force at way point p (1..2n): the segment before pulls it back, the one after
        # pulls it on (nothing after the anchor). Way point p sits on link (p - 1) // 2.
        force = -pull
        force[:, :-1] += pull[:, 1:]
        points = np.nan_to_num(world[:, 1:])
        per_link_moment = cross(points, force).sum(axis=0).reshape(n, 2, 3).sum(axis=1)
        per_link_force = force.sum(axis=0).reshape(n, 2, 3).sum(axis=1)
        if self.truth.gravity_link_mass_g > 0 or self.truth.payload_n > 0:
            weight = self.truth.gravity_link_mass_g * G * self.gravity
            centres = origins[:-1] + 0.5 * frames[:, :, 2] * self.link_lengths[:, None]
            per_link_moment = per_link_moment + cross(centres, weight)
            per_link_force = per_link_force + weight
            payload = self.truth.payload_n * self.gravity
            per_link_moment[-1] += cross(origins[-1], payload)
            per_link_force[-1] += payload
        # Moment about joint k of everything on links k..n: suffix sums.
        suffix_m = np.cumsum(per_link_moment[::-1], axis=0)[::-1]
        suffix_f = np.cumsum(per_link_force[::-1], axis=0)[::-1]
        moment = suffix_m - cross(origins[:-1], suffix_f)
        torque = joint_torques(moment, q, frames)
        k = np.repeat(self.stiffness, 2)
        over = np.abs(q) - self.limit
        stop = np.where(over > 0, 200.0 * k * over * np.sign(q), 0.0)  # stiff end stops
        balance = k * (q - self.rest) + stop - torque
        if self.truth.joint_friction_nmm > 0 and self.stuck_at is not None:
            # Coulomb friction against the motion from where the joint was, regularized
            # over FRICTION_SLIP rad: within the friction torque a joint barely moves.
            balance = balance + self.truth.joint_friction_nmm * np.tanh(
                (q - self.stuck_at) / FRICTION_SLIP)
        return balance, tension

    def free_lengths(self, displacement: Array) -> Array:
        """Free (unstretched) length of every tendon (m,), mm, at actuator displacements."""
        return self.rest_lengths - displacement - self.take_up

    def equilibrium(self, displacement: Array, gamma: Array, q0: Array | None,
                    previous: Array | None = None) -> tuple[Array, Array]:
        """Joint angles and base tensions for effective actuator displacements (mm);
        ``previous``: the displacements q0 is the equilibrium of, for the continuation a
        step too large for one solve falls back on."""
        n2 = 2 * len(self.link_lengths)
        start = np.zeros(n2) if q0 is None else q0
        self.stuck_at = q0  # joint friction acts from the last sample on (none before)
        x, ok = self._solve(self.free_lengths(displacement), gamma, start)
        if not ok and previous is not None:
            # Walk there in sub-steps from where the last sample was (many tendons going
            # slack or taut at once in a multi-segment robot defeat a single solve).
            for parts in (2, 4, 16):
                q = start
                for frac in np.arange(1, parts + 1) / parts:
                    sub = previous + frac * (displacement - previous)
                    if q0 is not None:
                        self.stuck_at = q  # friction follows the path, step by step
                    q, ok = self._solve(self.free_lengths(sub), gamma, q)
                    if not ok:
                        break
                if ok:
                    x = q
                    break
        self.stuck_at = q0
        if not ok and not self.old_order:
            x, ok = self._trust_region(self.free_lengths(displacement), gamma, start)
        if not ok:
            raise ConvergenceError("truth simulator: no equilibrium found for a sample; lower "
                                   "the peak or the effects' size")
        return x, self.residual(x, self.free_lengths(displacement), gamma)[1]

    def _balance(self, free: Array, gamma: Array) -> Callable[[Array], Array]:
        scale = np.repeat(self.stiffness, 2)

        def balance(q: Array) -> Array:
            return self.residual(q, free, gamma)[0] / scale

        return balance

    def _solve(self, free: Array, gamma: Array, start: Array) -> tuple[Array, bool]:
        """One equilibrium solve from ``start``: the state and whether it balances."""
        from scipy.optimize import root  # loaded by the first solve

        balance = self._balance(free, gamma)
        sol = root(balance, start, method="hybr", options={"xtol": 1e-12})
        x = sol.x
        if np.abs(balance(x)).max() <= 1e-9 and (sol.success or not self.old_order):
            return x, True
        if self.old_order:
            x, ok = self._trust_region(free, gamma, x if np.all(np.isfinite(x)) else start)
            if ok:
                return x, True
        # A start on a straight joint sits on a kink (a taut tendon's wrap there is |bend|,
        # which forward differences misread): start again just beside it.
        nudge = start + 1e-6 * np.where(np.arange(len(start)) % 2 == 0, 1.0, -1.0)
        sol = root(balance, nudge, method="hybr", options={"xtol": 1e-12})
        if np.abs(balance(sol.x)).max() <= 1e-9:
            return sol.x, True
        return x, False

    def _trust_region(self, free: Array, gamma: Array, start: Array) -> tuple[Array, bool]:
        """Stiff tendons defeat Powell's hybrid method now and then; a trust region
        (slower, robust) finishes the job."""
        from scipy.optimize import least_squares

        balance = self._balance(free, gamma)
        lsq = least_squares(balance, start, method="trf", xtol=1e-14, ftol=1e-14, gtol=1e-14)
        return lsq.x, bool(np.abs(balance(lsq.x)).max() <= 1e-6)


def rest_joint_angles(truth: Truth, n: int) -> Array:
    """The joint angles (2n,) of the unloaded robot: each joint turns its link by the same
    share of ``rest_bend_deg`` toward ``rest_bend_direction_deg``, as a backbone set in a
    uniform bend. Each joint's (alpha, beta) points its link's axis along that turn (alpha
    about x, then beta about the turned y: the axis is (sin b, -sin a cos b, cos a cos b))."""
    share = math.radians(truth.rest_bend_deg) / n
    phi = math.radians(truth.rest_bend_direction_deg)
    axis = np.array([math.sin(share) * math.cos(phi), math.sin(share) * math.sin(phi),
                     math.cos(share)])
    beta = math.asin(float(axis[0]))
    alpha = math.atan2(-float(axis[1]), float(axis[2]))
    return np.tile([alpha, beta], n)


def actuator_output(commanded: Array, dead_band: float, backlash: float) -> Array:
    """What reaches the tendons: a play operator of width ``backlash`` then ``dead_band``."""
    out = np.empty_like(commanded)
    half = backlash / 2.0
    state = commanded[0].copy() if len(commanded) else np.zeros(commanded.shape[1])
    state = np.where(np.isfinite(state), state, 0.0)
    for k, row in enumerate(commanded):
        row = np.where(np.isfinite(row), row, -1e3)
        state = np.clip(state, row - half, row + half)
        out[k] = state
    return out - dead_band


@dataclass
class Simulation:
    """A simulated dataset in memory (what ``write_dataset`` puts on disk): ``fbg`` (sensor
    frame) or, with ``truth.tip_only``, ``tip`` (the tracked marker, tracker frame)."""

    actuation: pd.DataFrame
    fbg: pd.DataFrame | None
    joint_angles: Array
    tensions_n: Array
    truth: Truth
    tip: pd.DataFrame | None = None
    #: The estimator's parameters where a closed equivalent of the truth exists.
    equivalent: dict[str, Any] = field(default_factory=dict)


def simulate(robot: Robot, commanded: Array, truth: Truth, *, time_step: float = 0.5,
             progress: Callable[[], None] | None = None) -> Simulation:
    """Simulate the robot along commanded displacements (N, m), mm; returns the dataset."""
    import pandas as pd

    check_seed(truth.seed)
    commanded = np.asarray(commanded, dtype=float)
    sim = TruthRobot(robot, truth)
    effective = actuator_output(commanded, truth.dead_band_mm, truth.backlash_mm)
    gammas = direction_of_motion(commanded)
    rng = np.random.default_rng(truth.seed)
    rot = euler_xyz(np.radians(truth.sensor_rotation_deg))
    pos = np.asarray(truth.sensor_position_mm, dtype=float)
    marker = np.asarray(truth.marker_offset_mm, dtype=float)
    arc_max = float(sim.link_lengths.sum())
    fibre_s = np.arange(0.0, arc_max - truth.arc_offset_mm + 1e-9, truth.fbg_spacing_mm)
    # The fibre runs to the tip: its last grating sits there, whatever the spacing.
    end = arc_max - truth.arc_offset_mm
    if end - fibre_s[-1] > 1e-6:
        fibre_s = np.append(fibre_s, end)
    arc = fibre_s + truth.arc_offset_mm
    keep = arc >= 0
    fibre_s, arc = fibre_s[keep], arc[keep]
    knots = np.concatenate([[0.0], np.cumsum(sim.link_lengths)])
    q = None
    angles, tensions, fbg_rows, tip_rows = [], [], [], []
    for k in range(len(commanded)):
        previous = effective[k - 1] if k else np.zeros(effective.shape[1])
        q, tension = sim.equilibrium(effective[k], gammas[k], q, previous)
        angles.append(q)
        tensions.append(tension)
        frames, pts = link_frames(q, sim.link_lengths)
        if truth.tip_only:
            # A marker on a stalk at the tip, seen by a tracker registered like the fibre.
            point = pts[-1] + frames[-1] @ marker
            seen = (point - pos) @ rot + rng.standard_normal(3) * truth.mocap_noise_mm
            tip_rows.append([k, *seen])
        else:
            base_pts = np.stack([np.interp(arc, knots, pts[:, c]) for c in range(3)], axis=1)
            sensor_pts = (base_pts - pos) @ rot  # inverse of p_base = R p_sensor + t
            sigma = truth.noise_mm + truth.noise_growth * fibre_s
            sensor_pts = sensor_pts + rng.standard_normal(sensor_pts.shape) * sigma[:, None]
            fbg_rows.append(np.column_stack([np.full(len(arc), k), fibre_s, sensor_pts]))
        if progress is not None:
            progress()
    names = robot.tendon_names
    actuation = pd.DataFrame(commanded, columns=names)
    actuation.insert(0, "time", np.arange(len(commanded)) * time_step)
    actuation.insert(0, "sample", np.arange(len(commanded)))
    servo = {s.tendon for s in (robot.actuators.servos if robot.actuators else [])}
    currents = servo_currents(robot, np.array(tensions))
    for j, name in enumerate(names):  # what the servos read, as an actuate log has it
        if name in servo:
            actuation[f"{name}.current"] = currents[:, j].astype(int)
    fbg = tip = None
    if truth.tip_only:
        tip = pd.DataFrame(np.array(tip_rows).reshape(-1, 4), columns=["sample", "x", "y", "z"])
        tip["sample"] = tip["sample"].astype(int)
    else:
        fbg = pd.DataFrame(np.vstack(fbg_rows), columns=["sample", "s", "x", "y", "z"])
        fbg["sample"] = fbg["sample"].astype(int)
    return Simulation(actuation, fbg, np.array(angles), np.array(tensions), truth, tip,
                      estimator_equivalent(truth, sim))


#: A servo's current with its tendon slack (mA).
IDLE_MA = 12.0


def servo_currents(robot: Robot, tension_n: Array, spool_radius_mm: float = 5.0) -> Array:
    """What each tendon's servo reads (mA, whole) at base tensions (N, m) of the tendons:
    its idle draw plus a torque proportional to current, ``stall_torque / stall_current``
    (the description's servo, or the XC330-T288-T's), over its spool (the servo's, else
    ``spool_radius_mm``)."""
    from ..io.description import Servo

    servos = {s.tendon: s for s in (robot.actuators.servos if robot.actuators else [])}
    per_n = []
    for name in robot.tendon_names:
        s = servos.get(name) or Servo(tendon=name, id=0, spool_radius=spool_radius_mm)
        per_n.append(s.spool_radius * 1e-3 * s.stall_current / s.stall_torque)
    return np.round(IDLE_MA + np.asarray(tension_n, dtype=float) * np.array(per_n))


def estimator_equivalent(t: Truth, sim: TruthRobot | None = None) -> dict[str, Any]:
    """The estimator's parameters that reproduce the truth where a closed form exists, in
    the description's own keys (``model.effects.<name>``: what ``diagnose`` should find).
    Tension and loads are per unit of the base segment's joint stiffness."""
    k = t.joint_stiffness_nmm_per_rad * (t.segment_stiffness[0] if t.segment_stiffness else 1.0)
    out: dict[str, Any] = {
        "model.friction": t.friction,
        "model.stretch_mm2": t.stretch_mm_per_n * k,
        "sensor.position": list(t.sensor_position_mm),
        "sensor.rotation": list(t.sensor_rotation_deg),
        "sensor.arc_offset": t.arc_offset_mm,
    }
    if sim is None:
        return out
    members = [idx for _, idx in sim.robot.segments]

    def per_segment(values: Array) -> list[float]:
        return [float(f"{values[idx].mean():.12g}") for idx in members]

    def named(values: list[float], first: int) -> dict[str, float]:
        return {f"seg{s + first}": float(f"{v:.6g}") for s, v in enumerate(values)}

    effects: dict[str, Any] = {}
    g = np.asarray(t.gravity_direction, dtype=float)
    g = g / max(float(np.linalg.norm(g)), 1e-12)
    if t.gravity_link_mass_g > 0:
        effects["gravity"] = {f"w{a}": float(f"{v:.6g}") for a, v in
                              zip("xyz", t.gravity_link_mass_g * G / k * g, strict=True)}
    if t.payload_n > 0:
        effects["payload"] = {f"p{a}": float(f"{v:.6g}") for a, v in
                              zip("xyz", t.payload_n / k * g, strict=True)}
    if t.stretch_by_length:
        # Per segment (its tendons share a length): segment 1's is model.stretch, the
        # others' excess over it is segment_stretch.
        c = per_segment(sim.compliance * k)
        out["model.stretch_mm2"] = c[0]
        if len(c) > 1:
            effects["segment_stretch"] = named([v - c[0] for v in c[1:]], 2)
    if t.pretension_n:
        # The length the preload takes up, mm per segment (a pull the tendon starts with).
        effects["pretension"] = named(per_segment(sim.take_up), 1)
    if t.segment_stiffness and len(t.segment_stiffness) > 1:
        base = t.segment_stiffness[0]
        effects["segment_stiffness"] = named([v / base - 1.0 for v in t.segment_stiffness[1:]],
                                             2)
    if t.joint_friction_nmm:
        effects["joint_friction"] = {"lag": float(f"{math.degrees(t.joint_friction_nmm / k):.6g}")}
    if t.rest_bend_deg:
        a, b = np.degrees(rest_joint_angles(t, len(sim.link_lengths))[:2])
        effects["rest_bend"] = {"x": float(f"{a:.6g}"), "y": float(f"{b:.6g}")}
    if t.tip_only:
        effects["tip_marker"] = dict(zip("xyz", (float(v) for v in t.marker_offset_mm),
                                         strict=True))
    out["model.effects"] = effects
    if t.bend_friction:
        out["outside_library"] = ["bend_friction"]  # deliberately: a diagnosis must say so
    return out


def direction_of_motion(table: Array) -> Array:
    """Each tendon's direction of motion (N, m) through a command sequence, a loose entry
    counting as zero displacement (the tendon lies at its free length)."""
    return motion_direction(np.where(np.isfinite(table), table, 0.0))


def truth_record(truth: Truth, equivalent: dict[str, Any]) -> dict[str, Any]:
    """What truth.yaml holds: every ``Truth`` field (tuples as lists) and the estimator's
    equivalent parameters."""
    record = {k: (list(v) if isinstance(v, tuple) else v) for k, v in truth.__dict__.items()}
    record["estimator_equivalent"] = equivalent
    return record


def write_dataset(sim: Simulation, out: str | Path, robot_path: str | Path | None) -> Path:
    """Write actuation.csv, fbg.csv (or tip.csv), meta.yaml (SPEC 4) and truth.yaml (the
    true values); the four files appear together or not at all."""
    from ..io.dataset import write_dataset_folder

    t = sim.truth
    meta: dict[str, Any] = {}
    if robot_path is not None:
        meta["robot"] = str(robot_path)
    if t.gravity_link_mass_g > 0 or t.payload_n > 0:
        meta["gravity"] = [float(v) for v in t.gravity_direction]
    if sim.tip is None:
        meta["fibre_ends_at_tip"] = True  # the simulated fibre's last grating is at the tip
    what = ("tip.csv: a tracked marker on a stalk (marker_offset_mm from the tip, last link's "
            "frame), tracker frame; ") if sim.tip is not None else ""
    meta["notes"] = (f"simulated by ujtool simulate (seed {t.seed}); {what}true parameters "
                     "in truth.yaml")
    truth = truth_record(t, sim.equivalent or estimator_equivalent(t))
    return write_dataset_folder(out, sim.actuation, sim.fbg, sim.tip, meta,
                                {"truth.yaml": dump_yaml(truth)})
