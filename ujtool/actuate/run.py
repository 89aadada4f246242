"""The control loop: run a checked plan on the servos, log it, stop safely on any fault.

Every cycle sync-writes the goal positions and sync-reads position, current and hardware
error status. Ctrl-C, SIGTERM, SIGHUP, an exception, a hardware error bit, a present
current over the servo's ``current_limit``, a bus timeout (after ``actuators.retries`` more
tries), a servo that does not answer at start, or a log that cannot be written (full disk,
I/O error) all end the same way: torque off on every servo, the log kept up to the last
good cycle with the outcome in its meta.yaml, and a ``HardwareError`` naming the servo (or
the file) and what. A servo of another model stops the run before anything is written to
the bus. Stop signals are recorded, not acted on mid-packet (see ``stopping``), so a second
or third Ctrl-C cannot cut the torque-off short.

The log folder is created only once every check has passed and the bus is ready, just
before torque goes on: a run refused by a check, a port or a servo leaves no folder behind.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import HardwareError, OutputError, UjtoolError, stop_behind
from ..io.description import Robot
from ..io.files import atomic_write_text, check_output_dir, describe_os_error, fsync_dir
from ..io.yamlio import dump_yaml
from . import stopping
from .bus import BusState, ServoBus, WrongModel, hardware_error_text
from .plan import Plan, actuators_of, check_plan, with_approach
from .stopping import StopRequested, signal_label, stop_signals
from .units import mm_to_ticks, ticks_to_mm

Array = NDArray[np.float64]
#: progress(cycle, cycles, seconds, position_mm, current_ma), called about 10 times a second.
Progress = Callable[[int, int, float, Array, Array], None]


#: A cycle later than this many control periods slips the rest of the plan by its delay.
SLIP_PERIODS = 0.5


@dataclass
class RunResult:
    """What a finished run did: cycles, time, achieved rate, cycles that came late (each
    slipped the rest of the plan by its delay), where the log is."""

    cycles: int
    duration_s: float
    rate_hz: float
    late_cycles: int
    log_dir: Path | None
    max_current_ma: dict[str, float] = field(default_factory=dict)


class LogError(HardwareError):
    """The run's log could not be written (full disk, I/O error): the run stops like a fault."""


def check_log_folder(folder: str | Path, *, force: bool = False, label: str = "log_dir",
                     inputs: Iterable[str | Path] = (), force_flag: str = "force=True") -> Path:
    """A log folder must not be a file, nor hold or be one of ``inputs``, and must be new
    or empty unless ``force`` (then its actuation.csv and meta.yaml are replaced).
    ``OutputError`` (exit 2) otherwise; creates nothing."""
    return check_output_dir(folder, label, inputs, force=force, force_flag=force_flag)


class RunLog:
    """A SPEC section 4 dataset being written: ``actuation.csv`` row by row (each row goes
    to the file as it is logged, so a fault keeps every good cycle) and ``meta.yaml`` (robot
    path, the run's UTC start, notes and the outcome; replaced atomically, so it is always
    whole). Besides the run time, every row has ``wallclock``: the host's UTC time of the
    cycle's read, s since the epoch to the microsecond, which ``ujtool dataset`` lines the
    instruments' own clocks up with.

    Creating it makes the folder (``check_log_folder`` first); a file that cannot be
    written raises ``LogError`` naming it and why, with what was written before kept and
    ``actuation.csv`` cut back to its last whole row.
    """

    def __init__(self, folder: str | Path, tendons: tuple[str, ...], robot_path: str | Path,
                 notes: str, *, force: bool = False) -> None:
        self.folder = check_log_folder(folder, force=force)
        self.csv_path, self.meta_path = self.folder / "actuation.csv", self.folder / "meta.yaml"
        self.tendons, self.robot_path, self.notes = tendons, str(robot_path), notes
        self.rows = 0
        self.start_utc: str | None = None
        self._fd: int | None = None
        self._size = 0
        created = not self.folder.exists()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LogError(f"cannot create the log folder {self.folder}: "
                           f"{describe_os_error(exc)}") from None
        try:
            self._meta("running")
            try:
                self._fd = os.open(self.csv_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
            except OSError as exc:
                raise self._error(self.csv_path, exc) from None
            cols = ["sample", "time", "wallclock", *tendons, *(f"{n}.position" for n in tendons),
                    *(f"{n}.current" for n in tendons)]
            self._append(",".join(cols) + "\n")
        except LogError:
            self._discard(created)
            raise

    def started(self, wallclock_ns: int) -> None:
        """Record the run's start (``time.time_ns()`` at run time 0) in meta.yaml."""
        self.start_utc = utc_text(wallclock_ns)
        self._meta("running")

    def row(self, sample: int, t: float, wallclock_ns: int, commanded: Array,
            position_mm: Array, current_ma: Array) -> None:
        values = [f"{v:.4f}" for v in commanded] + [f"{v:.4f}" for v in position_mm] + \
                 [f"{v:.0f}" for v in current_ma]
        wall = f"{wallclock_ns // 1_000_000_000}.{wallclock_ns // 1000 % 1_000_000:06d}"
        self._append(f"{sample},{t:.4f},{wall}," + ",".join(values) + "\n")
        self.rows += 1

    def close(self, outcome: str) -> None:
        """Close actuation.csv (synced to disk) and write the outcome into meta.yaml; the
        first file that fails raises ``LogError`` once both were tried."""
        problem: LogError | None = None
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                os.fsync(fd)
            except OSError as exc:
                problem = self._error(self.csv_path, exc)
            finally:
                os.close(fd)
        try:
            self._meta(outcome)
        except LogError as exc:
            problem = problem or exc
        if problem is not None:
            raise problem

    # -- writing -----------------------------------------------------------------------------
    def _append(self, text: str) -> None:
        """Write one whole line to actuation.csv; on failure cut it back to the last line."""
        if self._fd is None:
            raise LogError(f"cannot write {self.csv_path}: the log is closed")
        data = memoryview(text.encode())
        try:
            while data:
                written = os.write(self._fd, data)
                if written <= 0:
                    raise OSError(errno.EIO, os.strerror(errno.EIO))
                data = data[written:]
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            raise self._error(self.csv_path, exc) from None
        self._size += len(text.encode())

    def _meta(self, outcome: str) -> None:
        meta: dict[str, str] = {"robot": self.robot_path}
        if self.start_utc is not None:
            meta["start_utc"] = self.start_utc
        meta["notes"] = f"{self.notes}\noutcome: {outcome}"
        try:
            atomic_write_text(self.meta_path, dump_yaml(meta))
        except OutputError as exc:
            cause = exc.__cause__
            reason = describe_os_error(cause) if isinstance(cause, OSError) else str(exc)
            kept = " (its previous version is kept)" if self.meta_path.exists() else ""
            raise LogError(f"cannot write {self.meta_path}: {reason}{kept}") from None

    @staticmethod
    def _error(path: Path, exc: OSError) -> LogError:
        return LogError(f"cannot write {path}: {describe_os_error(exc)}")

    def _discard(self, created: bool) -> None:
        """Undo a log that could not even start: close, and remove what it made."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if created:
            for name in (self.csv_path, self.meta_path):
                with contextlib.suppress(OSError):
                    name.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                self.folder.rmdir()
                fsync_dir(self.folder.parent)


@contextlib.contextmanager
def safe_bus(robot: Robot, port: str | None, what: Callable[[], str],
             on_stop: Callable[[str], None] | None = None) -> Iterator[ServoBus]:
    """An open bus whose servos all answered with the right model; on any way out, torque
    off on every servo.

    A fault, a stop signal (Ctrl-C, SIGTERM, SIGHUP; recorded by ``stop_signals`` and
    raised at the next bus exchange, or here at the end) or any exception becomes a
    ``HardwareError`` that says what happened, ``what()`` (where the run was) and that
    torque is off; ``on_stop`` gets the outcome text for the log either way, and a failure
    of ``on_stop`` itself (a log that cannot be written) is a fault too. Bad input
    (another ``UjtoolError``) is re-raised as it is, after the same torque-off. While the
    servos are switched off and the log closed, stop signals are only recorded.
    """
    act = actuators_of(robot)
    bus = ServoBus(port or act.port, act.baudrate, [s.id for s in act.servos],
                   [s.tendon for s in act.servos], retries=act.retries)
    # untouched: nothing was written to the bus (no port, or a servo of another model)
    outcome, failed, closing, untouched = "completed", None, "", True

    def stop() -> list[str]:
        nonlocal failed, closing
        if failed is None:
            failed = [] if untouched else bus.torque_off_all()
            bus.close()
            if on_stop is not None:
                try:
                    on_stop(outcome)
                except HardwareError as exc:
                    closing = str(exc)
                except Exception as exc:  # noqa: BLE001 - the servos are off: report, go on
                    closing = f"could not close the log: {type(exc).__name__}: {exc}"
        return failed

    with stop_signals():
        try:
            bus.open()
            untouched = False  # from here on every way out sends torque off
            bus.check_models()
            yield bus
            stopping.check()  # a signal during the last exchange still counts
        except (StopRequested, KeyboardInterrupt) as exc:  # KeyboardInterrupt: off the main thread
            label = signal_label(getattr(exc, "signum", signal.SIGINT))
            outcome = f"interrupted ({label}) ({what()})"
        except UjtoolError as exc:
            untouched = untouched or isinstance(exc, WrongModel)
            outcome = f"{exc} ({what()})" if isinstance(exc, HardwareError) else str(exc)
            if not isinstance(exc, HardwareError):
                stop()
                if closing:
                    raise HardwareError(f"{exc}; {closing}") from None
                raise
        except Exception as exc:
            stop_signal = stop_behind(exc, (StopRequested, KeyboardInterrupt))
            if stop_signal is not None:  # it landed inside compiled code: a SystemError
                label = signal_label(getattr(stop_signal, "signum", signal.SIGINT))
                outcome = f"interrupted ({label}) ({what()})"
            else:
                outcome = (f"stopped by an unexpected {type(exc).__name__}: {exc} ({what()})\n"
                           + "".join(traceback.format_exception(exc)))
        except BaseException as exc:  # SystemExit, GeneratorExit: stop, log it, pass it on
            outcome = f"stopped by {type(exc).__name__} ({what()})"
            raise
        finally:
            stop()
    if outcome != "completed" or closing:
        first = outcome.splitlines()[0] if outcome != "completed" else "the run completed"
        if untouched:
            off = "nothing was written to any servo"
        elif not failed:
            off = "torque is off on every servo"
        else:
            off = f"could not confirm torque off on {', '.join(failed)}: switch off servo power"
        tail = f"; {closing}" if closing else ""
        raise HardwareError(f"{first}; {off}{tail}")


def utc_text(ns: int) -> str:
    """UTC time ``ns`` (nanoseconds since the epoch) as ISO 8601 with microseconds and Z."""
    import datetime

    stamp = datetime.datetime.fromtimestamp(ns // 1000 / 1e6, tz=datetime.UTC)
    return stamp.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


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
            progress: Progress | None = None, force: bool = False) -> RunResult:
    """Run a plan that passed ``check_plan`` on the servos and log it in ``log_dir`` (new
    or empty unless ``force``; created only when the run starts)."""
    act = actuators_of(robot)
    servos = act.servos
    limits = np.array([s.current_limit for s in servos])
    if log_dir is not None:
        check_log_folder(log_dir, force=force)
    log: RunLog | None = None
    clock = {"t0": time.monotonic(), "t": 0.0, "cycle": 0, "late": 0, "running": False}

    def where() -> str:
        if not clock["running"]:
            return "before anything moved"
        kept = f"; log kept up to sample {log.rows - 1}" if log and log.rows else ""
        return f"at cycle {clock['cycle']}, t={clock['t']:.2f} s{kept}"

    def close_log(outcome: str) -> None:
        if log is not None:
            log.close(outcome)

    def to_mm(ticks: NDArray[np.int64]) -> Array:
        return np.array([ticks_to_mm(ticks[j], s.spool_radius, s.direction, zeros[s.tendon])
                         for j, s in enumerate(servos)], dtype=float)

    peak = np.zeros(len(servos))
    with safe_bus(robot, port, where, close_log) as bus:
        bus.configure(act.mode, limits)
        state = bus.read_state()
        check_state(bus, state, limits)
        full = with_approach(plan, to_mm(state.position), act.approach_speed)
        if full is not plan:
            check_plan(robot, full, zeros)
        goals = np.column_stack([mm_to_ticks(full.displacement[:, j], s.spool_radius,
                                             s.direction, zeros[s.tendon])
                                 for j, s in enumerate(servos)])
        if log_dir is not None:
            log = RunLog(log_dir, plan.tendons, robot_path, notes, force=force)
        bus.enable(act.mode, limits, act.profile_velocity, state.position)
        clock["running"], n = True, len(full.time)
        every = max(1, int(full.rate_hz / 10))
        t0 = clock["t0"] = time.monotonic()
        slip = 0.0  # how far the schedule has slipped behind the plan (s)
        if log is not None:
            log.started(time.time_ns())
        for k in range(n):
            delay = t0 + slip + full.time[k] - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -SLIP_PERIODS / full.rate_hz:
                # late (a busy machine, a slow bus): the rest of the plan slips by the delay
                # instead of hurrying, so no servo moves faster than planned and every hold
                # keeps its length
                clock["late"] += 1
                slip -= delay
            bus.write_goals(goals[k])
            state = bus.read_state()
            t, wall = time.monotonic() - t0, time.time_ns()
            clock["cycle"], clock["t"] = k, t
            check_state(bus, state, limits)
            position = to_mm(state.position)
            peak = np.maximum(peak, np.abs(state.current))
            if log is not None:
                log.row(k, t, wall, full.displacement[k], position, state.current)
            if progress is not None and (k % every == 0 or k == n - 1):
                progress(k, n, t, position, state.current)
    duration = float(clock["t"])
    return RunResult(n, duration, (n - 1) / duration if duration > 0 else 0.0,
                     int(clock["late"]), log.folder if log else None,
                     {s.tendon: float(p) for s, p in zip(servos, peak, strict=True)})
