"""The package's exception hierarchy; the CLI maps each to a one-line message and exit code."""

from __future__ import annotations

import reprlib

#: At most this many characters of a user's value appear in any error message.
MAX_SHOWN = 200


def shorten(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` on one line (line breaks and other control characters escaped), cut to
    ``limit`` characters with an ellipsis: for echoing user input in an error message."""
    if len(text) > 4 * limit:  # escaping cannot shrink the text: cut before, not after
        text = text[: 4 * limit]
    flat = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return flat if len(flat) <= limit else flat[: limit - 1] + "\u2026"


def show(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` for an error message, cut to ``limit`` characters with an ellipsis;
    a 1 MB string or a list of a million items costs no more than a short one."""
    try:
        text = _REPR.repr(value)
    except ValueError:  # an integer of more than 4300 digits
        text = f"<{type(value).__name__} too long to show>"
    return shorten(text, limit)


_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = 4 * MAX_SHOWN
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = MAX_SHOWN // 2
_REPR.maxlevel = 4


class UjtoolError(Exception):
    """Base of every error a user can cause; the CLI prints it on one line and exits 2."""

    exit_code = 2


class DescriptionError(UjtoolError):
    """A robot description is malformed: names the file, the dotted key path and what is valid."""

    def __init__(self, source: str, key: str, message: str, *, line: int | None = None) -> None:
        key, message = shorten(key), shorten(message, 10 * MAX_SHOWN)
        self.source, self.key, self.message, self.line = source, key, message, line
        where = f"{source}: {key}" if key else source
        at = f" (line {line})" if line is not None else ""
        super().__init__(f"{where}: {message}{at}")


class YamlError(DescriptionError):
    """A YAML file that cannot be read safely: too large, not UTF-8, not valid YAML,
    duplicate keys, anchors or aliases, nested too deeply (``ujtool.io.yamlio``)."""


class InputError(UjtoolError):
    """Bad command-line or data input (tendon names, CSV columns, values)."""


class ArgumentError(InputError):
    """A bad argument of a library function, named as the function names it (``loss``,
    ``test_fraction``; ``item`` an entry of it, such as an effect's name). The CLI shows
    the option's flag instead (``--loss``), so each audience reads its own name."""

    def __init__(self, argument: str, message: str, item: str | None = None) -> None:
        self.argument, self.message, self.item = argument, message, item
        super().__init__(self.render(argument))

    def render(self, name: str) -> str:
        """The message with the argument called ``name``."""
        return f"{name}{'' if self.item is None else ' ' + self.item}: {self.message}"


class InfeasibleError(UjtoolError):
    """A request the robot cannot realize (for example a displacement beyond the joint limits)."""


class InfeasibleArgumentError(ArgumentError, InfeasibleError):
    """An argument the robot cannot realize (a helix pitch beyond its reach)."""


class ConvergenceError(UjtoolError):
    """A solver that did not reach its tolerance: the result shown is not an equilibrium."""


class HardwareError(UjtoolError):
    """A fault on the servo bus; the message names the servo and what happened."""

    exit_code = 3


class OutputError(UjtoolError):
    """An output that cannot be written where asked (an input's path, a file where a folder
    is needed, a read-only place, a full disk); nothing is left half-written."""

