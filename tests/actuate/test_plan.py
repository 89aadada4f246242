"""Plans: sequence interpolation, the helical-roll gait, and the checks before anything moves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ujtool
from tests.support.actuate import PROTOTYPE, robot_file, sequence_file
from tests.support.actuate import ujtool as run_cli
from ujtool.actuate import check_plan, gait_plan, helical_roll, read_sequence
from ujtool.errors import DescriptionError, InfeasibleError, InputError

ZEROS = {"p0": 0, "h1": 0, "h2": 0}


def _phase(t: np.ndarray, d: np.ndarray, f: float) -> float:
    """Phase (rad) of d(t) ~ a cos(2 pi f t - phase), by least squares."""
    basis = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, d, rcond=None)
    return float(np.arctan2(b, a))


def test_helical_roll_has_the_frequency_and_third_period_lags() -> None:
    f = 0.33
    t, d = helical_roll(frequency_hz=f, amplitude_mm=2.0, cycles=3, rate_hz=100)
    steady = (t >= 0.5 / f) & (t <= 3.5 / f)
    ts = t[steady]
    for i in range(3):
        lag = (_phase(ts, d[steady, i], f) - _phase(ts, d[steady, 0], f)) % (2 * np.pi)
        assert lag == pytest.approx(2 * np.pi * i / 3, abs=1e-6)
    # full amplitude while steady; the spectrum peaks at f
    assert np.abs(d[steady]).max() == pytest.approx(2.0, abs=1e-3)
    spectrum = np.abs(np.fft.rfft(d[steady, 0] - d[steady, 0].mean()))
    freqs = np.fft.rfftfreq(steady.sum(), 1 / 100)
    assert freqs[np.argmax(spectrum)] == pytest.approx(f, abs=0.5 / (3 / f))


def test_helical_roll_starts_and_ends_at_the_offset_without_a_jump() -> None:
    t, d = helical_roll(frequency_hz=1.0, amplitude_mm=3.0, cycles=2, offset_mm=0.5, rate_hz=200)
    assert t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(d[0], 0.5)
    np.testing.assert_allclose(d[-1], 0.5, atol=1e-9)
    assert np.abs(np.diff(d, axis=0)).max() < 2 * np.pi * 3.0 / 200 * 1.01  # never faster than A w
    np.testing.assert_allclose(d.sum(axis=1), 1.5, atol=1e-9)  # pull one, pay out the others


def test_sequence_is_interpolated_at_the_control_rate(tmp_path: Path, prototype) -> None:
    seq = sequence_file(tmp_path, [(0, 0, 0, 0), (1, 2, -1, 0.5), (1.5, 2, -1, 0.5)])
    plan = read_sequence(seq, prototype, 10.0)
    np.testing.assert_allclose(plan.time, np.arange(16) / 10)
    np.testing.assert_allclose(plan.displacement[5], [1.0, -0.5, 0.25])
    np.testing.assert_allclose(plan.displacement[-1], [2, -1, 0.5])
    assert plan.tendons == ("p0", "h1", "h2")


@pytest.mark.parametrize(("text", "message"), [
    ("time,p0,h1\n0,0,0\n", "missing column 'h2'"),
    ("time,p0,h1,h2,p9\n0,0,0,0,1\n", "unknown column; valid columns: time, p0, h1, h2"),
    ("time,p0,h1,h2\n0,0,0,0\n1,x,0,0\n", "column 'p0' line 3: expected a number"),
    ("time,p0,h1,h2\n0,0,0,0\n0,1,0,0\n", "column 'time' line 3: times must increase"),
])
def test_bad_sequences_say_where_and_exit_2(tmp_path: Path, text: str, message: str) -> None:
    seq = tmp_path / "seq.csv"
    seq.write_text(text)
    code, out = run_cli("actuate", PROTOTYPE, seq, "--dry-run")
    assert code == 2
    assert message in out and str(seq) in out
    assert "Traceback" not in out


def test_a_column_for_a_tendon_without_servo_is_named(tmp_path: Path) -> None:
    robot = robot_file(tmp_path, servos=[{"tendon": "p0", "id": 1, "spool_radius": 5.0}])
    seq = tmp_path / "seq.csv"
    seq.write_text("time,p0,h1\n0,0,0\n")
    code, out = run_cli("actuate", robot, seq, "--dry-run")
    assert code == 2 and "tendon 'h1' has no servo in actuators.servos" in out


def test_pull_past_max_displacement_is_refused(prototype) -> None:
    plan = gait_plan(prototype, "helical-roll", frequency_hz=0.5, amplitude_mm=21.0, cycles=1,
                     rate_hz=20)
    with pytest.raises(InputError, match=r"tendon p0 .*max_displacement allows ±20 mm"):
        check_plan(prototype, plan, ZEROS)


def test_faster_than_the_servo_is_refused(prototype) -> None:
    plan = gait_plan(prototype, "helical-roll", frequency_hz=4.0, amplitude_mm=2.0, cycles=1,
                     rate_hz=200)  # 2 pi f A = 50 mm/s > 38 mm/s of 73 rpm on a 5 mm spool
    with pytest.raises(InputError, match=r"follows at most 38.4 mm/s"):
        check_plan(prototype, plan, ZEROS)


def test_current_limit_above_the_xc330_range_is_refused(tmp_path: Path) -> None:
    robot = ujtool.load(robot_file(tmp_path, servos=[
        {"tendon": n, "id": i + 1, "spool_radius": 5.0, "current_limit": 1000.0}
        for i, n in enumerate(("p0", "h1", "h2"))]))
    plan = gait_plan(robot, "helical-roll", frequency_hz=0.5, amplitude_mm=1.0, cycles=1,
                     rate_hz=20)
    with pytest.raises(DescriptionError, match=r"servos\[0\].current_limit: must be <= 910"):
        check_plan(robot, plan, ZEROS)


def _servos(max_displacement: float) -> list[dict]:
    return [{"tendon": n, "id": i + 1, "spool_radius": 5.0, "max_displacement": max_displacement}
            for i, n in enumerate(("p0", "h1", "h2"))]


def test_a_pull_beyond_the_joint_limits_is_refused_by_the_model(tmp_path: Path) -> None:
    robot = ujtool.load(robot_file(tmp_path, servos=_servos(30.0)))
    seq = sequence_file(tmp_path, [(0, 0, 0, 0), (2, 28, 0, 0)])
    with pytest.raises(InfeasibleError, match=r"no shape within the joint limits"):
        check_plan(robot, read_sequence(seq, robot, 10), ZEROS)


def test_joint_axes_on_their_stops_are_refused_unless_allowed(tmp_path: Path) -> None:
    seq = sequence_file(tmp_path, [(0, 0, 0, 0), (2, 10, 10, 10)])
    robot = ujtool.load(robot_file(tmp_path, servos=_servos(20.0)))
    with pytest.raises(InfeasibleError, match=r"2 joint axes rest on their mechanical stop"):
        check_plan(robot, read_sequence(seq, robot, 10), ZEROS)
    lenient = ujtool.load(robot_file(tmp_path, servos=_servos(20.0), max_axes_at_stop=2))
    assert check_plan(lenient, read_sequence(seq, lenient, 10), ZEROS).max_axes_at_stop == 2


def test_dry_run_prints_the_plan_and_writes_the_plot(tmp_path: Path) -> None:
    png = tmp_path / "gait.png"
    code, out = run_cli("actuate", PROTOTYPE, "--gait", "helical-roll", "--frequency", "0.33",
                        "--amplitude", "3", "--cycles", "2", "--dry-run", "--plot", png)
    assert code == 0, out
    assert "dry run: every check passed; no port opened" in out
    assert png.stat().st_size > 10_000


# -- sizes that cannot fit, and values that are not numbers, refused before anything ---------

GAIT = ("--gait", "helical-roll", "--amplitude", "1")


@pytest.mark.parametrize(("args", "message"), [
    ((*GAIT, "--cycles", "1e9"), "--cycles: must be at most 10,000, got 1e+09"),
    ((*GAIT, "--cycles", "inf"), "--cycles: must be > 0, got inf"),
    ((*GAIT, "--frequency", "1e-9"), "runs 2e+09 s: a run may last at most 86400 s (24 h)"),
    ((*GAIT, "--frequency", "nan"), "--frequency: must be > 0, got nan"),
    ((*GAIT, "--frequency", "20"), "a gait needs at least 10 cycles per period"),
    ((*GAIT, "--offset", "nan"), "--offset: must be a finite number of mm, got nan"),
    ((*GAIT, "--rate", "nan"), "--rate: must be in (0, 1000] Hz, got nan"),
    ((*GAIT, "--rate", "1000", "--frequency", "0.001", "--cycles", "5"),
     "6,000,001 cycles at 1000 Hz: a run may have at most 5,000,000 cycles"),
    (("--gait", "helical-roll", "--amplitude", "inf"), "--amplitude: must be >= 0 mm, got inf"),
])
def test_sizes_and_numbers_out_of_range_are_refused_at_once(args, message) -> None:
    code, out = run_cli("actuate", PROTOTYPE, *args, "--dry-run")
    assert code == 2, out
    assert message in " ".join(out.split())
    assert len(out.strip().splitlines()) == 1 and "Traceback" not in out


def test_a_sequence_lasting_too_long_is_refused_naming_the_file(tmp_path: Path) -> None:
    seq = sequence_file(tmp_path, [(0, 0, 0, 0), (1e7, 1, 0, 0)])
    code, out = run_cli("actuate", PROTOTYPE, seq, "--dry-run")
    assert code == 2
    assert f"{seq}: column 'time' runs from 0 to 1e+07 s: a run may last at most 86400 s" in out


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e999"])
def test_non_finite_values_in_a_sequence_are_refused(tmp_path: Path, value: str) -> None:
    seq = tmp_path / "seq.csv"
    seq.write_text(f"time,p0,h1,h2\n0,0,0,0\n1,0,{value},0\n")
    code, out = run_cli("actuate", PROTOTYPE, seq, "--dry-run")
    assert code == 2
    assert f"{seq}: column 'h1' line 3: expected a number" in out
    assert "(nan and inf are not allowed)" in out


@pytest.mark.parametrize("value", ["nan", "inf", "0", "2000"])
def test_take_up_slack_outside_the_servo_range_is_refused_before_the_port(tmp_path: Path,
                                                                         value: str) -> None:
    robot = robot_file(tmp_path, port=str(tmp_path / "no-such-port"), zero_file="zeros.yaml")
    code, out = run_cli("actuate", robot, "--zero", "--take-up-slack", value)
    assert code == 2, out
    assert "--take-up-slack: must be in (0, 910] mA" in out and "servo port" not in out


def test_the_gait_generator_refuses_more_samples_than_a_run_may_have() -> None:
    with pytest.raises(ValueError, match="more than 5,000,000 samples"):
        helical_roll(frequency_hz=1e-9, amplitude_mm=1.0)
