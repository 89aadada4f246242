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
