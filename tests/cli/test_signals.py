"""ujtool.cli.signals: a stop signal is never lost, wherever it lands."""

from __future__ import annotations

import signal
import time
from types import SimpleNamespace

import pytest

from ujtool.cli.signals import Interrupted, _raise_interrupted


def test_a_signal_inside_the_import_machinery_comes_back_once_out_of_it():
    """Raised inside importlib's own frames (its module locks' weak-reference callbacks),
    the exception would be printed as "Exception ignored" and the command would go on: the
    handler puts the signal back instead, and it ends the program in the next line of
    ordinary code."""
    frozen = SimpleNamespace(f_code=SimpleNamespace(co_filename="<frozen importlib._bootstrap>"))
    ordinary = SimpleNamespace(f_code=SimpleNamespace(co_filename=__file__))
    before = signal.signal(signal.SIGTERM, _raise_interrupted)
    try:
        with pytest.raises(Interrupted) as info:
            _raise_interrupted(signal.SIGTERM, frozen)   # not raised here: deferred ...
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:          # ... to the next line out of it
                pass
        assert info.value.signum == signal.SIGTERM
        with pytest.raises(Interrupted):
            _raise_interrupted(signal.SIGTERM, ordinary)  # elsewhere: at once
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_signal_inside_compiled_code_ends_the_command_like_any_other(capsys):
    """A signal that lands inside a numba-compiled function comes back as a SystemError
    ("returned a result with an exception set") caused by the KeyboardInterrupt: the command
    still ends with one line and 128 + the signal, never a traceback; any other SystemError
    is not taken for a signal."""
    import typer

    from ujtool.cli._app import handles_errors
    from ujtool.cli.signals import interrupt_of

    def compiled(stop: BaseException):
        def run():
            try:
                raise stop
            except BaseException as exc:
                raise SystemError("CPUDispatcher(<function f>) returned a result with an "
                                  "exception set") from exc
        return run

    assert interrupt_of(SystemError("unrelated")) is None
    for stop, code, name in ((KeyboardInterrupt(), 130, "Ctrl-C"),
                             (Interrupted(signal.SIGTERM), 143, "SIGTERM")):
        assert interrupt_of(_caught(compiled(stop))) is stop
        with pytest.raises(typer.Exit) as info:
            handles_errors(compiled(stop))()
        assert info.value.exit_code == code
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: interrupted ({name})"), err
    with pytest.raises(SystemError):
        handles_errors(compiled(ValueError("no signal")))()


def _caught(fn) -> BaseException:
    try:
        fn()
    except BaseException as exc:
        return exc
    raise AssertionError("expected an exception")
