"""The package's exception hierarchy; the CLI maps each to a one-line message and exit code."""

from __future__ import annotations

import reprlib
from collections.abc import Callable

#: At most this many characters of a user's value appear in any error message.
MAX_SHOWN = 200


#: Marks a library argument named inside a message (``argument``); user text never holds
#: it (``shorten`` escapes control characters).
_ARGUMENT = "\x1f"


def shorten(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` on one line (line breaks and other control characters escaped), cut to
    ``limit`` characters with an ellipsis: for echoing user input in an error message."""
    if len(text) > 4 * limit:  # escaping cannot shrink the text: cut before, not after
        text = text[: 4 * limit]
    flat = "".join(c if c.isprintable() or c == _ARGUMENT else repr(c)[1:-1] for c in text)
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




def argument(name: str, of: str | None = None) -> str:
    """A library argument (``rate_hz``, of the function ``of``: ``read_fbgs``) named inside
    an error or warning message: the library shows it as its name, the CLI as the option
    that sets it (``--fbgs-rate``), so the core speaks its own language and each audience
    reads its own name. ``of`` tells apart arguments of one name in different functions."""
    return f"{_ARGUMENT}{name if of is None else of + '.' + name}{_ARGUMENT}"


def render_arguments(text: str, flag: Callable[[str], str] | None = None) -> str:
    """``text`` with every ``argument`` reference shown as ``flag(reference)`` (default:
    the argument's own name); a reference is ``name`` or ``function.name``."""
    parts = text.split(_ARGUMENT)
    return "".join(((flag(p) if flag is not None else p.rsplit(".", 1)[-1]) if i % 2 else p)
                   for i, p in enumerate(parts))


class UjtoolError(Exception):
    """Base of every error a user can cause; the CLI prints it on one line and exits 2."""

    exit_code = 2

    def __str__(self) -> str:
        return render_arguments(super().__str__())

    def render(self, flag: Callable[[str], str]) -> str:
        """The message with every library argument named as ``flag(name)``."""
        return render_arguments(super().__str__(), flag)


class UjtoolWarning(UserWarning):
    """Base of ujtool's warnings: what the data cannot support, shown on one line; library
    arguments in them are rendered like errors' (``argument``)."""

    def __str__(self) -> str:
        return render_arguments(super().__str__())

    def render(self, flag: Callable[[str], str]) -> str:
        return render_arguments(super().__str__(), flag)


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
        super().__init__(self._text(lambda name: name))

    def _text(self, flag: Callable[[str], str]) -> str:
        return (f"{flag(self.argument)}{'' if self.item is None else ' ' + self.item}: "
                f"{render_arguments(self.message, flag)}")

    def render(self, flag: Callable[[str], str]) -> str:
        """The message with the argument (and any other named in it) called ``flag(name)``."""
        return self._text(flag)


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


#: Largest random seed taken (numpy's generators take any non-negative integer; a seed
#: is a name for a sample, not a quantity, and a bound keeps it one on every platform).
MAX_SEED = 2**63 - 1


def check_seed(seed: object, argument: str = "seed") -> int:
    """A random seed as given: a whole number 0..MAX_SEED, else an ``ArgumentError``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ArgumentError(argument, f"expected a whole number 0..{MAX_SEED}, got "
                            f"{show(seed)}")
    return seed


def stop_behind(exc: BaseException, kinds: tuple[type[BaseException], ...] = (KeyboardInterrupt,)
                ) -> BaseException | None:
    """The stop signal behind ``exc`` (an instance of ``kinds`` in its chain of causes), or
    None. A signal that lands inside compiled code (numba's dispatcher, a C extension) comes
    back as a ``SystemError`` "returned a result with an exception set" with the
    KeyboardInterrupt as its cause: an ``Exception``, which a handler meant for a failure
    would otherwise take for one."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, kinds):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None
