"""A calibration dataset from a run's log and what the instruments recorded meanwhile.

``ujtool actuate --trajectory PRESET --hold S`` (or a sequence with repeated rows) holds
every pose for a while; the FBGS software and the motion-capture software record on their
own clocks. ``build_dataset`` turns that into a SPEC dataset in three steps:

1. **Holds.** The log's runs of consecutive cycles with one command (to the log's 0.1 um)
   are the holds; each becomes one sample, numbered in run order.
2. **Clocks.** An instrument's time axis is put on the run's (``t_run = u - offset``):
   ``u`` is the instrument's time mapped through the log's ``wallclock`` column as if the
   two clocks agreed (files with a UTC time: FBGS logs, Motive exports), or the file's own
   time axis (files without one: Vicon, relative plain CSV; the offset is then the run's
   start on that axis). The offset is estimated by matching the measured motion to the
   commanded motion: for a trial offset, the measured positions (tip, or points along the
   fibre) are regressed on the tendons' displacements at the shifted times (constant,
   linear and quadratic terms: any sensor frame, any unknown gain, the chord's
   shortening) and on the directions of motion (friction's hysteresis); the offset that
   leaves the least variance unexplained wins. Two things that delay the response with no
   clock off are left out of the score: the robot ringing down after each move (the first
   ``settle`` seconds of every hold, at most half of it) and the moves that reverse a
   tendon (friction holds the shape until the tension has turned round). With the servos'
   measured positions as the displacements, their own lag drops out too. Candidates come
   from cross-correlating the speed of the motion with the speed of the command (FFT,
   every lag at once); they are refined on a 20 ms grid, the best at a quarter of the
   instrument's sample period and finally by a parabola through its best three. The holds
   make this well-posed: motion happens only between them. The result reports its
   *sharpness* (how far the offset can move before the unexplained variance doubles) and
   the best other candidate; a candidate within 25% of the best is ambiguous and is
   warned about. ``clock_offset=`` skips the estimate.
3. **Medians.** Each hold's shape (every fibre point) or tip is the median over the
   measurements after its first ``settle`` seconds. A hold with fewer than
   ``MIN_SETTLED`` measurements there is dropped with a warning naming it; a hold whose
   measurement still drifts between the first and the second half of that window by more
   than the noise allows is reported (it was not quasi-static).

The servo-measured positions and currents (``<tendon>.position``, ``.current``) of the
log become each sample's medians over the same window, so ``calibrate`` can check that
every sample had settled.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, InputError, argument
from ..io.dataset import Actuation, DataWarning, parse_utc, read_actuation
from . import ShapeLog, TipLog
from .fbgs import UTC_OFFSET as FBGS_UTC_OFFSET
from .mocap import UTC_OFFSET as MOCAP_UTC_OFFSET

Array = NDArray[np.float64]

#: Default seconds of each hold left out before its median (the robot settling).
SETTLE_S = 0.5
#: Fewest measurements a hold's settled part must hold to become a sample.
MIN_SETTLED = 5
#: Fewest cycles of one command that make a hold (a ramp never repeats its command).
MIN_HOLD_CYCLES = 3
#: Absolute clocks (UTC files and a log with wallclock) are searched this far apart, s.
ABSOLUTE_WINDOW_S = 60.0
#: A second candidate offset within this factor of the best's unexplained variance is
#: ambiguous.
AMBIGUOUS = 1.25
#: Measurements the candidate offsets are compared on (every k-th of a long recording).
COARSE_POINTS = 6000
#: The instrument must cover at least this share of the run (or the run of it).
MIN_OVERLAP = 0.5


class AlignmentWarning(DataWarning):
    """A clock offset is ambiguous, or holds were dropped or had not settled."""


@dataclass(frozen=True)
class Hold:
    """One held command of the run: cycles ``first..last`` of the log, run times."""

    index: int
    first: int
    last: int
    start_s: float
    end_s: float
    command: Array


@dataclass(frozen=True)
class Alignment:
    """How an instrument's clock was put on the run's: ``offset_s`` (instrument minus run,
    see the module docstring), ``sharpness_s`` (how far it may move before the unexplained
    variance doubles; None when given), ``unexplained`` (the share of the motion's variance
    the command leaves unexplained at the offset), the best other candidate and its
    share, and whether the instrument's file carried an absolute (UTC) time."""

    instrument: str
    path: Path
    offset_s: float
    given: bool
    absolute: bool
    sharpness_s: float | None = None
    unexplained: float | None = None
    runner_up_s: float | None = None
    runner_up_unexplained: float | None = None
    ambiguous: bool = False

    def describe(self) -> str:
        """One line: the offset, how it was found, how sharp."""
        if self.absolute:
            what = (f"{self.path.name}'s clock is {self.offset_s:+.3f} s ahead of the host's"
                    if self.offset_s >= 0 else
                    f"{self.path.name}'s clock is {-self.offset_s:.3f} s behind the host's")
        else:
            what = (f"the run started {self.offset_s:.3f} s into {self.path.name}"
                    if self.offset_s >= 0 else
                    f"{self.path.name} started {-self.offset_s:.3f} s into the run")
        if self.given:
            return f"{what} (given)"
        sharp = f"sharp to {1000 * self.sharpness_s:.0f} ms" if self.sharpness_s else "flat"
        tail = ""
        if self.runner_up_s is not None and self.runner_up_unexplained is not None:
            tail = (f"; next best {self.runner_up_s - self.offset_s:+.2f} s away leaves "
                    f"{self.runner_up_unexplained / max(self.unexplained or 0.0, 1e-12):.1f}x "
                    "the unexplained motion")
        return (f"{what} (estimated, {sharp}; {100 * (self.unexplained or 0.0):.1f}% of the "
                f"motion unexplained{tail})")

    def as_json(self) -> dict[str, Any]:
        return {"instrument": self.instrument, "file": str(self.path),
                "offset_s": self.offset_s, "given": self.given, "absolute": self.absolute,
                "sharpness_s": self.sharpness_s, "unexplained": self.unexplained,
                "runner_up_s": self.runner_up_s,
                "runner_up_unexplained": self.runner_up_unexplained,
                "ambiguous": self.ambiguous}


@dataclass(frozen=True)
class BuiltDataset:
    """A dataset in memory, as ``write_built`` puts it on disk, and how it was made."""

    actuation: Any            # pandas.DataFrame: the SPEC actuation table
    fbg: Any | None           # pandas.DataFrame (sample, s, x, y, z) or None
    tip: Any | None           # pandas.DataFrame (sample, x, y, z) or None
    meta: dict[str, Any]
    holds: list[Hold]
    alignments: list[Alignment]
    dropped: dict[int, str] = field(default_factory=dict)   # hold index -> why
    unsettled: dict[int, float] = field(default_factory=dict)  # hold index -> drift, mm
    noise_mm: dict[str, float] = field(default_factory=dict)
    #: for the picture: the log's run time (K,) and command (K, m), the tendons' names,
    #: and per instrument (run time (N,), the motion that stands for it (N, 3) mm)
    run_time: Array = field(default_factory=lambda: np.zeros(0))
    run_command: Array = field(default_factory=lambda: np.zeros((0, 0)))
    tendons: tuple[str, ...] = ()
    traces: dict[str, tuple[Array, Array]] = field(default_factory=dict)
    settle_s: float = SETTLE_S

    def summary(self) -> dict[str, Any]:
        """The --json object of ``ujtool dataset``."""
        return {"samples": int(len(self.actuation)), "holds": len(self.holds),
                "dropped": [{"hold": k, "reason": v} for k, v in sorted(self.dropped.items())],
                "unsettled": [{"hold": k, "drift_mm": v}
                              for k, v in sorted(self.unsettled.items())],
                "alignment": [a.as_json() for a in self.alignments],
                "noise_mm": self.noise_mm,
                "fbg_points": 0 if self.fbg is None else int(len(self.fbg)),
                "tip_points": 0 if self.tip is None else int(len(self.tip))}


# -- holds --------------------------------------------------------------------------------------

def find_holds(act: Actuation, path: Path | str = "actuation.csv") -> list[Hold]:
    """The runs of at least ``MIN_HOLD_CYCLES`` consecutive cycles with one command."""
    d = np.round(act.displacement, 4)
    same = np.all((d[1:] == d[:-1]) | (np.isnan(d[1:]) & np.isnan(d[:-1])), axis=1)
    starts = np.flatnonzero(np.r_[True, ~same])
    ends = np.r_[starts[1:] - 1, len(d) - 1]
    holds: list[Hold] = []
    for first, last in zip(starts, ends, strict=True):
        if last - first + 1 >= MIN_HOLD_CYCLES:
            holds.append(Hold(len(holds), int(first), int(last), float(act.time[first]),
                              float(act.time[last]), act.displacement[first].copy()))
    if not holds:
        raise InputError(f"{path}: no held pose (no command repeated for {MIN_HOLD_CYCLES} "
                         "cycles); record a run that holds every pose (a trajectory preset "
                         "with a hold time, or a sequence with repeated rows)")
    return holds


# -- clocks ------------------------------------------------------------------------------------

def host_clock(act: Actuation, meta: dict[str, Any]) -> tuple[Array, Array] | None:
    """(run time (N,), host UTC (N,)) of the log's cycles: its ``wallclock`` column, else
    meta.yaml's ``start_utc`` plus the run time; None when the log has neither."""
    if "wallclock" in act.extras.columns:
        wall = act.extras["wallclock"].to_numpy(float)
        ok = np.isfinite(wall)
        if ok.sum() >= 2:
            return act.time[ok], wall[ok]
    start = parse_utc(meta.get("start_utc"))
    if start is not None:
        return act.time, start + act.time
    return None


def nominal_time(times: Array, absolute: bool, clock: tuple[Array, Array] | None) -> Array:
    """The instrument's times on the run's axis as if the clocks agreed (see module)."""
    if absolute and clock is not None:
        run, wall = clock
        # wall = a + b run, fitted (the host's clock is steady over a run)
        b, a = np.polyfit(run, wall, 1) if len(run) > 1 else (1.0, wall[0] - run[0])
        return (times - a) / b
    if absolute:  # a UTC file but a log without wall clock: only relative times compare
        return times - times[0]
    return times


def _features(d: Array, gamma: Array) -> Array:
    """Regressors of the measured motion on the displacements d and the directions of
    motion gamma (+1 pulling, -1 releasing): 1, d_i, d_i d_j (i <= j), gamma_i and
    gamma_i d_i. The direction terms take up friction's hysteresis, which would otherwise
    read as a delay of the response (and so as a clock offset)."""
    n, m = d.shape
    iu = np.triu_indices(m)
    quad = (d[:, :, None] * d[:, None, :])[:, iu[0], iu[1]]
    return np.hstack([np.ones((n, 1)), d, quad, gamma, gamma * d])


@dataclass
class _Signals:
    run_t: Array        # (K,) run time of the log's cycles
    drive: Array        # (K, m) displacement reaching the tendons (positions when logged)
    gamma: Array        # (K, m) direction of the command's motion (+1 pulling, -1 releasing)
    u: Array            # (N,) instrument times on the run's axis as if the clocks agreed
    y: Array            # (N, c) measured positions (NaN rows: not tracked)
    skip_from: Array    # (J,) run times from which ...
    skip_to: Array      # (J,) ... to which the score leaves the motion out (disjoint, sorted)


def _unexplained(sig: _Signals, offset: float, min_share: float) -> float:
    """The share of the measured motion's variance that the command at ``u - offset``
    leaves unexplained (inf when the overlap is too short)."""
    tau = sig.u - offset
    inside = (tau >= sig.run_t[0]) & (tau <= sig.run_t[-1]) & np.all(np.isfinite(sig.y), 1)
    # what is not a clock's lag is left out (see ``_skipped``)
    k = np.searchsorted(sig.skip_from, tau, side="right") - 1
    ringing = (k >= 0) & (tau < sig.skip_to[np.maximum(k, 0)])
    if inside.sum() < max(20, min_share * len(sig.u)):
        return math.inf
    inside &= ~ringing
    if inside.sum() < 20:
        return math.inf
    d = np.column_stack([np.interp(tau[inside], sig.run_t, sig.drive[:, j])
                         for j in range(sig.drive.shape[1])])
    at = np.clip(np.searchsorted(sig.run_t, tau[inside], side="right") - 1, 0, None)
    x = _features(d, sig.gamma[at])
    y = sig.y[inside]
    y = y - y.mean(axis=0)
    total = float(np.sum(y * y))
    if total <= 0:
        return math.inf
    # least squares by its normal equations (16 x 16 for three tendons): a direction
    # column that stays constant repeats the constant one, so the small system is solved
    # by lstsq, which takes the minimum-norm solution
    scale = np.sqrt(np.sum(x * x, axis=0)) + 1e-12
    xs = x / scale
    coef, *_ = np.linalg.lstsq(xs.T @ xs, xs.T @ y, rcond=1e-10)
    res = y - xs @ coef
    return float(np.sum(res * res)) / total


def _skipped(holds: list[Hold], ring: float) -> tuple[Array, Array]:
    """Intervals of run time the offset's score leaves out, (from, to) sorted and merged:
    the ``ring`` seconds after every move (the robot ringing down: a dynamic lag) and every
    move that reverses a tendon together with its ring (friction holds the shape until the
    tension has turned round: a lag in displacement that a clock offset would mimic)."""
    lo, hi = [], []
    for k, hold in enumerate(holds):
        lo.append(hold.start_s)
        hi.append(hold.start_s + ring)
        if k >= 2:
            now = np.sign(np.nan_to_num(hold.command - holds[k - 1].command))
            before = np.sign(np.nan_to_num(holds[k - 1].command - holds[k - 2].command))
            if np.any(now * before < 0):
                lo.append(holds[k - 1].end_s)
                hi.append(hold.start_s + ring)
    order = np.argsort(lo)
    merged: list[list[float]] = []
    for a, b in zip(np.asarray(lo)[order], np.asarray(hi)[order], strict=True):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    arr = np.array(merged, dtype=float).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]


def _speed(values: Array, step: float) -> Array:
    """Speed of a multi-column signal sampled every ``step`` s (NaN-safe)."""
    v = np.nan_to_num(np.diff(values, axis=0) / step)
    return np.r_[0.0, np.linalg.norm(v, axis=1)]


def _candidates(sig: _Signals, lo: float, hi: float, step: float, count: int = 8) -> Array:
    """Offsets in [lo, hi] where the measured speed best correlates with the commanded
    speed (FFT cross-correlation on a common grid of ``step`` s), best first."""
    grid_run = np.arange(sig.run_t[0], sig.run_t[-1], step)
    drive = np.column_stack([np.interp(grid_run, sig.run_t, sig.drive[:, j])
                             for j in range(sig.drive.shape[1])])
    a = _speed(drive, step)
    ok = np.all(np.isfinite(sig.y), axis=1)
    grid_u = np.arange(sig.u[0], sig.u[-1], step)
    meas = np.column_stack([np.interp(grid_u, sig.u[ok], sig.y[ok, j])
                            for j in range(sig.y.shape[1])])
    b = _speed(meas, step)
    # smooth both over ~0.1 s: the robot's response is not a box like the command's
    width = max(1, int(round(0.1 / step)))
    kernel = np.ones(width) / width
    a, b = np.convolve(a, kernel, "same"), np.convolve(b, kernel, "same")
    a, b = a - a.mean(), b - b.mean()
    n = len(a) + len(b)
    size = 1 << (n - 1).bit_length()
    corr = np.fft.irfft(np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size)), size)
    # corr[k] = sum_t b[t + k] a[t]: the measurement at grid_u[t + k] is the run at
    # grid_run[t], so offset = grid_u[0] + k step - grid_run[0] (k wraps negative)
    lags = np.arange(size)
    lags = np.where(lags > size // 2, lags - size, lags)
    offsets = grid_u[0] + lags * step - grid_run[0]
    keep = (offsets >= lo) & (offsets <= hi)
    if not keep.any():
        return np.array([])
    offsets, corr = offsets[keep], corr[keep]
    order = np.argsort(offsets)
    offsets, corr = offsets[order], corr[order]
    peaks = np.flatnonzero((corr >= np.r_[-np.inf, corr[:-1]]) & (corr >= np.r_[corr[1:], -np.inf]))
    best = peaks[np.argsort(corr[peaks])[::-1]]
    chosen: list[float] = []
    for k in best:
        if all(abs(offsets[k] - c) > 0.25 for c in chosen):
            chosen.append(float(offsets[k]))
        if len(chosen) >= count:
            break
    return np.array(chosen)


def estimate_offset(sig: _Signals, lo: float, hi: float, period: float,
                    min_share: float) -> tuple[float, float, float, float | None, float | None]:
    """(offset, sharpness, unexplained share, runner-up offset, its share) by the
    regression score, searched from the speed cross-correlation's candidates."""
    coarse = max(period, 0.02)
    candidates = _candidates(sig, lo, hi, coarse / 2 if coarse > 0.04 else 0.02)
    if len(candidates) == 0:
        return math.nan, math.nan, math.inf, None, None
    # the candidates are told apart on every k-th measurement (at most COARSE_POINTS)
    k = max(1, math.ceil(len(sig.u) / COARSE_POINTS))
    thin = replace(sig, u=sig.u[::k], y=sig.y[::k])
    refined = []
    for c in candidates:
        grid = c + np.arange(-0.3, 0.3 + 1e-9, 0.02)
        scores = np.array([_unexplained(thin, g, min_share) for g in grid])
        k = int(np.argmin(scores))
        refined.append((scores[k], float(grid[k])))
    refined.sort()
    best_score, best = refined[0]
    if not math.isfinite(best_score):
        return math.nan, math.nan, math.inf, None, None
    refined = [(_unexplained(sig, o, min_share), o) for _, o in refined]
    # fine: a quarter of the instrument's sample period, then a parabola
    h = max(period / 4, 1e-3)
    grid = best + np.arange(-0.03, 0.03 + 1e-12, h)
    scores = np.array([_unexplained(sig, g, min_share) for g in grid])
    k = int(np.clip(np.argmin(scores), 1, len(grid) - 2))
    s0, s1, s2 = scores[k - 1], scores[k], scores[k + 1]
    curvature = s0 - 2 * s1 + s2
    offset = float(grid[k])
    if curvature > 0 and math.isfinite(curvature):
        offset += 0.5 * h * (s0 - s2) / curvature
    score = _unexplained(sig, offset, min_share)
    # sharpness: the shift at which the unexplained share doubles (from the curvature)
    sharp = math.sqrt(2 * score / (curvature / h**2)) if curvature > 0 else math.inf
    others = [(s, o) for s, o in refined[1:] if abs(o - offset) > 0.25 and math.isfinite(s)]
    runner = others[0] if others else (None, None)
    return offset, sharp, score, runner[1], runner[0]


def align(name: str, path: Path, times: Array, absolute: bool, y: Array, act: Actuation,
          clock: tuple[Array, Array] | None, drive: Array, given: float | None,
          period: float, holds: list[Hold], settle: float) -> tuple[Alignment, Array]:
    """An instrument's ``Alignment`` and its times on the run's axis."""
    abs_clock = absolute and clock is not None
    u = nominal_time(times, absolute, clock)
    missing = int((~np.all(np.isfinite(y), axis=1)).sum())
    run0, run1 = float(act.time[0]), float(act.time[-1])
    duration = run1 - run0
    if given is not None:
        alignment = Alignment(name, path, float(given), True, abs_clock)
    else:
        from ..model.commands import motion_direction

        gamma = motion_direction(drive)
        # the ring-down left out of the score: at most half of a typical hold
        typical = float(np.median([h.end_s - h.start_s for h in holds]))
        sig = _Signals(act.time, drive, gamma, u, y, *_skipped(holds, min(settle, 0.5 * typical)))
        record = float(u[-1] - u[0])
        min_share = MIN_OVERLAP * min(duration, record) / max(record, 1e-9)
        if abs_clock:
            lo, hi = -ABSOLUTE_WINDOW_S, ABSOLUTE_WINDOW_S
        else:
            lo = float(u[0]) - run1 + MIN_OVERLAP * min(duration, record)
            hi = float(u[-1]) - run0 - MIN_OVERLAP * min(duration, record)
        offset, sharp, score, runner, runner_score = estimate_offset(sig, lo, hi, period,
                                                                     min_share)
        if not math.isfinite(offset):
            raise InputError(_no_overlap(path, name, u, act, abs_clock, missing=missing))
        alignment = Alignment(name, path, offset, False, abs_clock, sharp, score, runner,
                              runner_score,
                              runner_score is not None and runner_score < AMBIGUOUS * score)
        if alignment.ambiguous:
            warnings.warn(f"{path}: the clock offset is ambiguous: {offset:+.3f} s leaves "
                          f"{100 * score:.1f}% of the motion unexplained, {runner:+.3f} s "
                          f"{100 * (runner_score or 0):.1f}%; check the result or give "
                          f"{argument('clock_offset' if name == 'fbgs' else 'mocap_clock_offset')}"
                          " S",
                          AlignmentWarning, stacklevel=3)
    tau = u - alignment.offset_s
    inside = (tau >= run0) & (tau <= run1)
    if inside.sum() < MIN_OVERLAP * min(len(u), duration / max(period, 1e-9)):
        raise InputError(_no_overlap(path, name, tau, act, abs_clock, alignment.offset_s,
                                     missing))
    return alignment, tau


def _no_overlap(path: Path, name: str, u: Array, act: Actuation, absolute: bool,
                offset: float | None = None, missing: int = 0) -> str:
    flag = argument("clock_offset" if name == "fbgs" else "mocap_clock_offset")
    zone = " " + (FBGS_UTC_OFFSET if name == "fbgs" else MOCAP_UTC_OFFSET) + " HOURS"
    at = f" at the offset {offset:+.3f} s" if offset is not None else ""
    span = (f"it covers run time {u[0]:.1f}..{u[-1]:.1f} s{at}, the run 0..{act.time[-1]:.1f} s"
            if absolute else f"it records {u[-1] - u[0]:.1f} s, the run lasts "
            f"{act.time[-1] - act.time[0]:.1f} s")
    hint = (f"if that computer's clock is on another time zone pass{zone}, or give {flag} S"
            if absolute else f"give {flag} S")
    gap = float(np.median(u) - 0.5 * (act.time[0] + act.time[-1]))
    if absolute and abs(gap) > 600:
        hours = round(gap / 1800) / 2
        hint = (f"it is {gap / 3600:+.2f} h off: if that computer's clock is on UTC{hours:+g}, "
                f"pass{zone.replace('HOURS', f'{hours:g}')}; or give {flag} S")
    if missing * 2 > len(u):  # not the clocks: most rows have no position
        return (f"{path}: {missing} of {len(u)} rows have no position (not tracked, or NaN): "
                "too few measurements to put on the run's clock")
    return (f"{path}: does not overlap the run in time ({span}; at least "
            f"{100 * MIN_OVERLAP:.0f}% must); {hint}")


# -- medians -----------------------------------------------------------------------------------

def _settled(tau: Array, hold: Hold, settle: float) -> NDArray[np.bool_]:
    """Times ``tau`` in ``hold`` after its first ``settle`` s, up to its last cycle."""
    return (tau >= hold.start_s + settle) & (tau <= hold.end_s)


def _noise(y: Array) -> float:
    """Noise std of a measured signal from the MAD of its first differences."""
    d = np.diff(y, axis=0)
    d = d[np.all(np.isfinite(d), axis=1)]
    if len(d) < 3:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d, axis=0))) / math.sqrt(2))


def _drift(y: Array) -> float:
    """Change of the median between the first and the second half of a window, mm."""
    half = len(y) // 2
    return float(np.linalg.norm(np.nanmedian(y[half:], axis=0) - np.nanmedian(y[:half], axis=0)))


# -- the whole job -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Run:
    """An actuate log as ``dataset`` uses it: its table, meta.yaml, the actuation.csv it
    came from, its holds and its host clock (``host_clock``)."""

    actuation: Actuation
    meta: dict[str, Any]
    csv: Path
    holds: list[Hold]
    clock: tuple[Array, Array] | None


def read_run(run: str | Path, tendons: tuple[str, ...]) -> Run:
    """An actuate log folder (or its actuation.csv): its table, meta.yaml and holds; an
    ``InputError`` when it is no log or holds no pose."""
    from ..io.yamlio import read_yaml

    run = Path(run)
    csv = run / "actuation.csv" if run.is_dir() else run
    if not csv.is_file():
        raise InputError(f"{run}: not an actuate log (expected the folder of a run's log, "
                         "with actuation.csv and meta.yaml)")
    act = read_actuation(csv, tendons)
    _check_clock(csv, "time", act.time, act.samples)
    if "wallclock" in act.extras.columns:
        _check_clock(csv, "wallclock", act.extras["wallclock"].to_numpy(float), act.samples)
    meta_path = csv.parent / "meta.yaml"
    meta = (read_yaml(meta_path) or {}) if meta_path.is_file() else {}
    if not isinstance(meta, dict):
        raise InputError(f"{meta_path}: expected a mapping (robot, start_utc, notes)")
    return Run(act, meta, csv, find_holds(act, csv), host_clock(act, meta))


def _check_clock(csv: Path, column: str, values: Array, samples: NDArray[np.int64]) -> None:
    """A log's clock must not run back: the first sample where it does is an error naming
    the column (a clock that stands for a cycle or two is a coarse one, not a fault)."""
    ok = np.flatnonzero(np.isfinite(values))
    back = np.flatnonzero(np.diff(values[ok]) < 0)
    if len(back):
        i, j = ok[back[0]], ok[back[0] + 1]
        raise InputError(f"{csv}: column {column!r}: sample {samples[j]}'s {values[j]:.6f} is "
                         f"before sample {samples[i]}'s {values[i]:.6f}; the log's clock "
                         "must not run back")


def build_dataset(robot: Any, run: str | Path | Run, *, fbgs: ShapeLog | None = None,
                  mocap: TipLog | None = None, settle: float = SETTLE_S,
                  clock_offset: float | None = None, mocap_clock_offset: float | None = None,
                  robot_path: str | Path | None = None) -> BuiltDataset:
    """One sample per hold of the run at ``run`` (an actuate log folder, or its
    ``read_run``), the shape and/or tip the instruments measured over its settled part
    (module docstring)."""
    if fbgs is None and mocap is None:
        raise InputError(f"give {argument('fbgs')} SHAPES.txt and/or {argument('mocap')} "
                         "TAKE.csv: the measurements to make the dataset of")
    if not (math.isfinite(settle) and settle >= 0):
        raise ArgumentError("settle", f"expected seconds >= 0, got {settle:g}")
    tendons = tuple(robot.tendon_names)
    log = run if isinstance(run, Run) else read_run(run, tendons)
    act, holds = log.actuation, log.holds
    drive = _drive(act, tendons)
    period = float(np.median(np.diff(act.time))) if len(act.time) > 1 else 0.02
    found = _Medians(holds, settle)
    alignments: list[Alignment] = []
    if fbgs is not None:
        pick = np.unique(np.linspace(0, fbgs.points.shape[1] - 1, 8).round().astype(int))
        y = fbgs.points[:, pick, :].reshape(len(fbgs.time), -1).astype(float)
        alignment, tau = align("fbgs", fbgs.path, fbgs.time, fbgs.absolute, y, act, log.clock,
                               drive, clock_offset, max(1.0 / fbgs.rate_hz, period), holds,
                               settle)
        alignments.append(alignment)
        # the picked point that moves most stands for the shape's motion (a fibre may run
        # on past the robot's tip, where nothing moves)
        spread = y.reshape(len(y), len(pick), 3)
        most = int(np.argmax(np.nanvar(spread, axis=0).sum(axis=1)))
        found.collect("fbgs", tau, fbgs.points, spread[:, most, :], "FBGS")
    if mocap is not None:
        alignment, tau = align("mocap", mocap.path, mocap.time, mocap.absolute, mocap.points,
                               act, log.clock, drive, mocap_clock_offset,
                               max(1.0 / mocap.rate_hz, period), holds, settle)
        alignments.append(alignment)
        found.collect("mocap", tau, mocap.points, mocap.points, "motion-capture")
    keep = found.kept()
    found.warn(log.csv, keep)
    table, fbg, tip = _tables(act, tendons, keep, settle, found, fbgs)
    return BuiltDataset(table, fbg, tip, _meta(log, keep, settle, alignments, robot_path),
                        holds, alignments, found.dropped, found.unsettled, found.noise,
                        act.time, act.displacement, tendons, found.traces, settle)


def _drive(act: Actuation, tendons: tuple[str, ...]) -> Array:
    """What each tendon did (N, m): the servo-measured position where the log has it, the
    command elsewhere (loose entries as 0)."""
    drive = act.displacement.copy()
    for j, name in enumerate(tendons):
        col = f"{name}.position"
        if col in act.extras.columns:
            measured = act.extras[col].to_numpy(float)
            drive[:, j] = np.where(np.isfinite(measured), measured, drive[:, j])
    return np.nan_to_num(drive)


class _Medians:
    """The instruments' measurements per hold: the median over each hold's settled part,
    the holds dropped (too few settled measurements) or still moving, each instrument's
    noise and its trace for the picture."""

    def __init__(self, holds: list[Hold], settle: float) -> None:
        self.holds, self.settle = holds, settle
        self.dropped: dict[int, str] = {}
        self.unsettled: dict[int, float] = {}
        self.noise: dict[str, float] = {}
        self.per_hold: dict[str, dict[int, Any]] = {}
        self.traces: dict[str, tuple[Array, Array]] = {}

    def collect(self, name: str, tau: Array, values: NDArray[Any], motion: Array,
                label: str) -> None:
        """One instrument's medians: ``values`` (N, ...) on the run's clock ``tau``;
        ``motion`` (N, 3) the point that stands for its motion (settling, noise)."""
        sigma = _noise(motion)
        self.noise[name] = sigma
        got: dict[int, Any] = {}
        for hold in self.holds:
            window = _settled(tau, hold, self.settle) & np.all(np.isfinite(motion), axis=1)
            n = int(window.sum())
            if n < MIN_SETTLED:
                self.dropped.setdefault(hold.index, f"{n} settled {label} measurements (fewer "
                                        f"than {MIN_SETTLED}) after {argument('settle')} "
                                        f"{self.settle:g} s")
                continue
            got[hold.index] = np.median(values[window], axis=0)
            drift = _drift(motion[window])
            limit = 5 * 1.25 * sigma * math.sqrt(2.0 / max(n // 2, 1)) + 1e-3
            if drift > limit:
                self.unsettled[hold.index] = max(self.unsettled.get(hold.index, 0.0), drift)
        self.per_hold[name] = got
        self.traces[name] = (tau, np.asarray(motion, dtype=float))

    def kept(self) -> list[Hold]:
        """The holds every instrument measured."""
        return [h for h in self.holds if all(h.index in got for got in self.per_hold.values())]

    def warn(self, csv: Path, keep: list[Hold]) -> None:
        """One warning for the dropped holds and one for those still moving; an error when
        no hold is left."""
        if self.dropped:
            names = ", ".join(f"{k} (t={self.holds[k].start_s:.1f} s)"
                              for k in sorted(self.dropped)[:10])
            more = f" and {len(self.dropped) - 10} more" if len(self.dropped) > 10 else ""
            reason = next(iter(self.dropped.values()))
            warnings.warn(f"{len(self.dropped)} of {len(self.holds)} holds dropped: {names}"
                          f"{more}: {reason}", AlignmentWarning, stacklevel=3)
        if not keep:
            raise InputError(f"{csv}: no hold has {MIN_SETTLED} settled measurements; is "
                             f"{argument('settle')} {self.settle:g} s longer than the holds, "
                             "or did the instruments record another run?")
        if self.unsettled:
            names = ", ".join(f"{k} ({v:.2f} mm)" for k, v in sorted(self.unsettled.items())[:10])
            warnings.warn(f"{len(self.unsettled)} holds still moved after {argument('settle')} "
                          f"{self.settle:g} s (drift between the halves of the settled part): "
                          f"{names}; a longer {argument('settle')} or a longer hold",
                          AlignmentWarning, stacklevel=3)


def _tables(act: Actuation, tendons: tuple[str, ...], keep: list[Hold], settle: float,
            found: _Medians, fbgs: ShapeLog | None) -> tuple[Any, Any, Any]:
    """The dataset's tables (SPEC 4): actuation (each hold's command, and the servos'
    position and current over its settled part), fbg and/or tip."""
    import pandas as pd

    table = pd.DataFrame({"sample": [h.index for h in keep], "time": [h.start_s for h in keep]})
    for j, name in enumerate(tendons):
        table[name] = [h.command[j] for h in keep]
    for kind in ("position", "current"):
        for name in tendons:
            col = f"{name}.{kind}"
            if col in act.extras.columns:
                values = act.extras[col].to_numpy(float)
                table[col] = [float(np.nanmedian(values[_window_rows(act, h, settle)]))
                              for h in keep]
    fbg = tip = None
    if fbgs is not None:
        shapes = np.stack([found.per_hold["fbgs"][h.index] for h in keep]).astype(float)
        p = len(fbgs.s)
        fbg = pd.DataFrame({"sample": np.repeat([h.index for h in keep], p),
                            "s": np.tile(fbgs.s, len(keep)),
                            "x": shapes[:, :, 0].ravel(), "y": shapes[:, :, 1].ravel(),
                            "z": shapes[:, :, 2].ravel()})
    if "mocap" in found.per_hold:
        pts = np.stack([found.per_hold["mocap"][h.index] for h in keep])
        tip = pd.DataFrame({"sample": [h.index for h in keep], "x": pts[:, 0],
                            "y": pts[:, 1], "z": pts[:, 2]})
    return table, fbg, tip


def _meta(log: Run, keep: list[Hold], settle: float, alignments: list[Alignment],
          robot_path: str | Path | None) -> dict[str, Any]:
    """meta.yaml of the dataset: the robot, the run's start and how it was made."""
    out: dict[str, Any] = {}
    if robot_path is not None:
        out["robot"] = str(robot_path)
    elif log.meta.get("robot"):
        out["robot"] = str(log.meta["robot"])
    if log.meta.get("start_utc") is not None:
        out["start_utc"] = str(log.meta["start_utc"])
    lines = [f"ujtool dataset: {len(keep)} samples, one per hold of {log.csv} (median after "
             f"{settle:g} s)"] + [a.describe() for a in alignments]
    out["notes"] = "\n".join(lines)
    return out


def _window_rows(act: Actuation, hold: Hold, settle: float) -> NDArray[np.int64]:
    """The log's cycles in ``hold``'s settled part (all of its cycles if none is)."""
    rows = np.arange(hold.first, hold.last + 1)
    sel = rows[_settled(act.time[rows], hold, settle)]
    return sel if len(sel) else rows


def write_built(built: BuiltDataset, out: str | Path) -> Path:
    """Write actuation.csv, fbg.csv and/or tip.csv and meta.yaml: all together or none."""
    from ..io.dataset import write_dataset_folder

    return write_dataset_folder(out, built.actuation, built.fbg, built.tip, built.meta)
