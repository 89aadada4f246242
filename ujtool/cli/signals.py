"""How a command ends on a signal: SIGTERM and SIGHUP are raised where the process is, like
Ctrl-C's KeyboardInterrupt, so every command unwinds the same way (temporary outputs
removed, servos' torque off) and ends with one line and 128 + the signal's number. Light on
purpose (the standard library only): installed before anything else of ujtool is loaded,
so a signal while the modules load is one line too."""

from __future__ import annotations

import signal
import sys
from typing import Any

from ..errors import stop_behind


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the process is, like Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
        self.signal_name = signal.Signals(signum).name


#: The stop signals received, in order, and whether the one line about them was printed:
#: a signal that lands in typer's own code (while it parses) comes back as a bare exit code
#: 130, and ``main`` then says what it was.
RECEIVED: list[int] = []
REPORTED: list[bool] = []
#: The stop signal raised in the running command and not yet reported (``raise_if_lost``).
PENDING: list[int] = []


def _swallowed_here(frame: Any) -> bool:
    """Whether an exception raised in ``frame`` would be lost: Python's import machinery runs
    weak-reference callbacks (its module locks'), and an exception from one of those is
    printed as "Exception ignored" and the program goes on."""
    return frame is not None and frame.f_code.co_filename.startswith("<frozen importlib")


def _raise(signum: int, frame: Any, exc: KeyboardInterrupt) -> None:
    if _swallowed_here(frame):  # come back as soon as the import machinery is left
        import _thread

        _thread.interrupt_main(signal.Signals(signum))
        return
    RECEIVED.append(signum)
    PENDING[:] = [signum]
    raise exc


def raise_if_lost() -> None:
    """Raise again a stop signal whose exception was lost before anything reported it.
    A signal that lands inside compiled code comes back as an ``Exception`` (a
    ``SystemError`` it caused), and a library that takes any ``Exception`` for a failure of
    its own (a cache it then rebuilds, a step it retries) drops it and goes on: the command
    would run on as if no signal had come. Called where a long job reports its progress
    (``Status``), which no command does while it unwinds from a stop."""
    if PENDING:
        signum = PENDING[-1]
        raise KeyboardInterrupt() if signum == signal.SIGINT else Interrupted(signum)


def reported() -> None:
    """The stop signal has been told to the user: it is no longer pending."""
    REPORTED.append(True)
    PENDING.clear()


def _raise_interrupted(signum: int, frame: Any) -> None:
    _raise(signum, frame, Interrupted(signum))


def _raise_ctrl_c(signum: int, frame: Any) -> None:
    _raise(signum, frame, KeyboardInterrupt())


def _unraisable(hook: Any) -> None:
    """Python's hook for an exception it cannot raise (one from a ctypes callback, such as
    numba's cache writing a first compilation, or from a finalizer): a stop signal raised
    there would be printed as "Exception ignored ..." with a traceback, and the program
    would go on. Instead the signal is put back, to end the command in the next line of
    ordinary code; anything else goes to the hook that was there before."""
    if isinstance(hook.exc_value, KeyboardInterrupt) and PENDING:
        import _thread

        _thread.interrupt_main(signal.Signals(PENDING[-1]))
        return
    _PREVIOUS_UNRAISABLE(hook)


_PREVIOUS_UNRAISABLE = sys.unraisablehook


def install_signal_handlers() -> None:
    """SIGTERM and SIGHUP end a command like Ctrl-C (see ``Interrupted``); Ctrl-C is noted
    too (unless it is ignored, as in a script's background job: it stays ignored); a stop
    signal raised where Python cannot raise it comes back (``_unraisable``)."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise_interrupted)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _raise_ctrl_c)
    sys.unraisablehook = _unraisable


def last_interrupt() -> KeyboardInterrupt | None:
    """The last stop signal received and not yet reported, as the exception it raised."""
    if not RECEIVED or REPORTED:
        return None
    signum = RECEIVED[-1]
    return KeyboardInterrupt() if signum == signal.SIGINT else Interrupted(signum)


def interrupt_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The stop signal behind ``exc`` when a signal landed inside compiled code
    (``ujtool.errors.stop_behind``); None for any other error."""
    stop = stop_behind(exc, (KeyboardInterrupt,))
    return stop if isinstance(stop, KeyboardInterrupt) else None


def exit_code(exc: KeyboardInterrupt) -> int:
    """128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def signal_name(exc: KeyboardInterrupt) -> str:
    return exc.signal_name if isinstance(exc, Interrupted) else "Ctrl-C"


def exit_interrupted(exc: KeyboardInterrupt, done: str = "nothing was written") -> None:
    """End the process on a signal that came outside a command (while the modules load):
    one line on stderr, the signal's exit code."""
    reported()
    sys.stderr.write(f"error: interrupted ({signal_name(exc)}); {done}\n")
    sys.stderr.flush()
    sys.exit(exit_code(exc))
