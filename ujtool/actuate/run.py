"""The control loop: run a checked plan on the servos, log it, stop safely on any fault.

Every cycle sync-writes the goal positions and sync-reads position, current and hardware
error status. Ctrl-C, an exception, a hardware error bit, a present current over the
servo's ``current_limit``, a bus timeout (after ``actuators.retries`` more tries) or a servo
that does not answer at start all end the same way: torque off on every servo, the log
flushed up to the last good cycle, and a ``HardwareError`` naming the servo and what.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
import yaml
from numpy.typing import NDArray

from ..description import Robot
from ..errors import HardwareError, InputError, UjtoolError
from .bus import BusState, ServoBus, hardware_error_text
from .plan import Plan, actuators_of, check_plan, with_approach
from .units import mm_to_ticks, ticks_to_mm

Array = NDArray[np.float64]
#: progress(cycle, cycles, seconds, position_mm, current_ma), called about 10 times a second.
Progress = Callable[[int, int, float, Array, Array], None]


@dataclass
class RunResult:
    """What a finished run did: cycles, time, achieved rate, where the log is."""

    cycles: int
    duration_s: float
    rate_hz: float
    late_cycles: int
    log_dir: Path | None
    max_current_ma: dict[str, float] = field(default_factory=dict)


class RunLog:
    """A SPEC section 4 dataset being written: ``actuation.csv`` row by row (flushed every
    cycle, so a fault keeps every good cycle) and ``meta.yaml`` (robot path, notes)."""

    def __init__(self, folder: str | Path, tendons: tuple[str, ...], robot_path: str | Path,
                 notes: str) -> None:
        self.folder = Path(folder)
        if self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise InputError(f"--log {self.folder}: exists and is not an empty folder; "
                             "choose a new one (a log is never overwritten)")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.tendons, self.robot_path, self.notes = tendons, str(robot_path), notes
        self.rows = 0
        self.last_time = 0.0
        self._meta("running")
        self._csv: IO[str] | None = (self.folder / "actuation.csv").open("w", newline="")
        cols = ["sample", "time", *tendons, *(f"{n}.position" for n in tendons),
                *(f"{n}.current" for n in tendons)]
        self._csv.write(",".join(cols) + "\n")

    def row(self, sample: int, t: float, commanded: Array, position_mm: Array,
            current_ma: Array) -> None:
        assert self._csv is not None
        values = [f"{v:.4f}" for v in commanded] + [f"{v:.4f}" for v in position_mm] + \
                 [f"{v:.0f}" for v in current_ma]
        self._csv.write(f"{sample},{t:.4f}," + ",".join(values) + "\n")
        self._csv.flush()
        self.rows += 1
        self.last_time = t

    def close(self, outcome: str) -> None:
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        self._meta(outcome)

    def _meta(self, outcome: str) -> None:
        meta = {"robot": self.robot_path, "notes": f"{self.notes}\noutcome: {outcome}"}
        (self.folder / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


@contextlib.contextmanager
def _no_interrupts() -> Iterator[None]:
    """Shield the torque-off from a second Ctrl-C (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def safe_bus(robot: Robot, port: str | None, what: Callable[[], str],
             on_stop: Callable[[str], None] | None = None) -> Iterator[ServoBus]:
    """An open bus whose servos all answered; on any way out, torque off on every servo.

    A fault (or Ctrl-C, or any exception) becomes a ``HardwareError`` that says what
    happened, ``what()`` (where the run was) and that torque is off; ``on_stop`` gets the
    outcome text for the log either way.
    """
    act = actuators_of(robot)
    bus = ServoBus(port or act.port, act.baudrate, [s.id for s in act.servos],
                   [s.tendon for s in act.servos], retries=act.retries)
    outcome, failed = "completed", None

    def stop() -> list[str]:
        nonlocal failed
        if failed is None:
            with _no_interrupts():
                failed = bus.torque_off_all()
                bus.close()
                if on_stop is not None:
                    on_stop(outcome)
        return failed

    try:
        bus.open()
        bus.ping_all()
        yield bus
    except KeyboardInterrupt:
        outcome = f"interrupted (Ctrl-C) ({what()})"
    except UjtoolError as exc:
        outcome = f"{exc} ({what()})" if isinstance(exc, HardwareError) else str(exc)
        if not isinstance(exc, HardwareError):
            stop()
            raise
    except Exception as exc:
        outcome = (f"stopped by an unexpected {type(exc).__name__}: {exc} ({what()})\n"
                   + "".join(traceback.format_exception(exc)))
    finally:
        stop()
    if outcome != "completed":
        first = outcome.splitlines()[0]
        off = ("torque is off on every servo" if not failed else
               f"could not confirm torque off on {', '.join(failed)}: switch off servo power")
        raise HardwareError(f"{first}; {off}")


def check_state(bus: ServoBus, state: BusState, limits: Array) -> None:
    """Hardware error bits and present current against each servo's limit."""
    for i, dxl_id in enumerate(bus.ids):
        if state.error[i]:
            raise HardwareError(f"{bus.who(dxl_id)}: {hardware_error_text(int(state.error[i]))} "
                                "(Hardware Error Status)")
        if abs(state.current[i]) > limits[i]:
            raise HardwareError(f"{bus.who(dxl_id)}: present current {state.current[i]:.0f} mA "
                                f"over its current_limit {limits[i]:g} mA")


def execute(robot: Robot, plan: Plan, zeros: dict[str, int], *, robot_path: str | Path,
            port: str | None = None, log_dir: str | Path | None = None, notes: str = "",
            progress: Progress | None = None) -> RunResult:
    """Run a plan that passed ``check_plan`` on the servos and log it."""
    act = actuators_of(robot)
    servos = act.servos
    limits = np.array([s.current_limit for s in servos])
    log = RunLog(log_dir, plan.tendons, robot_path, notes) if log_dir is not None else None
    clock = {"t0": time.monotonic(), "t": 0.0, "cycle": 0, "late": 0, "running": False}

    def where() -> str:
        if not clock["running"]:
            return "before anything moved"
        kept = f"; log kept up to sample {log.rows - 1}" if log and log.rows else ""
        return f"at cycle {clock['cycle']}, t={clock['t']:.2f} s{kept}"

    def to_mm(ticks: NDArray[np.int64]) -> Array:
        return np.array([ticks_to_mm(ticks[j], s.spool_radius, s.direction, zeros[s.tendon])
                         for j, s in enumerate(servos)], dtype=float)

    peak = np.zeros(len(servos))
    with safe_bus(robot, port, where, log.close if log else None) as bus:
        bus.configure(act.mode, limits)
        state = bus.read_state()
        check_state(bus, state, limits)
        full = with_approach(plan, to_mm(state.position), act.approach_speed)
        if full is not plan:
            check_plan(robot, full, zeros)
        goals = np.column_stack([mm_to_ticks(full.displacement[:, j], s.spool_radius,
                                             s.direction, zeros[s.tendon])
                                 for j, s in enumerate(servos)])
        bus.enable(act.mode, limits, act.profile_velocity, state.position)
        clock["running"], n = True, len(full.time)
        every = max(1, int(full.rate_hz / 10))
        t0 = clock["t0"] = time.monotonic()
        for k in range(n):
            delay = t0 + full.time[k] - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.5 / full.rate_hz:
                clock["late"] += 1
            bus.write_goals(goals[k])
            state = bus.read_state()
            t = time.monotonic() - t0
            clock["cycle"], clock["t"] = k, t
            check_state(bus, state, limits)
            position = to_mm(state.position)
            peak = np.maximum(peak, np.abs(state.current))
            if log is not None:
                log.row(k, t, full.displacement[k], position, state.current)
            if progress is not None and (k % every == 0 or k == n - 1):
                progress(k, n, t, position, state.current)
    duration = float(clock["t"])
    return RunResult(n, duration, (n - 1) / duration if duration > 0 else 0.0,
                     int(clock["late"]), log.folder if log else None,
                     {s.tendon: float(p) for s, p in zip(servos, peak, strict=True)})
