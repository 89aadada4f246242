"""A simulated run as the lab's instruments record it: for testing ``ujtool dataset``.

What a bench run leaves behind, from the truth simulator (``ujtool.simulate``):

- ``run/``: the log ``ujtool actuate --trajectory PRESET --hold S --log run`` writes:
  ``actuation.csv`` at the control rate with ``wallclock`` (host UTC, with the jitter of a
  real loop), the command, ``<tendon>.position`` (a servo following its goal with a
  first-order lag, quantized to its encoder's ticks) and ``<tendon>.current``, and
  ``meta.yaml`` with the run's UTC start.
- ``shapes.txt``: an FBGS Illumisense log at ``fbgs_rate_hz`` (100 Hz), on a clock
  ``clock_offset_s`` ahead of the host's and in the time zone ``fbgs_utc_offset_h``,
  started before the run and stopped after it with its last line cut short; the fibre's
  points 1 mm apart in the sensor's frame (``Truth.sensor_*``), in cm, with the truth's
  noise; a few samples flagged with an error status.
- ``take.csv``: an OptiTrack Motive 1.23 export of a marker at the tip at
  ``mocap_rate_hz`` (120 Hz), on its own clock (``mocap_clock_offset_s``), with gaps.
- ``truth.yaml``: the truth (as ``simulate`` writes it) and the clocks.

Between holds the shape follows the servos' positions (quasi-static solves along each move,
joint angles interpolated between them), and after every move the chain rings down: a
damped oscillation of the move's change of joint angles (``ring_*``), so that the start of
every hold is not settled, as on a real robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..actuate.plan import distinct_poses, hold_breakpoints, interpolate
from ..io.description import Robot
from ..io.yamlio import dump_yaml
from ..model.kinematics import euler_xyz, link_frames
from .simulator import (
    Truth,
    TruthRobot,
    actuator_output,
    direction_of_motion,
    estimator_equivalent,
    servo_currents,
    truth_record,
)

Array = NDArray[np.float64]
TICK_MM_PER_MM_SPOOL = 2 * math.pi / 4096  # one encoder tick on a 1 mm spool, mm


@dataclass(frozen=True)
class RunSettings:
    """How the simulated bench records (units in the names)."""

    hold_s: float = 2.0
    rate_hz: float = 50.0                  # the actuate control loop
    move_speed_mm_s: float = 5.0           # actuators.approach_speed
    servo_lag_s: float = 0.04              # first-order lag of a servo behind its goal
    spool_radius_mm: float = 5.0           # for the encoder's quantization
    fbgs_rate_hz: float = 100.0
    clock_offset_s: float = 3.217          # FBGS clock minus the host's
    fbgs_utc_offset_h: float = 1.0         # the FBGS computer's time zone
    fbgs_lead_s: float = 2.3               # FBGS recording starts this long before the run
    fbgs_error_share: float = 0.002        # samples flagged with an error status
    mocap_rate_hz: float = 120.0
    mocap_clock_offset_s: float = -1.84    # motion-capture clock minus the host's
    mocap_utc_offset_h: float = -5.0
    mocap_gap_share: float = 0.01          # frames the tracker loses
    ring_gain: float = 0.25                # transient: share of the move's joint change
    ring_hz: float = 4.0
    ring_decay_s: float = 0.09
    start_utc: float = 1797415200.0        # 2026-12-16 10:00:00 UTC
    cut_last: bool = True

    @property
    def caught_up_s(self) -> float:
        """How long after its goal stops a servo has caught up with it (8 lags: e^-8)."""
        return 8 * self.servo_lag_s


@dataclass
class SimulatedRun:
    """What ``write_run`` puts on disk, in memory."""

    log: Any                       # pandas.DataFrame: actuation.csv of the run (None: a
                                   # run that actuate logged, see instruments_for_log)
    hold_commands: Array           # (H, m) the held commands, in order
    fbgs_time_utc: Array           # (F,) instrument clock, UTC s
    fbgs_points_mm: NDArray[np.float32]  # (F, P, 3) sensor frame
    fbgs_errors: NDArray[np.bool_]
    mocap_time_s: Array            # (M,) from the take's start
    mocap_start_utc: float         # the take's start on the mocap computer's clock
    mocap_points_mm: Array         # (M, 3) tracker frame, NaN = lost
    truth: Truth
    settings: RunSettings
    equivalent: dict[str, Any]


def simulate_run(robot: Robot, poses: Array, truth: Truth,
                 settings: RunSettings | None = None) -> SimulatedRun:
    """Run the truth robot through ``poses`` (N, m) mm, each held, as a bench records it."""
    import pandas as pd

    cfg = settings or RunSettings()
    rng = np.random.default_rng(truth.seed + 7)
    poses = distinct_poses(np.asarray(poses, dtype=float))
    breaks_t, breaks_d = hold_breakpoints(poses, cfg.hold_s, cfg.move_speed_mm_s, cfg.rate_hz)
    plan = interpolate(breaks_t, breaks_d, tuple(robot.tendon_names), cfg.rate_hz,
                       "simulated run")
    t = plan.time
    command = plan.displacement
    # the servos follow with a first-order lag (exact discretization), quantized to ticks
    alpha = 1.0 - math.exp(-1.0 / (cfg.rate_hz * cfg.servo_lag_s))
    position = np.empty_like(command)
    state = command[0].copy()
    for k in range(len(t)):
        state = state + alpha * (command[k] - state)
        position[k] = state
    tick = TICK_MM_PER_MM_SPOOL * cfg.spool_radius_mm
    logged_position = np.round(position / tick) * tick
    jitter = rng.normal(0.0, 3e-4, len(t))
    run_time = t + np.abs(jitter)
    run = _record(robot, run_time, command, position, truth, cfg, rng, cfg.start_utc)
    currents = servo_currents(robot, run.pop("tension_n"), cfg.spool_radius_mm)
    wall = cfg.start_utc + run_time + rng.normal(0.0, 2e-5, len(t))
    names = list(robot.tendon_names)
    log = pd.DataFrame({"sample": np.arange(len(t)), "time": run_time, "wallclock": wall})
    for j, name in enumerate(names):
        log[name] = command[:, j]
    for j, name in enumerate(names):
        log[f"{name}.position"] = logged_position[:, j]
    for j, name in enumerate(names):
        log[f"{name}.current"] = currents[:, j].astype(int)
    return SimulatedRun(log, poses, truth=truth, settings=cfg, **run)


def instruments_for_log(robot: Robot, folder: str | Path, truth: Truth,
                        settings: RunSettings | None = None) -> SimulatedRun:
    """What the instruments would have recorded during a run that ``ujtool actuate``
    logged in ``folder`` (on the servo emulator, say): the truth robot follows the log's
    servo positions (its commands where a tendon has none); the FBGS and motion-capture
    clocks are the host's (the log's ``wallclock``) plus the settings' offsets."""
    from ..instruments.build import read_run

    cfg = settings or RunSettings()
    rng = np.random.default_rng(truth.seed + 7)
    log = read_run(folder, tuple(robot.tendon_names))
    act, clock = log.actuation, log.clock
    if clock is None:
        from ..errors import InputError

        raise InputError(f"{folder}: the log has neither a wallclock column nor start_utc in "
                         "meta.yaml: the instruments' clocks cannot be simulated")
    run_t, wall = clock
    b, a = np.polyfit(run_t, wall, 1) if len(run_t) > 1 else (1.0, wall[0] - run_t[0])
    command = np.nan_to_num(act.displacement)
    position = command.copy()
    for j, name in enumerate(robot.tendon_names):
        col = f"{name}.position"
        if col in act.extras.columns:
            measured = act.extras[col].to_numpy(float)
            position[:, j] = np.where(np.isfinite(measured), measured, command[:, j])
    # the log's host clock runs at b s per run second: the instruments see host time
    cfg = replace(cfg, start_utc=float(a))
    run = _record(robot, act.time * b, command, position, truth, cfg, rng, float(a))
    run.pop("tension_n")
    holds = np.array([h.command for h in log.holds])
    return SimulatedRun(None, holds, truth=truth, settings=cfg, **run)


def _record(robot: Robot, t: Array, command: Array, position: Array, truth: Truth,
            cfg: RunSettings, rng: np.random.Generator, start_utc: float) -> dict[str, Any]:
    """The truth along a run (run times ``t``, commands and the servos' positions) and what
    the instruments record of it: the fields of ``SimulatedRun`` after the log and the
    base tensions (N) at ``t`` as ``tension_n``."""
    # quasi-static truth along the servo positions: at each hold's end and along each move
    sim = TruthRobot(robot, truth)
    solve_at = _solve_times(t, command, cfg)
    drive = np.column_stack([np.interp(solve_at, t, position[:, j])
                             for j in range(position.shape[1])])
    effective = actuator_output(drive, truth.dead_band_mm, truth.backlash_mm)
    gammas = direction_of_motion(drive)
    q_states, tensions = [], []
    q = None
    for k in range(len(solve_at)):
        previous = effective[k - 1] if k else np.zeros(effective.shape[1])
        q, tension = sim.equilibrium(effective[k], gammas[k], q, previous)
        q_states.append(q)
        tensions.append(tension)
    q_solved = np.array(q_states)
    tension_n = np.array(tensions)
    moves = _moves(t, command)
    reach = cfg.caught_up_s

    def joint_angles(run_t: Array) -> Array:
        """Joint angles at run times: the quasi-static path plus each move's ring-down.
        Along a move the angles are interpolated in the servos' progress (the shape follows
        the tendons, not the clock), between holds they stay."""
        base = np.column_stack([np.interp(run_t, solve_at, q_solved[:, j])
                                for j in range(q_solved.shape[1])])
        pos_t = np.column_stack([np.interp(run_t, t, position[:, j])
                                 for j in range(position.shape[1])])
        for start, stop in moves:
            span = (solve_at >= t[start] - 1e-9) & (solve_at <= t[stop] + reach + 1e-9)
            change = command[stop] - command[start]
            live = (run_t >= t[start]) & (run_t <= t[stop] + reach)
            if span.sum() >= 2 and live.any() and np.dot(change, change) > 0:
                progress_at = (drive[span] - command[start]) @ change / np.dot(change, change)
                order = np.argsort(progress_at)
                progress = (pos_t[live] - command[start]) @ change / np.dot(change, change)
                base[live] = np.column_stack([
                    np.interp(progress, progress_at[order], q_solved[span][order, j])
                    for j in range(q_solved.shape[1])])
        for start, stop in moves:
            end_t = t[stop]
            before = np.array([np.interp(t[start], solve_at, q_solved[:, j])
                               for j in range(q_solved.shape[1])])
            after = np.array([np.interp(end_t + reach, solve_at, q_solved[:, j])
                              for j in range(q_solved.shape[1])])
            dt = run_t - end_t
            live = (dt > 0) & (dt < 12 * cfg.ring_decay_s)
            if live.any():
                ring = cfg.ring_gain * np.exp(-dt[live] / cfg.ring_decay_s) * np.sin(
                    2 * math.pi * cfg.ring_hz * dt[live])
                base[live] += ring[:, None] * (after - before)[None, :]
        return base

    # the FBGS interrogator: its own steady clock, started before the run
    run_end = float(t[-1])
    f_host = np.arange(-cfg.fbgs_lead_s, run_end + 1.7, 1.0 / cfg.fbgs_rate_hz) + \
        rng.uniform(0, 1.0 / cfg.fbgs_rate_hz)
    fbgs_points = _fibre(sim, joint_angles(np.clip(f_host, 0, run_end)), truth, rng)
    errors = rng.random(len(f_host)) < cfg.fbgs_error_share
    # motion capture: a marker on the tip, its own clock and rate, some lost frames
    m_host = np.arange(-1.1, run_end + 1.3, 1.0 / cfg.mocap_rate_hz)
    marker = _marker(sim, joint_angles(np.clip(m_host, 0, run_end)), truth, rng)
    marker[rng.random(len(m_host)) < cfg.mocap_gap_share] = np.nan
    return {"fbgs_time_utc": start_utc + f_host + cfg.clock_offset_s,
            "fbgs_points_mm": fbgs_points, "fbgs_errors": errors,
            "mocap_time_s": m_host - m_host[0],
            "mocap_start_utc": start_utc + m_host[0] + cfg.mocap_clock_offset_s,
            "mocap_points_mm": marker, "equivalent": estimator_equivalent(truth, sim),
            "tension_n": np.column_stack([np.interp(t, solve_at, tension_n[:, j])
                                          for j in range(tension_n.shape[1])])}


def _moves(t: Array, command: Array) -> list[tuple[int, int]]:
    """(first, last) cycle of every move: the runs where the command changes."""
    change = np.r_[False, np.any(np.abs(np.diff(command, axis=0)) > 1e-12, axis=1)]
    out, k = [], 0
    while k < len(t):
        if change[k]:
            first = k - 1
            while k < len(t) and change[k]:
                k += 1
            out.append((first, k - 1))
        k += 1
    return out


def _solve_times(t: Array, command: Array, cfg: RunSettings) -> Array:
    """Run times of the quasi-static solves: the start, four along each move and its
    servo catching up, and the end of every hold."""
    times = [float(t[0])]
    for first, last in _moves(t, command):
        span = (t[last] - t[first]) + 5 * cfg.servo_lag_s
        times += [float(t[first] + f * span) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
        times.append(float(t[last] + cfg.caught_up_s))
    times.append(float(t[-1]))
    out = np.unique(np.clip(times, t[0], t[-1]))
    return out


def _fibre(sim: TruthRobot, q: Array, truth: Truth,
           rng: np.random.Generator) -> NDArray[np.float32]:
    """FBG points 1 mm apart from the fibre's zero to the tip (N, P, 3), sensor frame."""
    rot = euler_xyz(np.radians(truth.sensor_rotation_deg))
    pos = np.asarray(truth.sensor_position_mm, dtype=float)
    length = float(sim.link_lengths.sum())
    s = np.arange(0.0, length - truth.arc_offset_mm + 1e-9, 1.0)
    arc = s + truth.arc_offset_mm
    keep = arc >= 0
    s, arc = s[keep], arc[keep]
    knots = np.concatenate([[0.0], np.cumsum(sim.link_lengths)])
    out = np.empty((len(q), len(s), 3), dtype=np.float32)
    sigma = (truth.noise_mm + truth.noise_growth * s)[:, None]
    for k, qk in enumerate(q):
        _, pts = link_frames(qk, sim.link_lengths)
        base = np.stack([np.interp(arc, knots, pts[:, c]) for c in range(3)], axis=1)
        out[k] = (base - pos) @ rot + rng.standard_normal(base.shape) * sigma
    return out


def _marker(sim: TruthRobot, q: Array, truth: Truth, rng: np.random.Generator) -> Array:
    """The tracked marker (N, 3) in the tracker frame (registered like the fibre)."""
    rot = euler_xyz(np.radians(truth.sensor_rotation_deg))
    pos = np.asarray(truth.sensor_position_mm, dtype=float)
    offset = np.asarray(truth.marker_offset_mm, dtype=float)
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        frames, pts = link_frames(qk, sim.link_lengths)
        out[k] = (pts[-1] + frames[-1] @ offset - pos) @ rot
    return out + rng.standard_normal(out.shape) * truth.mocap_noise_mm


def write_run(run: SimulatedRun, out: str | Path, robot_path: str | Path) -> Path:
    """Write run/ (actuation.csv, meta.yaml; not for ``instruments_for_log``), shapes.txt,
    take.csv and truth.yaml into ``out``, all together or none."""
    from ..actuate.run import utc_text
    from ..instruments.fbgs import write_fbgs
    from ..instruments.mocap import write_motive
    from ..io.files import output_folder

    cfg = run.settings
    out = Path(out)
    start = utc_text(int(round(cfg.start_utc * 1e9)))
    with output_folder(out) as tmp:
        if run.log is not None:
            (tmp / "run").mkdir()
            run.log.to_csv(tmp / "run" / "actuation.csv", index=False, float_format="%.6f")
            meta = {"robot": str(robot_path), "start_utc": start,
                    "notes": "simulated by ujtool simulate --instruments (an actuate log "
                             "with holds)\noutcome: completed"}
            (tmp / "run" / "meta.yaml").write_text(dump_yaml(meta))
        write_fbgs(tmp / "shapes.txt", run.fbgs_time_utc, run.fbgs_points_mm,
                   utc_offset_h=cfg.fbgs_utc_offset_h, errors=run.fbgs_errors,
                   cut_last=cfg.cut_last)
        write_motive(tmp / "take.csv", run.mocap_time_s, run.mocap_points_mm, body="tip",
                     start_utc=run.mocap_start_utc, utc_offset_h=cfg.mocap_utc_offset_h,
                     rate_hz=cfg.mocap_rate_hz)
        truth = truth_record(run.truth, run.equivalent)
        truth["clocks"] = {"fbgs_clock_offset_s": cfg.clock_offset_s,
                           "fbgs_utc_offset_h": cfg.fbgs_utc_offset_h,
                           "fbgs_rate_hz": cfg.fbgs_rate_hz,
                           "mocap_clock_offset_s": cfg.mocap_clock_offset_s,
                           "mocap_utc_offset_h": cfg.mocap_utc_offset_h,
                           "mocap_rate_hz": cfg.mocap_rate_hz,
                           "hold_s": cfg.hold_s, "start_utc": start}
        (tmp / "truth.yaml").write_text(dump_yaml(truth))
    return out
