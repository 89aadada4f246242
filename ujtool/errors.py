"""The package's exception hierarchy; the CLI maps each to a one-line message and exit code."""

from __future__ import annotations


class UjtoolError(Exception):
    """Base of every error a user can cause; the CLI prints it on one line and exits 2."""

    exit_code = 2


class DescriptionError(UjtoolError):
    """A robot description is malformed: names the file, the dotted key path and what is valid."""

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source, self.key, self.message = source, key, message
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


class InputError(UjtoolError):
    """Bad command-line or data input (tendon names, CSV columns, values)."""


class InfeasibleError(UjtoolError):
    """A request the robot cannot realize (for example a displacement beyond the joint limits)."""


class ConvergenceError(UjtoolError):
    """A solver that did not reach its tolerance: the result shown is not an equilibrium."""


class HardwareError(UjtoolError):
    """A fault on the servo bus; the message names the servo and what happened."""

    exit_code = 3


class OutputError(UjtoolError):
    """An output that cannot be written where asked (an input's path, a file where a folder
    is needed, a read-only place, a full disk); nothing is left half-written."""


def clip(value: object, limit: int = 200) -> str:
    """``value`` as text of at most ``limit`` characters (an ellipsis marks the cut), for
    messages that echo what a user gave: a message never carries a whole huge value."""
    text = str(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"
