"""`ujtool actuate` as a real process, stopped by signals: SIGTERM and SIGHUP end a run
exactly as Ctrl-C does, in every phase, and Ctrl-C pressed again and again changes nothing.

Each test starts the CLI against the emulator (which runs in this process), waits until the
run is under way (rows in its actuation.csv, or the emulator seeing the phase's bus
traffic), sends the signal and checks what a user sees: every servo's torque in the
emulator, the exit code, the one line on stderr, the log and meta.yaml on disk.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.support.actuate import (
    PROTOTYPE,
    RATE,
    error_lines,
    logged_rows,
    robot_file,
    sequence_file,
    start_ujtool,
    wait_until,
)
from tests.support.emulator import Emulator
from ujtool.actuate.units import mm_to_ticks
from ujtool.io.dataset import read_actuation

NAMES = ("p0", "h1", "h2")
pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")


@pytest.fixture
def emu():
    with Emulator([1, 2, 3], taut_at=0.0, stiffness=0.5) as bus:
        yield bus


def _long_sequence(folder: Path) -> Path:
    """3 s at 200 Hz: far longer than any test waits before its signal."""
    return sequence_file(folder, [(0, 0, 0, 0), (1.5, 2.0, 1.0, -0.5), (3.0, 0, 0, 0)])


def _finish(proc) -> tuple[int, str, str]:  # noqa: ANN001
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out, err


def _assert_stopped(emu: Emulator, code: int, err: str, label: str, where: str) -> str:
    """Exit 3, one line on stderr that says why and that torque is off, and every servo's
    torque off with a torque-off as the last torque write each servo received."""
    assert code == 3, err
    lines = error_lines(err)
    assert len(lines) == 1, err
    line = lines[0]
    assert f"interrupted ({label}) ({where}" in line and "torque is off on every servo" in line
    assert "Traceback" not in err
    assert all(not s.torque for s in emu.servos.values())
    last = {i: v for i, v in emu.torque_log}
    assert last == {1: 0, 2: 0, 3: 0}
    return line


def _assert_log(log: Path, label: str, line: str, at_least: int) -> np.ndarray:
    table = read_actuation(log / "actuation.csv", NAMES)
    rows = len(table.samples)
    assert at_least <= rows
    assert list(table.samples) == list(range(rows))  # every logged cycle kept, in order
    assert f"log kept up to sample {rows - 1}" in line
    notes = yaml.safe_load((log / "meta.yaml").read_text())["notes"]
    assert f"outcome: interrupted ({label}) (at cycle" in notes
    return table.displacement


def _signal_once_running(proc, log: Path, sig: int, rows: int = 10) -> None:  # noqa: ANN001
    wait_until(lambda: logged_rows(log / "actuation.csv") >= rows, proc, f"{rows} logged rows")
    os.kill(proc.pid, sig)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_stop_a_sequence_like_ctrl_c(emu, tmp_path, sig) -> None:
    robot, log = robot_file(tmp_path, emu.port), tmp_path / "log"
    proc = start_ujtool("actuate", robot, _long_sequence(tmp_path), "--rate", RATE, "--log", log,
                        cwd=tmp_path)
    _signal_once_running(proc, log, sig)
    code, _, err = _finish(proc)
    label = signal.Signals(sig).name
    line = _assert_stopped(emu, code, err, label, "at cycle")
    assert len(_assert_log(log, label, line, 10)) < 601


def test_sigterm_stops_a_gait(emu, tmp_path) -> None:
    robot, log = robot_file(tmp_path, emu.port), tmp_path / "log"
    proc = start_ujtool("actuate", robot, "--gait", "helical-roll", "--amplitude", "1",
                        "--frequency", "1", "--cycles", "3", "--rate", RATE, "--log", log,
                        cwd=tmp_path)
    _signal_once_running(proc, log, signal.SIGTERM)
    code, _, err = _finish(proc)
    line = _assert_stopped(emu, code, err, "SIGTERM", "at cycle")
    assert len(_assert_log(log, "SIGTERM", line, 10)) < 801


def test_sigterm_during_the_approach_to_the_first_target(emu, tmp_path) -> None:
    emu.servos[1].position = float(mm_to_ticks(-10.0, 5.0, 1, 0))  # 2 s of approach at 5 mm/s
    robot, log = robot_file(tmp_path, emu.port), tmp_path / "log"
    proc = start_ujtool("actuate", robot, _long_sequence(tmp_path), "--rate", RATE, "--log", log,
                        cwd=tmp_path)
    _signal_once_running(proc, log, signal.SIGTERM)
    code, _, err = _finish(proc)
    line = _assert_stopped(emu, code, err, "SIGTERM", "at cycle")
    commanded = _assert_log(log, "SIGTERM", line, 10)
    assert commanded[:, 0].max() < -5.0  # every logged cycle was on the way from -10 mm


def test_ctrl_c_again_and_again_still_ends_with_the_message(emu, tmp_path) -> None:
    """One Ctrl-C starts the stop; each torque-off the servos receive brings another, and
    two more follow: the stop completes all the same."""
    robot, log = robot_file(tmp_path, emu.port), tmp_path / "log"
    proc = start_ujtool("actuate", robot, _long_sequence(tmp_path), "--rate", RATE, "--log", log,
                        cwd=tmp_path)
    armed: list[bool] = []

    def again(_id: int, value: int) -> None:
        if armed and value == 0:
            os.kill(proc.pid, signal.SIGINT)

    emu.at_torque_write(again)
    wait_until(lambda: logged_rows(log / "actuation.csv") >= 10, proc, "10 logged rows")
    armed.append(True)
    for _ in range(3):
        os.kill(proc.pid, signal.SIGINT)  # the process is not reaped yet: never an error
        time.sleep(0.015)
    code, _, err = _finish(proc)
    line = _assert_stopped(emu, code, err, "Ctrl-C", "at cycle")
    _assert_log(log, "Ctrl-C", line, 10)
    assert "Aborted" not in err


def test_sigterm_while_recording_zeros(emu, tmp_path) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(PROTOTYPE.read_text().replace("/dev/ttyUSB0", emu.port))
    before = robot.read_text()
    emu.servos[1].position = 1234.0
    proc = start_ujtool("actuate", robot, "--zero", cwd=tmp_path)
    # the emulator signals just before it answers the one sync read of --zero
    emu.at_sync_read(1, lambda: os.kill(proc.pid, signal.SIGTERM))
    code, out, err = _finish(proc)
    _assert_stopped(emu, code, err, "SIGTERM", "while recording zeros")
    assert robot.read_text() == before  # no zero stored
    assert "zero recorded" not in out


def test_sigterm_while_taking_up_slack(tmp_path) -> None:
    with Emulator([1, 2, 3], taut_at=300.0, stiffness=0.5, idle_current=12.0) as emu:
        robot = robot_file(tmp_path, emu.port, zero_file="zeros.yaml")
        proc = start_ujtool("actuate", robot, "--zero", "--take-up-slack", "40", cwd=tmp_path)
        # sync read 1 reads where the servos are; from 2 on they reel in with torque on
        emu.at_sync_read(5, lambda: os.kill(proc.pid, signal.SIGTERM))
        code, _, err = _finish(proc)
        assert (1, 1) in emu.torque_log  # torque was on when the signal came
        _assert_stopped(emu, code, err, "SIGTERM", "while recording zeros")
        assert not (tmp_path / "zeros.yaml").exists()
