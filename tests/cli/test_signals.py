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


def test_a_signal_raised_where_python_cannot_raise_it_comes_back_without_a_traceback(capsys):
    """In a ctypes callback (numba writing its cache after a first compilation) a signal's
    exception cannot be raised: Python would print "Exception ignored ..." and a traceback,
    and go on. The hook puts the signal back instead; it ends the program in the next line
    of ordinary code, and nothing is printed. Any other unraisable exception is left to
    Python's own hook."""
    from ujtool.cli import signals

    before = signal.signal(signal.SIGTERM, _raise_interrupted)
    signals.PENDING[:] = [signal.SIGTERM]
    lost = SimpleNamespace(exc_type=Interrupted, exc_value=Interrupted(signal.SIGTERM),
                           exc_traceback=None, err_msg="Exception ignored on calling ctypes "
                           "callback function", object=None)
    try:
        with pytest.raises(Interrupted) as info:
            signals._unraisable(lost)                   # not raised here: put back ...
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:          # ... to the next line of code
                pass
        assert info.value.signum == signal.SIGTERM
    finally:
        signal.signal(signal.SIGTERM, before)
        signals.PENDING.clear()
    assert capsys.readouterr().err == ""
    seen = []
    previous, signals._PREVIOUS_UNRAISABLE = signals._PREVIOUS_UNRAISABLE, seen.append
    try:
        other = SimpleNamespace(exc_value=ValueError("not a signal"))
        signals._unraisable(other)
        assert seen == [other]
    finally:
        signals._PREVIOUS_UNRAISABLE = previous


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


def test_a_stop_signal_a_library_dropped_is_raised_at_the_next_progress_report():
    """A signal inside compiled code comes back as an ``Exception``; a library that takes any
    ``Exception`` for its own failure drops it and goes on. The command's next progress
    report raises it again, so the command still ends; a new command starts with none."""
    from ujtool.cli._app import Status, handles_errors
    from ujtool.cli.signals import PENDING

    try:
        try:  # what a library's "except Exception" does with the SystemError it came as
            try:
                _raise_interrupted(signal.SIGTERM, None)
            except Interrupted as exc:
                raise SystemError("returned a result with an exception set") from exc
        except Exception:  # noqa: BLE001 - the library's handler
            pass
        status = Status("sampling")
        with pytest.raises(Interrupted) as info:
            status.update("sampling: 20000 of 2e+06 shapes")
        assert info.value.signum == signal.SIGTERM

        @handles_errors
        def command() -> str:
            Status("next").update("a new command's progress")
            return "ran"

        assert command() == "ran"   # the old signal is not the new command's
    finally:
        PENDING.clear()
