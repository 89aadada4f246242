"""`ujtool actuate` against the Protocol 2.0 emulator: the real dynamixel-sdk on a pty.

Runs are short (about a second at 200 Hz); every wait is bounded by the SDK's packet
timeout and the plan's length.
"""

from __future__ import annotations

import _thread
import errno
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml

import ujtool
from tests.support.actuate import (
    PROTOTYPE,
    RATE,
    error_lines,
    robot_file,
    sequence_file,
    ujtool_streams,
)
from tests.support.actuate import ujtool as run_cli
from tests.support.emulator import SYNC_WRITE, WRITE, Emulator
from ujtool.actuate import check_plan, execute, gait_plan
from ujtool.actuate.units import mm_to_ticks, ticks_to_mm
from ujtool.errors import HardwareError
from ujtool.io.dataset import read_actuation

NAMES = ("p0", "h1", "h2")
FINAL = (2.0, 1.0, -0.5)


@pytest.fixture
def emu():
    with Emulator([1, 2, 3], taut_at=0.0, stiffness=0.5) as bus:
        yield bus


@pytest.fixture
def seq(tmp_path: Path) -> Path:
    return sequence_file(tmp_path, [(0, 0, 0, 0), (0.4, *FINAL), (0.6, *FINAL)])


def _torque_off_everywhere(emu: Emulator) -> bool:
    return all(not s.torque for s in emu.servos.values())


def test_sequence_reaches_the_commanded_ticks_and_the_log_matches(emu, seq, tmp_path) -> None:
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 0, out
    assert "done: 121 cycles" in out and "torque off" in out
    for i, d in zip((1, 2, 3), FINAL, strict=True):
        assert emu.servos[i].get("goal_position") == mm_to_ticks(d, 5.0, 1, 0) & 0xFFFFFFFF
        assert round(emu.servos[i].position) == mm_to_ticks(d, 5.0, 1, 0)
    assert _torque_off_everywhere(emu)
    table = read_actuation(log / "actuation.csv", ujtool.load(robot).tendon_names)
    assert len(table.samples) == 121 and list(table.samples) == list(range(121))
    np.testing.assert_allclose(table.displacement[-1], FINAL)
    # sample 60 is at t = 0.3 s, three quarters up the ramp to FINAL at 0.4 s
    np.testing.assert_allclose(table.displacement[60], np.array(FINAL) * 0.75, atol=1e-9)
    # the servo follows: measured position within a tick of the command at the end
    measured = table.extras[[f"{n}.position" for n in NAMES]].to_numpy()
    np.testing.assert_allclose(measured[-1], FINAL, atol=2 * math.pi * 5 / 4096)
    # current grows with tendon load: p0 (pulled 2 mm) loads more than h2 (paid out)
    currents = table.extras[[f"{n}.current" for n in NAMES]].to_numpy()
    assert currents[-1, 0] > currents[-1, 1] > currents[-1, 2] == pytest.approx(12)
    meta = yaml.safe_load((log / "meta.yaml").read_text())
    assert meta["robot"] == str(robot) and "outcome: completed" in meta["notes"]
    assert emu.instructions(SYNC_WRITE) >= 121


def test_every_cycle_has_its_utc_wallclock_and_meta_the_start(emu, seq, tmp_path) -> None:
    """The log's wallclock is the host's UTC time of each read: increasing, on the run's
    clock (start_utc + time, within a cycle's jitter) and during the test."""
    import time as _time

    from ujtool.io.dataset import parse_utc

    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    before = _time.time()
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--log", log)
    after = _time.time()
    assert code == 0, out
    table = read_actuation(log / "actuation.csv", NAMES)
    wall = table.extras["wallclock"].to_numpy()
    assert np.all(np.diff(wall) > 0) and before <= wall[0] and wall[-1] <= after
    start = parse_utc(yaml.safe_load((log / "meta.yaml").read_text())["start_utc"])
    assert start is not None and before <= start <= wall[0]
    np.testing.assert_allclose(wall - start, table.time, atol=0.02)
    assert "." in (log / "actuation.csv").read_text().splitlines()[1].split(",")[2]


@pytest.mark.slow
def test_a_preset_with_holds_holds_every_pose_and_runs(emu, tmp_path) -> None:
    """--trajectory PRESET --hold S: each of the preset's poses held S seconds, moves at
    actuators.approach_speed, equal neighbours one hold; the servos get there."""
    from ujtool.actuate.plan import hold_plan
    from ujtool.actuate.trajectories import trajectory_preset

    robot = ujtool.load(robot_file(tmp_path, emu.port))
    plan = hold_plan(robot, "single", peak_mm=1.0, hold_s=0.3, rate_hz=200, steps=3)
    poses = trajectory_preset("single", list(NAMES), 1.0, 3)
    poses = poses[np.r_[True, np.any(np.diff(poses, axis=0) != 0, axis=1)]]
    change = np.r_[True, np.any(np.diff(plan.displacement, axis=0) != 0, axis=1)]
    runs = np.split(np.arange(len(plan.time)), np.flatnonzero(change))
    held = [r for r in runs if len(r) > 1]
    assert len(held) == len(poses)
    for r, pose in zip(held, poses, strict=True):
        np.testing.assert_allclose(plan.displacement[r[0]], pose)
        assert plan.time[r[-1]] - plan.time[r[0]] == pytest.approx(0.3, abs=1 / 200 + 1e-9)
    speed = np.abs(np.diff(plan.displacement, axis=0)).max(axis=1) / np.diff(plan.time)
    assert speed.max() <= robot.actuators.approach_speed * 1.0001
    log = tmp_path / "log"
    code, out = run_cli("actuate", robot_file(tmp_path, emu.port), "--trajectory", "single",
                        "--peak", "1", "--hold", "0.3", "--steps", "3", "--rate", RATE,
                        "--log", log)
    assert code == 0, out
    assert f"preset single, peak 1 mm, {len(poses)} poses held 0.3 s" in out
    assert _torque_off_everywhere(emu)


@pytest.mark.parametrize("args, message", [
    (["--hold", "0"], "--hold: expected a hold of 0 to 600 s"),
    (["--peak", "0"], "--peak: expected a non-zero pull"),
    (["--steps", "1"], "--steps: expected 2 to 1000 poses"),
])
def test_bad_hold_plans_are_one_line(tmp_path, args, message) -> None:
    code, out, err = ujtool_streams("actuate", robot_file(tmp_path), "--trajectory", "mixed",
                                    *args, "--dry-run")
    assert code == 2 and out == ""
    (line,) = error_lines(err)
    assert message in line


def test_gait_run_moves_the_tendons_a_third_of_a_period_apart(emu, tmp_path) -> None:
    """The servos' measured positions of a helical-roll run, compared sample by sample (so
    a loaded machine's late cycles do not matter): three tendons a third of a period
    apart with one amplitude make a rotating vector of constant length, sum_i d_i
    exp(2 pi j i / 3) = 3 A / 2 exp(j theta), whose angle turns once per period."""
    robot = ujtool.load(robot_file(tmp_path, emu.port))
    f, amplitude = 2.0, 1.5
    plan = gait_plan(robot, "helical-roll", frequency_hz=f, amplitude_mm=amplitude, cycles=1,
                     rate_hz=200)
    check_plan(robot, plan, dict.fromkeys(NAMES, 0))
    result = execute(robot, plan, dict.fromkeys(NAMES, 0), robot_path="robot.yaml",
                     log_dir=tmp_path / "gait")
    assert result.rate_hz > 100  # 200 Hz asked; bounded below so a loaded machine passes
    table = read_actuation(tmp_path / "gait" / "actuation.csv", robot.tendon_names)
    commanded = table.displacement
    measured = table.extras[[f"{n}.position" for n in NAMES]].to_numpy()
    # the steady part: the planned amplitude full (the ramps in and out left aside)
    steady = np.hypot(*(commanded @ np.array([np.cos(2 * np.pi * np.arange(3) / 3),
                                              np.sin(2 * np.pi * np.arange(3) / 3)]).T).T
                      ) > 0.99 * 1.5 * amplitude
    assert steady.sum() > 50
    turn = measured[steady] @ np.exp(2j * np.pi * np.arange(3) / 3)
    length = np.abs(turn)
    assert length.mean() == pytest.approx(1.5 * amplitude, rel=0.05)
    assert length.std() < 0.05 * length.mean()   # a phase off by 0.1 rad: 0.1 of it
    # the angle advances (tendon 1 follows tendon 0): once per period, forward
    advance = np.unwrap(np.angle(turn))
    assert np.all(np.diff(advance) > -0.05) and advance[-1] - advance[0] > np.pi


def _faulty_run(emu: Emulator, seq: Path, tmp_path: Path) -> tuple[int, str, Path]:
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--log", log)
    return code, " ".join(out.split()), log


def _kept_log(log: Path, at_least: int) -> int:
    table = read_actuation(log / "actuation.csv", ujtool.load(PROTOTYPE).tendon_names)
    assert at_least <= len(table.samples) < 121
    assert list(table.samples) == list(range(len(table.samples)))  # every good cycle, in order
    return len(table.samples)


def test_hardware_error_bit_stops_with_torque_off_and_a_kept_log(emu, seq, tmp_path) -> None:
    emu.at_sync_read(40, lambda: emu.servos[2].hardware_fault(0x20))
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 3
    assert "servo 2 (h1): overload error (Hardware Error Status)" in out
    assert "torque is off on every servo" in out
    assert _torque_off_everywhere(emu)
    rows = _kept_log(log, 20)
    assert f"log kept up to sample {rows - 1}" in out
    assert "overload error" in yaml.safe_load((log / "meta.yaml").read_text())["notes"]


def test_current_over_the_limit_stops(emu, seq, tmp_path) -> None:
    def overload() -> None:
        emu.servos[3].forced_current = 650.0

    emu.at_sync_read(40, overload)
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 3
    assert "servo 3 (h2): present current 650 mA over its current_limit 600 mA" in out
    assert _torque_off_everywhere(emu)
    _kept_log(log, 20)


def test_negative_current_over_the_limit_is_read_signed(emu, seq, tmp_path) -> None:
    emu.at_sync_read(40, lambda: setattr(emu.servos[1], "forced_current", -620.0))
    code, out, _ = _faulty_run(emu, seq, tmp_path)
    assert code == 3 and "servo 1 (p0): present current -620 mA" in out


def test_a_servo_that_stops_answering_is_named_after_bounded_retries(emu, seq, tmp_path) -> None:
    emu.at_sync_read(40, lambda: setattr(emu.servos[2], "silent", True))
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 3
    assert "servo 2 (h1): no answer to the sync read" in out and "after 3 tries" in out
    # the silent servo cannot confirm; the message says so, the others are off
    assert "could not confirm torque off on servo 2 (h1)" in out
    assert not emu.servos[1].torque and not emu.servos[3].torque
    _kept_log(log, 20)


def test_one_lost_status_packet_is_retried_and_the_run_completes(emu, seq, tmp_path) -> None:
    emu.at_sync_read(40, lambda: setattr(emu.servos[2], "silent", True))
    emu.at_sync_read(41, lambda: setattr(emu.servos[2], "silent", False))
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 0, out
    assert len(read_actuation(log / "actuation.csv", NAMES).samples) == 121


def test_ctrl_c_stops_with_torque_off_and_a_kept_log(emu, seq, tmp_path) -> None:
    emu.at_sync_read(40, _thread.interrupt_main)
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 3
    assert "interrupted (Ctrl-C)" in out and "torque is off on every servo" in out
    assert _torque_off_everywhere(emu)
    _kept_log(log, 20)


def test_an_exception_stops_with_torque_off_and_a_kept_log(emu, tmp_path) -> None:
    robot = ujtool.load(robot_file(tmp_path, emu.port))
    plan = gait_plan(robot, "helical-roll", frequency_hz=2.0, amplitude_mm=1.0, cycles=1,
                     rate_hz=200)

    def broken_display(k: int, *_: object) -> None:
        if k >= 50:
            raise RuntimeError("display went away")

    with pytest.raises(HardwareError, match=r"unexpected RuntimeError: display went away"):
        execute(robot, plan, dict.fromkeys(NAMES, 0), robot_path="robot.yaml",
                log_dir=tmp_path / "log", progress=broken_display)
    assert _torque_off_everywhere(emu)
    assert 50 <= len(read_actuation(tmp_path / "log" / "actuation.csv", NAMES).samples) < 201
    assert "Traceback" in (tmp_path / "log" / "meta.yaml").read_text()  # for the developer


def test_a_stop_landing_inside_compiled_code_is_still_an_interruption(emu, tmp_path) -> None:
    """A stop signal inside compiled code (numba's dispatcher) comes back as a SystemError
    it caused: the run ends as interrupted, torque off, the log kept, not as a fault."""
    from ujtool.actuate.stopping import StopRequested

    robot = ujtool.load(robot_file(tmp_path, emu.port))
    plan = gait_plan(robot, "helical-roll", frequency_hz=2.0, amplitude_mm=1.0, cycles=1,
                     rate_hz=200)

    def compiled(k: int, *_: object) -> None:
        if k >= 50:
            try:
                raise StopRequested(signal.SIGTERM)
            except StopRequested as exc:
                raise SystemError("returned a result with an exception set") from exc

    with pytest.raises(HardwareError, match=r"^interrupted \(SIGTERM\)") as caught:
        execute(robot, plan, dict.fromkeys(NAMES, 0), robot_path="robot.yaml",
                log_dir=tmp_path / "log", progress=compiled)
    assert "torque is off on every servo" in str(caught.value)
    assert _torque_off_everywhere(emu)
    assert 50 <= len(read_actuation(tmp_path / "log" / "actuation.csv", NAMES).samples) < 201


def test_a_servo_missing_at_start_stops_before_anything_moves(seq, tmp_path) -> None:
    with Emulator([1, 2]) as emu:
        code, out, log = _faulty_run(emu, seq, tmp_path)
        assert code == 3
        assert "servo 3 (h2) does not answer on" in out and "before anything moved" in out
        assert all(value == 0 for _, value in emu.torque_log)  # torque never went on
        assert emu.instructions(SYNC_WRITE) == 0
    assert not log.exists()  # the run never started: no log folder


def test_limit_violation_sends_nothing(emu, tmp_path) -> None:
    robot = robot_file(tmp_path, emu.port)
    seq = sequence_file(tmp_path, [(0, 0, 0, 0), (1, 25, 0, 0)])
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--log", tmp_path / "log")
    assert code == 2 and "max_displacement allows ±20 mm. Nothing was sent." in out
    assert emu.bytes_received == 0
    assert not (tmp_path / "log").exists()


def test_dry_run_opens_no_port(emu, seq, tmp_path, monkeypatch) -> None:
    import dynamixel_sdk

    def forbidden(*_: object) -> None:
        raise AssertionError("dry run opened a port")

    monkeypatch.setattr(dynamixel_sdk.PortHandler, "openPort", forbidden)
    robot = robot_file(tmp_path, emu.port)
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--dry-run")
    assert code == 0, out
    assert "121 cycles at 200 Hz" in out
    assert emu.bytes_received == 0


def test_start_away_from_the_first_target_approaches_it_first(emu, seq, tmp_path) -> None:
    start = mm_to_ticks(1.0, 5.0, 1, 0)  # p0 sits 1 mm in
    emu.servos[1].position = float(start)
    code, out, log = _faulty_run(emu, seq, tmp_path)
    assert code == 0, out
    table = read_actuation(log / "actuation.csv", NAMES)
    assert table.displacement[0, 0] == pytest.approx(ticks_to_mm(start, 5.0, 1, 0), abs=1e-4)
    assert len(table.samples) == 121 + 40  # 1 mm at 5 mm/s and 200 Hz
    assert np.abs(np.diff(table.displacement[:, 0])).max() <= 5.0 / 200 + 1e-9


# -- zero ------------------------------------------------------------------------------------

def test_zero_is_written_into_the_description_keeping_its_comments(emu, tmp_path) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(PROTOTYPE.read_text().replace("/dev/ttyUSB0", emu.port))
    for i, ticks in ((1, 1234), (2, -5000), (3, 77)):
        emu.servos[i].position = float(ticks)
    code, out = run_cli("actuate", robot, "--zero")
    assert code == 0, out
    assert "p0=1234, h1=-5000, h2=77" in out
    desc = ujtool.load(robot)
    assert [s.zero for s in desc.actuators.servos] == [1234, -5000, 77]
    assert "# Dynamixel XC330-T288-T, Protocol 2.0, one per tendon" in robot.read_text()
    assert _torque_off_everywhere(emu)
    # a second --zero replaces the values in place
    emu.servos[1].position = 10.0
    assert run_cli("actuate", robot, "--zero")[0] == 0
    assert ujtool.load(robot).actuators.servos[0].zero == 10
    assert robot.read_text().count("zero:") == 3


def test_zero_keeps_a_crlf_description_crlf(emu, tmp_path) -> None:
    """A description saved on Windows (CRLF) keeps its line endings through --zero."""
    robot = tmp_path / "robot.yaml"
    text = PROTOTYPE.read_text().replace("/dev/ttyUSB0", emu.port)
    robot.write_bytes(text.replace("\n", "\r\n").encode())
    emu.servos[1].position = 321.0
    code, out = run_cli("actuate", robot, "--zero")
    assert code == 0, out
    data = robot.read_bytes()
    assert data.count(b"\r\n") == data.count(b"\n")  # every line still ends in CRLF
    assert ujtool.load(robot).actuators.servos[0].zero == 321


def test_zero_on_a_full_disk_leaves_the_description_whole(emu, tmp_path, monkeypatch) -> None:
    """The disk is full when --zero writes the zeros back: the description is exactly as
    it was (it still loads), no temporary file is left, torque is off, one line says so."""
    robot = tmp_path / "robot.yaml"
    robot.write_text(PROTOTYPE.read_text().replace("/dev/ttyUSB0", emu.port))
    before = robot.read_bytes()
    real_write_bytes = Path.write_bytes

    def write_bytes(self: Path, data: bytes) -> int:
        if self.name.startswith(".robot.yaml."):
            real_write_bytes(self, data[: len(data) // 2])  # half of it, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write_bytes(self, data)

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    code, _, err = ujtool_streams("actuate", robot, "--zero")
    assert code != 0
    (line,) = error_lines(err)
    assert "no space left on device" in line and str(robot) in line
    assert robot.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.yaml"]
    assert _torque_off_everywhere(emu)


def test_zero_file_keeps_zeros_out_of_the_description(emu, tmp_path, seq) -> None:
    robot = robot_file(tmp_path, emu.port, zero_file="zeros.yaml")
    before = robot.read_text()
    emu.servos[2].position = emu.servos[2].taut_at = 4096.0
    assert run_cli("actuate", robot, "--zero")[0] == 0
    assert robot.read_text() == before
    assert yaml.safe_load((tmp_path / "zeros.yaml").read_text()) == {"p0": 0, "h1": 4096, "h2": 0}
    code, out = run_cli("actuate", robot, seq, "--rate", RATE, "--log", tmp_path / "log")
    assert code == 0, out
    assert round(emu.servos[2].position) == 4096 + mm_to_ticks(FINAL[1], 5.0, 1, 0)


def test_missing_zero_file_is_a_one_line_error(tmp_path, seq) -> None:
    robot = robot_file(tmp_path, zero_file="zeros.yaml")
    code, out = run_cli("actuate", robot, seq, "--dry-run")
    assert code == 2 and "actuators.zero_file" in out and "--zero" in out


def test_take_up_slack_zeros_where_the_tendon_becomes_taut(tmp_path) -> None:
    with Emulator([1, 2, 3], taut_at=300.0, stiffness=0.5, idle_current=12.0) as emu:
        robot = robot_file(tmp_path, emu.port, zero_file="zeros.yaml")
        code, out = run_cli("actuate", robot, "--zero", "--take-up-slack", "40")
        assert code == 0, out
        zeros = yaml.safe_load((tmp_path / "zeros.yaml").read_text())
        # stalls where the load current (12 + 0.5 mA/tick past taut) reaches 40 mA
        assert all(abs(z - 356) <= 3 for z in zeros.values()), zeros
        assert _torque_off_everywhere(emu)


def test_take_up_slack_without_a_tendon_is_a_fault(tmp_path) -> None:
    with Emulator([1, 2, 3], taut_at=1e9) as emu:  # nothing ever pulls back
        robot = robot_file(tmp_path, emu.port, zero_file="zeros.yaml",
                           servos=[{"tendon": n, "id": i + 1, "spool_radius": 5.0,
                                    "max_displacement": 1.0} for i, n in enumerate(NAMES)])
        code, out = run_cli("actuate", robot, "--zero", "--take-up-slack", "40")
        assert code == 3 and "is the tendon attached?" in out
        assert _torque_off_everywhere(emu)
        assert not (tmp_path / "zeros.yaml").exists()


# -- what a run checks at start, and where its log goes -------------------------------------

def test_a_servo_of_another_model_is_refused_and_nothing_is_written(seq, tmp_path) -> None:
    with Emulator([1, 2, 3], models={2: 1200}) as emu:
        robot = robot_file(tmp_path, emu.port)
        log = tmp_path / "log"
        code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
        assert code == 3
        (line,) = error_lines(err)
        assert "servo 2 (h1) is model number 1200, expected 1220 (XC330-T288-T" in line
        assert "nothing was written to any servo" in line
        assert emu.torque_log == [] and emu.instructions(WRITE) == 0  # torque never enabled
        assert emu.instructions(SYNC_WRITE) == 0
        assert all(not s.torque for s in emu.servos.values())
    assert not log.exists()


def test_a_port_that_does_not_open_leaves_no_log_folder(seq, tmp_path) -> None:
    robot = robot_file(tmp_path, str(tmp_path / "no-such-port"))
    log = tmp_path / "log"
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 3
    (line,) = error_lines(err)
    assert "cannot open servo port" in line and "no-such-port" in line
    assert "nothing was written to any servo" in line
    assert not log.exists()


def test_a_log_folder_that_is_not_empty_is_refused_unless_forced(emu, seq, tmp_path) -> None:
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    log.mkdir()
    (log / "notes.txt").write_text("yesterday's run\n")
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 2
    (line,) = error_lines(err)
    assert f"--log {log}: the folder is not empty" in line and "--force" in line
    assert emu.bytes_received == 0  # refused before the port was opened
    assert sorted(p.name for p in log.iterdir()) == ["notes.txt"]
    code, out, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log, "--force")
    assert code == 0, err
    assert sorted(p.name for p in log.iterdir()) == ["actuation.csv", "meta.yaml", "notes.txt"]
    assert len(read_actuation(log / "actuation.csv", NAMES).samples) == 121
    assert _torque_off_everywhere(emu)


def test_a_log_path_that_is_a_file_is_refused(emu, seq, tmp_path) -> None:
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log.csv"
    log.write_text("not a folder\n")
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log, "--force")
    assert code == 2
    (line,) = error_lines(err)
    assert f"--log {log}: is a file; expected a folder" in line
    assert emu.bytes_received == 0 and log.read_text() == "not a folder\n"


def test_a_log_folder_holding_the_sequence_is_refused_even_with_force(emu, tmp_path) -> None:
    robot = robot_file(tmp_path, emu.port)
    old = tmp_path / "old"
    old.mkdir()
    replay = sequence_file(old, [(0, 0, 0, 0), (0.4, *FINAL)], name="actuation.csv")
    before = replay.read_text()
    code, _, err = ujtool_streams("actuate", robot, replay, "--rate", RATE, "--log", old,
                                  "--force")
    assert code == 2 and "input of this command" in err
    assert replay.read_text() == before and emu.bytes_received == 0


def test_an_approach_too_slow_to_fit_is_refused_before_torque_goes_on(emu, seq, tmp_path) -> None:
    emu.servos[1].position = float(mm_to_ticks(1.0, 5.0, 1, 0))  # 1 mm from the first target
    robot = robot_file(tmp_path, emu.port, approach_speed=1e-9)
    log = tmp_path / "log"
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 2
    (line,) = error_lines(err)
    assert "actuators.approach_speed" in line and "at most 86400 s (24 h)" in line
    assert all(value == 0 for _, value in emu.torque_log) and emu.instructions(SYNC_WRITE) == 0
    assert not log.exists()


# -- a log that cannot be written ------------------------------------------------------------

def _fd_path(fd: int) -> str:
    try:
        return os.readlink(f"/proc/self/fd/{fd}")
    except OSError:
        return ""


needs_proc = pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")


@needs_proc
def test_a_full_disk_while_logging_stops_like_a_fault(emu, seq, tmp_path, monkeypatch) -> None:
    """The disk fills up at the 41st row of actuation.csv: the row is half written, then the
    next write fails with ENOSPC, as a real full disk does."""
    real_write, calls = os.write, []

    def write(fd: int, data: bytes) -> int:
        if _fd_path(fd).endswith("actuation.csv"):
            calls.append(len(data))
            if len(calls) == 42:  # header + 40 rows went through; this one only in part
                return real_write(fd, bytes(data)[:7])
            if len(calls) > 42:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", write)
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 3
    (line,) = error_lines(err)
    assert f"cannot write {log / 'actuation.csv'}: no space left on device" in line
    assert "log kept up to sample 39" in line and "torque is off on every servo" in line
    assert _torque_off_everywhere(emu)
    # every whole row before the failure is kept, and the half row is gone
    table = read_actuation(log / "actuation.csv", NAMES)
    assert list(table.samples) == list(range(40))
    assert (log / "actuation.csv").read_text().endswith("\n")
    notes = yaml.safe_load((log / "meta.yaml").read_text())["notes"]
    assert "outcome: cannot write" in notes and "no space left on device" in notes


def test_meta_yaml_that_cannot_be_written_at_the_end_is_reported(emu, seq, tmp_path,
                                                                 monkeypatch) -> None:
    """meta.yaml is replaced atomically: when the disk is full at the end of the run, the
    'running' version (written when the folder is made, and again with the start time as
    the run starts) stays whole and the run says so (exit 3)."""
    real_write_bytes, calls = Path.write_bytes, []

    def write_bytes(self: Path, data: bytes) -> int:
        if self.name.startswith(".meta.yaml."):
            calls.append(self)
            if len(calls) > 2:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write_bytes(self, data)

    monkeypatch.setattr(Path, "write_bytes", write_bytes)
    robot = robot_file(tmp_path, emu.port)
    log = tmp_path / "log"
    code, _, err = ujtool_streams("actuate", robot, seq, "--rate", RATE, "--log", log)
    assert code == 3
    (line,) = error_lines(err)
    assert line.startswith("error: the run completed; torque is off on every servo")
    assert f"cannot write {log / 'meta.yaml'}: no space left on device" in line
    assert _torque_off_everywhere(emu)
    meta = yaml.safe_load((log / "meta.yaml").read_text())
    assert meta["notes"].endswith("outcome: running") and "start_utc" in meta
    assert sorted(p.name for p in log.iterdir()) == ["actuation.csv", "meta.yaml"]  # no temp
    assert len(read_actuation(log / "actuation.csv", NAMES).samples) == 121


# -- signals, in process (the real process is in tests/actuate/test_stopping.py) ------

def test_sigterm_stops_an_api_run_and_the_callers_handler_comes_back(emu, tmp_path) -> None:
    robot = ujtool.load(robot_file(tmp_path, emu.port))
    plan = gait_plan(robot, "helical-roll", frequency_hz=2.0, amplitude_mm=1.0, cycles=1,
                     rate_hz=200)
    caught: list[int] = []

    def mine(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {sig: signal.signal(sig, mine) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        emu.at_sync_read(40, lambda: os.kill(os.getpid(), signal.SIGTERM))
        with pytest.raises(HardwareError, match=r"interrupted \(SIGTERM\) \(at cycle \d+"):
            execute(robot, plan, dict.fromkeys(NAMES, 0), robot_path="robot.yaml",
                    log_dir=tmp_path / "log")
        assert _torque_off_everywhere(emu)
        assert caught == []  # the run handled it
        assert signal.getsignal(signal.SIGTERM) is mine and signal.getsignal(signal.SIGHUP) is mine
        signal.raise_signal(signal.SIGHUP)  # and it is the caller's again
        assert caught == [signal.SIGHUP]
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    notes = yaml.safe_load((tmp_path / "log" / "meta.yaml").read_text())["notes"]
    assert "outcome: interrupted (SIGTERM)" in notes
