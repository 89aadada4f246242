"""Stop signals while the servos are driven: Ctrl-C (SIGINT), SIGTERM and SIGHUP.

All three mean the same thing: stop the run, safely. Inside ``stop_signals()`` their
handler only *records* the first one; it never raises. The servo bus calls ``check()``
before every exchange (and a run checks once more at its end), which raises
``StopRequested`` there, between two packets, so the stop that follows (torque off on every
servo, the log closed) starts from a quiet bus and nothing can cut it short: a second or
third Ctrl-C, or a SIGTERM during the torque-off, is recorded and changes nothing. The
previous handlers come back when the outermost ``stop_signals()`` ends.

A command that exits because its run was stopped calls ``ignore_until_exit()`` first: the
user may well press Ctrl-C once more while the process ends, and Python resets its own
handlers to the system default while it tears itself down (a few hundred ms with numpy and
friends loaded), so that Ctrl-C would kill the process and lose the exit code.
"""

from __future__ import annotations

import atexit
import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType
from typing import Any

#: The signals that stop a run the way Ctrl-C does (those this platform has).
STOP_SIGNALS: tuple[signal.Signals, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class StopRequested(BaseException):
    """A stop signal arrived while the servos were driven (a ``BaseException``, like
    ``KeyboardInterrupt``, so ``except Exception`` does not swallow it)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal_label(signum))


def signal_label(signum: int) -> str:
    """'Ctrl-C' for SIGINT, else the signal's name ('SIGTERM', 'SIGHUP')."""
    if signum == signal.SIGINT:
        return "Ctrl-C"
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


#: How long after ``ignore_until_exit()`` stop signals are still ignored if the process
#: does not exit (the command ran in-process, e.g. under a test runner).
LINGER_S = 2.0


class _State:
    depth = 0
    signum: int | None = None
    previous: dict[int, Any] = {}
    exiting = False  # ignore_until_exit() was called inside the active stop_signals()
    lingering: dict[int, Any] = {}  # the handlers to give back once the linger is over
    linger_until = 0.0
    atexit_hooked = False


def _record(signum: int, frame: FrameType | None) -> None:
    if _State.signum is None:
        _State.signum = signum


def _linger(signum: int, frame: FrameType | None) -> None:
    """After a stopped run: ignore stop signals; once ``LINGER_S`` has passed (the process
    is still there), give the handlers back and pass this signal on to its own."""
    if time.monotonic() < _State.linger_until:
        return
    previous = _State.lingering.get(signum)
    _end_linger()
    if callable(previous):
        previous(signum, frame)
    elif previous in (None, signal.SIG_DFL):
        signal.raise_signal(signum)


def _end_linger() -> None:
    """Give back the handlers ``_linger`` stands in for (not those set since by others)."""
    if _State.lingering:
        _restore({sig: handler for sig, handler in _State.lingering.items()
                  if signal.getsignal(sig) is _linger})
        _State.lingering = {}


def _ignore_at_exit() -> None:
    if _State.lingering and threading.current_thread() is threading.main_thread():
        for sig in _State.lingering:  # SIG_IGN is the one setting Python keeps while it ends
            if signal.getsignal(sig) is _linger:
                signal.signal(sig, signal.SIG_IGN)


def ignore_until_exit() -> None:
    """The process is about to exit after a stopped run: when the active ``stop_signals()``
    ends, stop signals stay ignored until the interpreter has exited (or ``LINGER_S`` has
    passed, if it does not)."""
    if _State.depth:
        _State.exiting = True


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """Record stop signals instead of acting on them (nestable; the outermost installs the
    handler and restores the previous ones). Outside the main thread, where Python cannot
    install handlers, it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _State.depth == 0:
        _end_linger()
        _State.signum, _State.exiting = None, False
        previous: dict[int, Any] = {}
        try:
            for sig in STOP_SIGNALS:
                previous[sig] = signal.signal(sig, _record)
        except BaseException:
            _restore(previous)
            raise
        _State.previous = previous
    _State.depth += 1
    try:
        yield
    finally:
        _State.depth -= 1
        if _State.depth == 0:
            if _State.exiting:
                _State.lingering, _State.linger_until = _State.previous, time.monotonic() + LINGER_S
                for signum in _State.previous:
                    signal.signal(signum, _linger)
                if not _State.atexit_hooked:
                    atexit.register(_ignore_at_exit)
                    _State.atexit_hooked = True
            else:
                _restore(_State.previous)
            _State.previous, _State.signum, _State.exiting = {}, None, False


def _restore(previous: dict[int, Any]) -> None:
    for sig, handler in previous.items():
        # None: the handler was not installed from Python; the default is the best guess
        signal.signal(sig, signal.SIG_DFL if handler is None else handler)


def check() -> None:
    """Raise ``StopRequested`` if a stop signal has been recorded."""
    if _State.signum is not None:
        raise StopRequested(_State.signum)
