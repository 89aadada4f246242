"""How a command ends on a signal: SIGTERM and SIGHUP are raised where the process is, like
Ctrl-C's KeyboardInterrupt, so every command unwinds the same way (temporary outputs
removed, servos' torque off) and ends with one line and 128 + the signal's number. Light on
purpose (the standard library only): installed before anything else of ujtool is loaded,
so a signal while the modules load is one line too."""

from __future__ import annotations

import signal
import sys
from typing import Any


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the process is, like Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
        self.signal_name = signal.Signals(signum).name


def _raise_interrupted(signum: int, frame: Any) -> None:
    raise Interrupted(signum)


def install_signal_handlers() -> None:
    """SIGTERM and SIGHUP end a command like Ctrl-C (see ``Interrupted``)."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _raise_interrupted)


def exit_code(exc: KeyboardInterrupt) -> int:
    """128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def signal_name(exc: KeyboardInterrupt) -> str:
    return exc.signal_name if isinstance(exc, Interrupted) else "Ctrl-C"


def exit_interrupted(exc: KeyboardInterrupt, done: str = "nothing was written") -> None:
    """End the process on a signal that came outside a command (while the modules load):
    one line on stderr, the signal's exit code."""
    sys.stderr.write(f"error: interrupted ({signal_name(exc)}); {done}\n")
    sys.stderr.flush()
    sys.exit(exit_code(exc))
