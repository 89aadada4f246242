"""What `actuate` will command, and the checks it must pass before anything moves.

A ``Plan`` is displacement (mm) per servo-driven tendon at the control rate. ``check_plan``
holds it against the servo limits (displacement range, goal-position range, speed, current
limit) and against the model: the estimated shape for the commanded displacements must be
reachable (``Shape.feasible``) with no more joint axes on their stops than
``actuators.max_axes_at_stop``. A violation raises with a message naming where and what.

Sizes are checked before anything is allocated: a run lasts at most ``MAX_DURATION_S``
(24 h, the approach to the first target included) and holds at most ``MAX_SAMPLES`` control
cycles (5 million: 24 h at the default 50 Hz fits, 1000 Hz allows 83 min); a gait runs at
most ``MAX_CYCLES`` (10,000) cycles and needs at least ``MIN_SAMPLES_PER_PERIOD`` (10)
control cycles per period.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import ArgumentError, DescriptionError, InfeasibleError, InputError
from ..io.dataset import read_csv
from ..io.description import Actuators, Robot, Servo
from ..model.commands import FREE, motion_direction
from ..shapes.forward import Estimator
from .bus import DEFAULT_VELOCITY_LIMIT, MAX_CURRENT_LIMIT_MA
from .trajectories import MAX_SAMPLES
from .units import POSITION_RANGE, VELOCITY_UNIT_RPM, mm_to_ticks, rpm_to_mm_s

Array = NDArray[np.float64]
MAX_RATE_HZ = 1000.0
MAX_MODEL_CHECKS = 240
MAX_DURATION_S = 24 * 3600.0
MAX_CYCLES = 10_000
MIN_SAMPLES_PER_PERIOD = 10
_LOGGED = re.compile(r"^(?P<tendon>[A-Za-z][A-Za-z0-9_]*)\.(current|position)$|^wallclock$")


@dataclass(frozen=True)
class Plan:
    """Displacements (N, k) mm of the servo-driven ``tendons`` at ``time`` (N,) s from 0."""

    time: Array
    displacement: Array
    tendons: tuple[str, ...]
    source: str
    rate_hz: float
    tip_error_mm: float | None = None  # a tip path: the model's largest tip error along it

    @property
    def duration_s(self) -> float:
        return float(self.time[-1]) if len(self.time) else 0.0


@dataclass
class PlanCheck:
    """What the checks found: peaks per tendon, and the model's view of the plan."""

    max_mm: dict[str, float] = field(default_factory=dict)
    min_mm: dict[str, float] = field(default_factory=dict)
    max_speed_mm_s: dict[str, float] = field(default_factory=dict)
    speed_limit_mm_s: dict[str, float] = field(default_factory=dict)
    model_checks: int = 0
    max_joint_angle_deg: float = 0.0
    max_axes_at_stop: int = 0


def actuators_of(robot: Robot, source: str = "description") -> Actuators:
    """The description's ``actuators`` section, which `actuate` needs, with servos."""
    act = robot.actuators
    if act is None or not act.servos:
        raise DescriptionError(source, "actuators", "missing: `actuate` needs actuators.port, "
                               "baudrate and servos (tendon, id, spool_radius, direction)")
    return act


# -- building plans ---------------------------------------------------------------------------

def read_sequence(path: str | Path, robot: Robot, rate_hz: float) -> Plan:
    """A sequence CSV (``time`` s, one column of mm per servo-driven tendon) at the control
    rate, by linear interpolation. ``sample``, ``wallclock`` and ``<tendon>.current/.position``
    columns (as in an actuation log) are accepted and ignored, so a log can be
    replayed; repeated rows hold a pose (``ujtool dataset`` makes one sample of each)."""
    path = Path(path)
    servos = actuators_of(robot).servos
    names = [s.tendon for s in servos]
    frame = read_csv(path)
    for col in frame.columns:
        if col in ("time", "sample", *names) or _LOGGED.match(col):
            continue
        hint = (f"tendon {col!r} has no servo in actuators.servos" if col in robot.tendon_names
                else "unknown column")
        raise InputError(f"{path}: {hint}; valid columns: time, {', '.join(names)}")
    missing = [c for c in ("time", *names) if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column {missing[0]!r}; expected time (s) and one "
                         f"displacement column (mm) per servo tendon: {', '.join(names)}")
    if len(frame) == 0:
        raise InputError(f"{path}: no rows")
    for col in ("time", *names):
        values = pd.to_numeric(frame[col], errors="coerce")
        bad = ~np.isfinite(values.to_numpy(dtype=float))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            cell = frame[col].iloc[row]
            why = " (nan and inf are not allowed)" if _non_finite(cell) else ""
            raise InputError(f"{path}: column {col!r} line {row + 2}: expected a number, got "
                             f"{cell!r}{why}")
        frame[col] = values
    t = frame["time"].to_numpy(float)
    if np.any(np.diff(t) <= 0):
        row = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 3
        raise InputError(f"{path}: column 'time' line {row}: times must increase")
    check_rate(rate_hz)
    check_size(float(t[-1] - t[0]), rate_hz,
               f"{path}: column 'time' runs from {t[0]:g} to {t[-1]:g} s")
    return interpolate(t - t[0], frame[names].to_numpy(float), tuple(names),
                       rate_hz, source=str(path))


def _non_finite(cell: object) -> bool:
    """A cell that reads as a number but not a finite one (nan, inf, 1e999)."""
    try:
        return not math.isfinite(float(str(cell).strip()))
    except ValueError:
        return False


def interpolate(time_s: Array, displacement: Array, tendons: tuple[str, ...], rate_hz: float,
                source: str) -> Plan:
    """Resample breakpoints (time from 0) at the control rate, end point included."""
    check_rate(rate_hz)
    check_size(float(time_s[-1]), rate_hz, f"{source}: the times run to {time_s[-1]:g} s")
    steps = int(math.floor(float(time_s[-1]) * rate_hz + 1e-9))
    t = np.arange(steps + 1) / rate_hz
    if t[-1] < time_s[-1] - 1e-9:
        t = np.append(t, time_s[-1])
    table = np.column_stack([np.interp(t, time_s, displacement[:, j])
                             for j in range(displacement.shape[1])])
    return Plan(t, table, tendons, source, rate_hz)


def check_rate(rate_hz: float) -> None:
    if not (0 < rate_hz <= MAX_RATE_HZ) or not math.isfinite(rate_hz):
        raise ArgumentError("rate_hz", f"must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate_hz:g}")


def check_size(duration_s: float, rate_hz: float, what: str) -> None:
    """Refuse a run longer than ``MAX_DURATION_S`` or of more than ``MAX_SAMPLES`` cycles at
    ``rate_hz``, before anything is allocated; ``what`` says where the duration comes from."""
    if not math.isfinite(duration_s) or duration_s > MAX_DURATION_S:
        raise InputError(f"{what}: a run may last at most {MAX_DURATION_S:.0f} s (24 h)")
    cycles = duration_s * rate_hz + 1
    if cycles > MAX_SAMPLES:
        raise InputError(f"{what}, {cycles:,.0f} cycles at {rate_hz:g} Hz: a run may have at "
                         f"most {MAX_SAMPLES:,} cycles ({MAX_SAMPLES / rate_hz / 3600:.2g} h at "
                         "this rate); lower the control rate or shorten the run")


def gait_plan(robot: Robot, gait: str, *, frequency_hz: float, amplitude_mm: float,
              cycles: float, rate_hz: float, offset_mm: float = 0.0) -> Plan:
    """The named gait for the description's first three servo tendons."""
    from .gaits import GAITS, helical_roll

    check_rate(rate_hz)
    if gait not in GAITS:
        raise ArgumentError("gait", f"must be one of {', '.join(GAITS)}, got {gait!r}")
    servos = actuators_of(robot).servos
    if len(servos) != 3:
        raise ArgumentError("gait", f"drives three tendons; actuators.servos lists "
                            f"{len(servos)}", gait)
    for name, value, low in (("frequency_hz", frequency_hz, 0.0), ("cycles", cycles, 0.0)):
        if not value > low or not math.isfinite(value):
            raise ArgumentError(name, f"must be > 0, got {value:g}")
    if cycles > MAX_CYCLES:
        raise ArgumentError("cycles", f"must be at most {MAX_CYCLES:,}, got {cycles:g}")
    if frequency_hz * MIN_SAMPLES_PER_PERIOD > rate_hz:
        raise ArgumentError("frequency_hz", f"is too fast for a control rate of {rate_hz:g} "
                            f"Hz: a gait needs at least {MIN_SAMPLES_PER_PERIOD} cycles per "
                            f"period (at most {rate_hz / MIN_SAMPLES_PER_PERIOD:g} Hz)",
                            f"{frequency_hz:g} Hz")
    if not math.isfinite(amplitude_mm) or amplitude_mm < 0:
        raise ArgumentError("amplitude_mm", f"must be >= 0 mm, got {amplitude_mm:g}")
    if not math.isfinite(offset_mm):
        raise ArgumentError("offset_mm", f"must be a finite number of mm, got {offset_mm:g}")
    check_size((cycles + 1.0) / frequency_hz, rate_hz,
               f"gait {gait} at {frequency_hz:g} Hz for {cycles:g} cycles (plus half a cycle "
               f"of ramp in and out) runs {(cycles + 1.0) / frequency_hz:.4g} s")
    t, d = helical_roll(frequency_hz=frequency_hz, amplitude_mm=amplitude_mm, cycles=cycles,
                        offset_mm=offset_mm, rate_hz=rate_hz)
    source = (f"{gait} gait, {frequency_hz:g} Hz, amplitude {amplitude_mm:g} mm, "
              f"{cycles:g} cycles")
    return Plan(t, d, tuple(s.tendon for s in servos), source, rate_hz)


#: Longest hold of a pose in a ``hold_plan``, s.
MAX_HOLD_S = 600.0


def hold_plan(robot: Robot, preset: str, *, peak_mm: float, hold_s: float, rate_hz: float,
              steps: int = 8) -> Plan:
    """The poses of a ``simulate`` trajectory preset (``single``, ``combined``, ``mixed``,
    ``pull``, ``segments``) for the servo-driven tendons, each held ``hold_s`` seconds so
    that every shape is quasi-static, with straight moves between them at
    ``actuators.approach_speed``. Consecutive equal poses are one hold. ``ujtool dataset``
    finds the holds again in the log (the runs of cycles with one command) and makes one
    sample of each."""
    from .trajectories import MAX_STEPS, trajectory_preset

    check_rate(rate_hz)
    act = actuators_of(robot)
    names = [s.tendon for s in act.servos]
    if not (math.isfinite(hold_s) and 0 < hold_s <= MAX_HOLD_S):
        raise ArgumentError("hold_s", f"expected a hold of 0 to {MAX_HOLD_S:g} s, got "
                            f"{hold_s:g}")
    if not math.isfinite(peak_mm) or peak_mm == 0:
        raise ArgumentError("peak_mm", f"expected a non-zero pull in mm, got {peak_mm:g}")
    if not 2 <= steps <= MAX_STEPS:
        raise ArgumentError("steps", f"expected 2 to {MAX_STEPS} poses per ramp, got {steps}")
    index = {name: j for j, name in enumerate(names)}
    groups = [[index[robot.tendon_names[i]] for i in members if robot.tendon_names[i] in index]
              for _, members in robot.segments]
    poses = distinct_poses(trajectory_preset(preset, names, peak_mm, steps,
                                             [g for g in groups if g]))
    t, d = hold_breakpoints(poses, hold_s, act.approach_speed, rate_hz)
    check_size(float(t[-1]), rate_hz, f"preset {preset} ({len(poses)} poses held {hold_s:g} s, "
               f"moves at actuators.approach_speed {act.approach_speed:g} mm/s) runs "
               f"{t[-1]:.4g} s")
    source = (f"preset {preset}, peak {peak_mm:g} mm, {len(poses)} poses held {hold_s:g} s")
    return interpolate(t, d, tuple(names), rate_hz, source=source)


def tip_path_plan(robot: Robot, path: str | Path, rate_hz: float) -> Plan:
    """A tip path (``path``: targets.csv, ``sample, time, x, y, z`` mm in the base frame)
    as a plan: the displacements of the servo-driven tendons that put the tip on each
    target (``ujtool.InverseSolver``, each from the previous solution, friction from the
    motion), interpolated at the control rate. A target out of reach refuses the plan,
    naming the rows: the robot cannot follow that path."""
    from ..io.dataset import read_targets
    from ..shapes.inverse import InverseSolver

    names = [s.tendon for s in actuators_of(robot).servos]
    samples, time_s, targets = read_targets(path)
    check_rate(rate_hz)
    check_size(float(time_s[-1] - time_s[0]), rate_hz,
               f"{path}: column 'time' runs from {time_s[0]:g} to {time_s[-1]:g} s")
    solver = InverseSolver(robot, tendons=names)
    sols = solver.solve_path(targets, samples=samples)
    out = [s for s in sols if not s.reachable]
    if out:
        rows = ", ".join(f"{s.sample} ({s.tip_error_mm:.2f} mm, {s.binding})" for s in out[:8])
        raise InfeasibleError(f"{path}: {len(out)} of {len(sols)} targets are out of reach "
                              f"(tip error, what binds): samples {rows}"
                              f"{' ...' if len(out) > 8 else ''}; the inverse of each "
                              "target (ujtool.inverse) says why")
    table = np.array([[s.displacements[k] for k in names] for s in sols])
    plan = interpolate(time_s - time_s[0], table, tuple(names), rate_hz,
                       source=f"tip path {path} ({len(sols)} targets)")
    return replace(plan, tip_error_mm=max(s.tip_error_mm for s in sols))


def distinct_poses(poses: Array) -> Array:
    """``poses`` (N, m) without repeats of the pose before (one hold each)."""
    keep = np.ones(len(poses), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(poses, axis=0)) > 1e-9, axis=1)
    return poses[keep]


def hold_breakpoints(poses: Array, hold_s: float, speed_mm_s: float,
                     rate_hz: float) -> tuple[Array, Array]:
    """Breakpoints (time (B,) s, displacement (B, m) mm) that hold each pose ``hold_s``
    seconds and move straight between them at ``speed_mm_s`` (at least one cycle)."""
    moves = np.abs(np.diff(poses, axis=0)).max(axis=1) / speed_mm_s
    moves = np.maximum(moves, 1.0 / rate_hz)
    t, d, now = [0.0], [poses[0]], hold_s
    for k in range(1, len(poses)):
        t += [now, now + moves[k - 1]]
        d += [poses[k - 1], poses[k]]
        now += moves[k - 1] + hold_s
    t.append(now)
    d.append(poses[-1])
    return np.array(t), np.array(d)


def with_approach(plan: Plan, start_mm: Array, speed_mm_s: float) -> Plan:
    """The plan preceded by a straight move from ``start_mm`` (where the tendons are) to its
    first target at ``speed_mm_s``; unchanged when already there (within 0.01 mm)."""
    gap = float(np.max(np.abs(plan.displacement[0] - start_mm)))
    if gap < 0.01:
        return plan
    lead_s = gap / speed_mm_s
    if not math.isfinite(lead_s) or lead_s > MAX_DURATION_S:
        raise DescriptionError("description", "actuators.approach_speed",
                               f"{speed_mm_s:g} mm/s would take {lead_s:.3g} s to approach the "
                               f"first target {gap:.2f} mm away; a run may last at most "
                               f"{MAX_DURATION_S:.0f} s (24 h)")
    total = lead_s + plan.duration_s
    check_size(total, plan.rate_hz,
               f"{plan.source}: with the {lead_s:.4g} s approach to its first target (actuators."
               f"approach_speed {speed_mm_s:g} mm/s) the run lasts {total:.4g} s")
    steps = max(2, int(math.ceil(lead_s * plan.rate_hz)))
    s = np.arange(steps)[:, None] / steps
    lead = start_mm[None, :] + s * (plan.displacement[0] - start_mm)[None, :]
    t = np.concatenate([np.arange(steps) / plan.rate_hz, plan.time + steps / plan.rate_hz])
    return replace(plan, time=t, displacement=np.vstack([lead, plan.displacement]),
                   source=f"{plan.source} (after a {gap:.2f} mm approach)")


# -- checks ------------------------------------------------------------------------------------

def speed_limit_mm_s(servo: Servo, profile_velocity: int) -> float:
    """Fastest tendon speed the servo follows: Profile Velocity when set, else its default
    Velocity Limit (320 x 0.229 rpm = 73 rpm)."""
    units = profile_velocity or DEFAULT_VELOCITY_LIMIT
    return rpm_to_mm_s(units * VELOCITY_UNIT_RPM, servo.spool_radius)


def check_plan(robot: Robot, plan: Plan, zeros: dict[str, int], *,
               model: bool = True, speed: bool = True) -> PlanCheck:
    """Hold every target of ``plan`` against servo limits and the model; raise on the first
    violation (``InputError`` / ``DescriptionError`` / ``InfeasibleError``). ``speed``
    False: a move faster than a servo is recorded in the report, not refused (a simulation
    follows it at the servo's speed)."""
    act = actuators_of(robot)
    report = PlanCheck()
    at = plan.time
    check_speed = speed
    for j, servo in enumerate(act.servos):
        key = f"actuators.servos[{j}]"
        name, column = servo.tendon, plan.displacement[:, j]
        if servo.current_limit > MAX_CURRENT_LIMIT_MA:
            raise DescriptionError("description", f"{key}.current_limit", f"must be <= "
                                   f"{MAX_CURRENT_LIMIT_MA} mA (XC330-T288-T), got "
                                   f"{servo.current_limit:g}")
        k = int(np.argmax(np.abs(column)))
        if abs(column[k]) > servo.max_displacement:
            verb = "pulls" if column[k] > 0 else "releases"
            raise InputError(f"{plan.source}: {verb} tendon {name} to {column[k]:.2f} mm at "
                             f"t={at[k]:.2f} s; {key}.max_displacement allows "
                             f"±{servo.max_displacement:g} mm. Nothing was sent.")
        ticks = mm_to_ticks(column, servo.spool_radius, servo.direction, zeros[name])
        outside = (ticks < POSITION_RANGE[0]) | (ticks > POSITION_RANGE[1])
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise InputError(f"{plan.source}: tendon {name} at t={at[k]:.2f} s needs goal "
                             f"position {ticks[k]} ticks, outside the servo's range "
                             f"{POSITION_RANGE[0]}..{POSITION_RANGE[1]} (check its zero)")
        limit = speed_limit_mm_s(servo, act.profile_velocity)
        rates = np.abs(np.diff(column)) / np.maximum(np.diff(at), 1e-9) if len(at) > 1 else [0.0]
        k = int(np.argmax(rates))
        if check_speed and rates[k] > limit * 1.0001:
            raise InputError(f"{plan.source}: tendon {name} moves at {rates[k]:.1f} mm/s at "
                             f"t={at[k]:.2f} s; servo {servo.id} follows at most {limit:.1f} mm/s "
                             f"on its {servo.spool_radius:g} mm spool"
                             + (" (actuators.profile_velocity)" if act.profile_velocity else ""))
        report.max_mm[name], report.min_mm[name] = float(column.max()), float(column.min())
        report.max_speed_mm_s[name], report.speed_limit_mm_s[name] = float(rates[k]), limit
    if model:
        _check_model(robot, plan, act, report)
    return report


def model_samples(plan: Plan, limit: int = MAX_MODEL_CHECKS) -> NDArray[np.int64]:
    """Samples the model check visits: evenly spread (at most ``limit``) plus each tendon's
    extreme samples and the last one."""
    n = len(plan.time)
    picks = set(np.linspace(0, n - 1, min(n, limit)).round().astype(int).tolist())
    picks.update(np.argmax(plan.displacement, axis=0).tolist())
    picks.update(np.argmin(plan.displacement, axis=0).tolist())
    picks.add(n - 1)
    return np.array(sorted(picks), dtype=np.int64)


def _check_model(robot: Robot, plan: Plan, act: Actuators, report: PlanCheck) -> None:
    est = Estimator(robot)
    full = np.full((len(plan.time), len(est.names)), FREE)
    for j, name in enumerate(plan.tendons):
        full[:, est.names.index(name)] = plan.displacement[:, j]
    gammas = motion_direction(np.where(np.isfinite(full), full, 0.0))
    for k in model_samples(plan):
        shape = est.estimate(full[k], gamma=gammas[k])
        report.model_checks += 1
        stops = int(shape.equilibrium.at_limit.sum())
        report.max_axes_at_stop = max(report.max_axes_at_stop, stops)
        report.max_joint_angle_deg = max(report.max_joint_angle_deg,
                                         float(np.abs(shape.joint_angles_deg).max(initial=0)))
        pulls = ", ".join(f"{n}={v:.2f}" for n, v in zip(plan.tendons, plan.displacement[k],
                                                           strict=True))
        where = f"{plan.source}: at t={plan.time[k]:.2f} s ({pulls} mm)"
        if not shape.feasible:
            raise InfeasibleError(f"{where} the model finds no shape within the joint limits "
                                  f"(bend_limit {robot.joint.bend_limit:g} deg). Nothing was sent.")
        if stops > act.max_axes_at_stop:
            raise InfeasibleError(f"{where} {stops} joint axes rest on their mechanical stop; "
                                  f"actuators.max_axes_at_stop allows {act.max_axes_at_stop}. "
                                  "Nothing was sent.")
