"""FBGS Illumisense shape logs: the reader against hand-written lines of the format, its
defects and refusals, and the writer through a round trip."""

from __future__ import annotations

import datetime
import warnings
from pathlib import Path

import numpy as np
import pytest

import ujtool.instruments.fbgs as fbgs
from ujtool.errors import InputError
from ujtool.instruments import InstrumentWarning, ShapeLog
from ujtool.instruments.fbgs import read_fbgs, write_fbgs

# One sample of a one-sensor log as the software writes it, field by field: date, time,
# sample, 4 channels; each channel: number, 2 gratings, 4 error statuses, 2 wavelengths,
# 2 powers; then the sensor: 2 curvatures, 2 angles, and 3 shape points (0, 1, 2 mm) of
# x, y and z in cm. {err} is channel 3's second error status, {x} the last point's x.
CHANNELS_1_4 = ("1\t2\t0\t0\t0\t0\t1541.2345\t1553.0001\t31.20\t30.10\t"
                "2\t2\t0\t0\t0\t0\t1541.3000\t1553.1000\t28.00\t27.50\t"
                "3\t2\t0\t{err}\t0\t0\t1541.2000\t1552.9000\t29.90\t30.00\t"
                "4\t2\t0\t0\t0\t0\t1541.2500\t1553.0500\t30.40\t30.30\t")
SENSOR = ("Curvature [1/cm]\t0.0120\t0.0250\tCurvature angle [rad]\t0.7854\t0.8000\t"
          "Shape x [cm]\t3\t0.00000\t0.00100\t{x}\t"
          "Shape y [cm]\t3\t0.00000\t0.00000\t0.00050\t"
          "Shape z [cm]\t3\t0.00000\t0.10000\t0.19999")
ONE = "{date}\t{time}\t{n}\t4\t" + CHANNELS_1_4 + SENSOR
# Two sensors: channels 5-8 (channel 7's first error status {err2}) and a second sensor
# block, its last x point {x2} and 1 cm further along y.
TWO = ("{date}\t{time}\t{n}\t8\t" + CHANNELS_1_4 +
       "5\t2\t0\t0\t0\t0\t1542.0000\t1554.0000\t30.00\t30.00\t"
       "6\t2\t0\t0\t0\t0\t1542.1000\t1554.1000\t30.00\t30.00\t"
       "7\t2\t{err2}\t0\t0\t0\t1542.2000\t1554.2000\t30.00\t30.00\t"
       "8\t2\t0\t0\t0\t0\t1542.3000\t1554.3000\t30.00\t30.00\t" + SENSOR + "\t" +
       "Curvature [1/cm]\t0.0000\t0.0000\tCurvature angle [rad]\t0.0000\t0.0000\t"
       "Shape x [cm]\t3\t0.00000\t0.00000\t{x2}\t"
       "Shape y [cm]\t3\t1.00000\t1.00000\t1.00000\t"
       "Shape z [cm]\t3\t0.00000\t0.10000\t0.20000")
HEADER = ("Date\tTime\tSample nr\tNr of channels\tChannel\tNr of gratings\tError 1\tError 2\t"
          "Error 3\tError 4\tWavelengths\tPowers")
START = datetime.datetime(2024, 3, 5, 14, 7, 0, tzinfo=datetime.UTC).timestamp()
RATE = 10.0
PHASE = 0.05  # the first sample's time within its second


def hand_lines(count: int, template: str = ONE, errors: dict[int, int] | None = None,
               errors2: dict[int, int] | None = None, first: int = 1001) -> list[str]:
    """``count`` samples at 10 Hz from 14:07:00.05 on the FBGS clock; sample i's last x
    point is 0.002 i cm (sensor 2's: 0.003 i cm)."""
    lines = []
    for i in range(count):
        stamp = datetime.datetime.fromtimestamp(START + PHASE + i / RATE, datetime.UTC)
        lines.append(template.format(
            date=stamp.strftime("%Y/%m/%d"), time=stamp.strftime("%H:%M:%S"), n=first + i,
            x=f"{0.002 * i:.5f}", x2=f"{0.003 * i:.5f}", err=(errors or {}).get(i, 0),
            err2=(errors2 or {}).get(i, 0)))
    return lines


def write(path: Path, lines: list[str], newline: str = "\n", trailing_tab: bool = False,
          end: bool = True) -> Path:
    tab = "\t" if trailing_tab else ""
    text = newline.join(line + tab for line in lines) + (newline if end else "")
    path.write_bytes(text.encode())
    return path


def read_quietly(path: Path, **kwargs: object) -> ShapeLog:
    """Read, failing on any warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read_fbgs(path, **kwargs)  # type: ignore[arg-type]


def read_warned(path: Path, **kwargs: object) -> tuple[ShapeLog, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_fbgs(path, **kwargs)  # type: ignore[arg-type]
    assert all(w.category is InstrumentWarning for w in caught), [w.message for w in caught]
    return log, [str(w.message) for w in caught]


def refused(path: Path, **kwargs: object) -> str:
    with pytest.raises(InputError) as info:
        read_fbgs(path, **kwargs)  # type: ignore[arg-type]
    message = str(info.value)
    assert "\n" not in message and len(message) < 700, message
    return message


def check_hand(log: ShapeLog, count: int, *, offset_h: float = 0.0) -> None:
    """The samples of ``hand_lines(count)``, every one."""
    assert log.points.dtype == np.float32 and log.points.shape == (count, 3, 3)
    assert log.absolute and log.rate_hz == pytest.approx(RATE)
    np.testing.assert_array_equal(log.s, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(log.sample, 1001 + np.arange(count))
    np.testing.assert_allclose(log.points[:, 2], np.column_stack(
        [0.02 * np.arange(count), np.full(count, 0.005), np.full(count, 1.9999)]), atol=1e-5)
    np.testing.assert_allclose(log.points[:, 1], [[0.01, 0.0, 1.0]] * count, atol=1e-6)
    true = START - offset_h * 3600 + PHASE + np.arange(count) / RATE
    # the whole-second stamps fix the phase of a steady 10 Hz log to half a sample period
    assert np.all(np.abs(log.time - true) <= 0.5 / RATE + 1e-6)
    assert np.all(np.diff(log.time) > 0)
    np.testing.assert_allclose(np.diff(log.time), 1 / RATE, rtol=0, atol=1e-6)


# -- the format, by hand


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
@pytest.mark.parametrize("trailing_tab", [False, True])
@pytest.mark.parametrize("header", [False, True])
def test_hand_written_lines(tmp_path: Path, newline: str, trailing_tab: bool,
                            header: bool) -> None:
    lines = ([HEADER] if header else []) + hand_lines(45)
    path = write(tmp_path / "shapes.txt", lines, newline, trailing_tab)
    log = read_quietly(path)
    check_hand(log, 45)
    assert log.path == path


def test_partial_first_line_and_header(tmp_path: Path) -> None:
    """Recording started mid-stream: the file begins inside a line; with or without a
    header line before it, both pass silently."""
    lines = hand_lines(41)
    partial = lines[0][len(lines[0]) // 2:]
    log = read_quietly(write(tmp_path / "a.txt", [partial] + lines[1:]))
    assert log.sample[0] == 1002 and len(log.sample) == 40
    log = read_quietly(write(tmp_path / "b.txt", [HEADER, partial] + lines[1:]))
    assert log.sample[0] == 1002 and len(log.sample) == 40


def test_many_lines_before_the_first_sample_are_counted(tmp_path: Path) -> None:
    lines = ["FBGS Illumisense log", "Sensor: SN 1234", HEADER, "%"] + hand_lines(45)
    log, notes = read_warned(write(tmp_path / "shapes.txt", lines))
    check_hand(log, 45)
    assert len(notes) == 1 and "skipped 4 lines before the first sample (lines 1, 2, 3, 4)" \
        in notes[0]


def test_utc_offset(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(45))
    utc = read_quietly(path)
    ahead = read_quietly(path, utc_offset_h=2.0)
    behind = read_quietly(path, utc_offset_h=-5.5)
    np.testing.assert_allclose(ahead.time, utc.time - 7200.0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(behind.time, utc.time + 5.5 * 3600, rtol=0, atol=1e-6)
    check_hand(ahead, 45, offset_h=2.0)
    # 14:07:00 on a clock at UTC+2 is 12:07:00 UTC
    assert 0 <= ahead.time[0] - datetime.datetime(2024, 3, 5, 12, 7, 0, tzinfo=datetime.UTC
                                                  ).timestamp() < 0.1


def test_rate_given_or_estimated(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(45))
    estimated = read_quietly(path)
    given = read_quietly(path, rate_hz=10)
    assert estimated.rate_hz == 10.0 and given.rate_hz == 10.0
    np.testing.assert_allclose(given.time, estimated.time, rtol=0, atol=1e-6)


def test_wrong_rate_is_caught(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(45))
    message = refused(path, rate_hz=5)
    assert "rate_hz 5" in message and "about 10 Hz" in message and "shapes.txt" in message
    # a rate off by 1% drifts 0.045 s over 4.5 s: within the stamps' second, no warning
    read_quietly(path, rate_hz=10.1)


def test_wrong_rate_on_a_long_log(tmp_path: Path) -> None:
    count = 500
    t = 1.7e9 + 0.3 + np.arange(count) / 100.0
    path = tmp_path / "shapes.txt"
    write_fbgs(path, t, np.zeros((count, 4, 3)))
    message = refused(path, rate_hz=50)
    assert "rate_hz 50" in message and "about 100 Hz" in message
    assert "pass rate_hz 100" in message


def test_too_short_to_estimate_the_rate(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(15))  # 14:07:00.05 to 14:07:01.45
    message = refused(path)
    assert "rate_hz HZ" in message and "shapes.txt" in message
    log = read_quietly(path, rate_hz=10)
    assert len(log.time) == 15 and np.all(np.diff(log.time) > 0)


def test_two_sensors(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(45, TWO, errors2={7: 3}))
    first, notes = read_warned(path)
    assert not notes  # sensor 2's error status does not concern sensor 1
    check_hand(first, 45)
    second, notes = read_warned(path, sensor=2)
    assert len(second.time) == 44 and 1008 not in second.sample
    assert len(notes) == 1 and "1 sample with a non-zero error status in sensor 2" in notes[0]
    np.testing.assert_allclose(second.points[:, 2, 0], 0.03 * second.sample.astype(float)
                               - 0.03 * 1001, atol=1e-5)
    np.testing.assert_allclose(second.points[:, :, 1], 10.0, atol=1e-6)
    np.testing.assert_allclose(second.time, first.time[second.sample - 1001], atol=1e-9)
    message = refused(path, sensor=3)
    assert message.startswith("sensor 3: ") and "shapes.txt holds 2 sensors" in message


def test_a_sensor_the_log_does_not_have(tmp_path: Path) -> None:
    message = refused(write(tmp_path / "shapes.txt", hand_lines(45)), sensor=2)
    assert message == f"sensor 2: {tmp_path / 'shapes.txt'} holds 1 sensor"


def test_error_status_samples_are_skipped(tmp_path: Path) -> None:
    path = write(tmp_path / "shapes.txt", hand_lines(45, errors={3: 1, 10: 7, 11: -2}))
    log, notes = read_warned(path)
    assert len(log.time) == 42 and not {1004, 1011, 1012} & set(log.sample.tolist())
    assert len(notes) == 1
    assert "skipped 3 samples with a non-zero error status in sensor 1's channels " \
           "(lines 4, 11, 12)" in notes[0]
    assert np.all(np.diff(log.time) > 0)


def test_cut_last_line(tmp_path: Path) -> None:
    lines = hand_lines(46)
    cut = lines[-1][: lines[-1].index("Shape y") + 20]  # inside the y block's first number
    log, notes = read_warned(write(tmp_path / "shapes.txt", lines[:-1] + [cut], "\r\n",
                                   end=False))
    check_hand(log, 45)
    assert len(notes) == 1 and "skipped the last line (line 46), cut short" in notes[0]


def test_cut_inside_the_last_number(tmp_path: Path) -> None:
    """Cut inside the very last number: as many fields, but no line end and fewer
    decimals than the line before."""
    lines = hand_lines(46)
    log, notes = read_warned(write(tmp_path / "shapes.txt", lines[:-1] + [lines[-1][:-3]],
                                   end=False))
    check_hand(log, 45)
    assert len(notes) == 1 and "the last line (line 46), cut short" in notes[0]


def test_a_complete_last_line_without_its_end_is_kept(tmp_path: Path) -> None:
    check_hand(read_quietly(write(tmp_path / "shapes.txt", hand_lines(45), end=False)), 45)
    check_hand(read_quietly(write(tmp_path / "t.txt", hand_lines(45), "\r\n", True,
                                  end=False)), 45)


def test_malformed_lines_in_the_middle(tmp_path: Path) -> None:
    lines = hand_lines(48)
    lines[5] = lines[5].replace("\t0.10000\t", "\t0.1.0000\t")  # same fields, not a number
    lines[9] = lines[9].replace("\t1541.2500", "")  # one field fewer
    lines[20] = "a note typed into the log"
    lines[30] = lines[30].replace("Shape y [cm]", "Shape q [cm]")
    log, notes = read_warned(write(tmp_path / "shapes.txt", lines))
    assert len(log.time) == 44
    assert not {1006, 1010, 1021, 1031} & set(log.sample.tolist())
    assert len(notes) == 1
    assert notes[0].startswith(f"{tmp_path / 'shapes.txt'}: skipped 4 malformed lines "
                               "(lines 6, 10, 21, 31; line 6: ")
    assert "'0.1.0000', expected a finite number" in notes[0]


def test_other_layouts_in_the_middle_are_read(tmp_path: Path) -> None:
    """A sample whose channel 4 found a third grating is another layout, not a defect."""
    lines = hand_lines(45)
    lines[12] = lines[12].replace("4\t2\t0\t0\t0\t0\t1541.2500\t1553.0500\t30.40\t30.30",
                                  "4\t3\t0\t0\t0\t0\t1541.2500\t1553.0500\t1560.0\t30.40\t"
                                  "30.30\t12.5")
    check_hand(read_quietly(write(tmp_path / "shapes.txt", lines)), 45)


def test_repeated_and_decreasing_sample_numbers(tmp_path: Path) -> None:
    lines = hand_lines(45)
    lines.insert(10, lines[9])  # sample 1010 twice
    lines.insert(20, hand_lines(3)[1])  # sample 1002 again, later
    log, notes = read_warned(write(tmp_path / "shapes.txt", lines))
    check_hand(log, 45)
    assert len(notes) == 1
    assert "skipped 2 samples whose sample number does not increase (lines 11, 21; line 11:" \
           " sample 1010 after 1010)" in notes[0]


def test_every_defect_at_once_warns_once_per_kind(tmp_path: Path) -> None:
    lines = hand_lines(60, errors={30: 1})
    lines[40] = lines[40][:100]
    lines.insert(50, lines[49])
    lines = ["junk", "more junk", HEADER] + lines
    lines[-1] = lines[-1][:-40]
    _, notes = read_warned(write(tmp_path / "shapes.txt", lines, end=False))
    kinds = ["cut short", "before the first sample", "error status", "malformed",
             "does not increase"]
    assert len(notes) == len(kinds)
    for kind, note in zip(kinds, notes, strict=True):
        assert kind in note


def test_bulk_and_per_line_parsers_agree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                         ) -> None:
    count = 300
    t = 1.7e9 + 0.37 + np.arange(count) / 50.0
    rng = np.random.default_rng(3)
    points = rng.normal(0, 30, (count, 12, 3))
    path = tmp_path / "shapes.txt"
    write_fbgs(path, t, points, errors=np.arange(count) % 37 == 3, sensors=2)
    fast, fast_notes = read_warned(path, sensor=2)

    def refuse(*args: object) -> None:
        raise ValueError("forced")

    monkeypatch.setattr(fbgs._Bulk, "_load", refuse)  # every line through the per-line path
    slow, slow_notes = read_warned(path, sensor=2)
    assert fast_notes == slow_notes and len(fast_notes) == 1
    np.testing.assert_array_equal(fast.points, slow.points)
    np.testing.assert_array_equal(fast.time, slow.time)
    np.testing.assert_array_equal(fast.sample, slow.sample)


# -- files that are not a log


def test_missing_empty_and_folder(tmp_path: Path) -> None:
    assert refused(tmp_path / "nope.txt") == f"{tmp_path / 'nope.txt'}: file not found"
    (tmp_path / "empty.txt").write_bytes(b"")
    assert "empty.txt: empty file; expected an FBGS Illumisense shape log" in refused(
        tmp_path / "empty.txt")
    (tmp_path / "blank.txt").write_bytes(b"\r\n\n  \n")
    assert "empty file" in refused(tmp_path / "blank.txt")
    assert "is a folder" in refused(tmp_path)


def test_a_motive_csv_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "take.csv"
    path.write_text("Format Version,1.23,Take Name,Take 001,Capture Frame Rate,120\n\n"
                    ",,Type,Rigid Body,Rigid Body\nFrame,Time (Seconds),X,Y,Z\n"
                    "0,0.000000,0.1,0.2,0.3\n1,0.008333,0.1,0.2,0.3\n")
    message = refused(path)
    assert message.startswith(f"{path}: no sample line found (expected an FBGS Illumisense "
                              "shape log: TAB-separated lines of date (YYYY/MM/DD)")
    assert "expected a date YYYY/MM/DD" in message


def test_random_text_binary_and_not_utf8_are_refused(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("Lorem ipsum dolor sit amet\n" * 20)
    assert "notes.txt: no sample line found" in refused(tmp_path / "notes.txt")
    (tmp_path / "blob.bin").write_bytes(bytes(range(256)) * 40)
    assert "blob.bin: a binary or UTF-16 file" in refused(tmp_path / "blob.bin")
    (tmp_path / "utf16.txt").write_bytes("\n".join(hand_lines(45)).encode("utf-16"))
    assert "a binary or UTF-16 file" in refused(tmp_path / "utf16.txt")
    (tmp_path / "latin.txt").write_bytes("Capteur déformé\n".encode("latin-1") +
                                         "\n".join(hand_lines(45)).encode())
    assert "latin.txt: not UTF-8 text (byte 9)" in refused(tmp_path / "latin.txt")


def test_a_tab_separated_table_of_another_kind_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "table.tsv"
    path.write_text("2024/03/05\t14:07:00\t1\t4\t1\t2\t0\t0\t0\t0\t1540\t1550\t30\t30\n" * 30)
    message = refused(path)
    assert "no sample line found" in message and "cut short" in message


def test_no_valid_sample(tmp_path: Path) -> None:
    errors = dict.fromkeys(range(45), 1)
    message = refused(write(tmp_path / "shapes.txt", hand_lines(45, errors=errors)))
    assert message.startswith(f"{tmp_path / 'shapes.txt'}: no valid sample (skipped 45 "
                              "samples with a non-zero error status")
    message = refused(write(tmp_path / "header.txt", [HEADER]))
    assert "no sample line found" in message


def test_user_data_in_messages_is_cut(tmp_path: Path) -> None:
    path = tmp_path / "long.txt"
    path.write_text("x" * 100_000 + "\n" + "\t".join(["y" * 5000] * 10) + "\n")
    message = refused(path)
    assert len(message) < 500 and "\u2026" in message


@pytest.mark.parametrize(("kwargs", "name", "flag"), [
    ({"sensor": 0}, "sensor 0: ", "--sensor 0: "),
    ({"sensor": True}, "sensor True: ", "--sensor True: "),
    ({"rate_hz": -1.0}, "rate_hz -1.0: ", "--fbgs-rate -1.0: "),
    ({"rate_hz": float("nan")}, "rate_hz nan", "--fbgs-rate nan"),
    ({"utc_offset_h": 30}, "utc_offset_h 30: ", "--fbgs-utc-offset 30: ")])
def test_arguments_are_named_by_their_names_and_on_the_cli_by_their_flags(
        tmp_path: Path, kwargs: dict, name: str, flag: str) -> None:
    """The library names its own arguments; the CLI shows the options that set them."""
    from ujtool.cli._app import user_message

    path = write(tmp_path / "shapes.txt", hand_lines(45))
    with pytest.raises(InputError) as info:
        read_fbgs(path, **kwargs)
    assert str(info.value).startswith(name)
    assert user_message(info.value).startswith(flag)


# -- the clock


def test_a_clock_step_is_an_error_a_small_one_a_warning(tmp_path: Path) -> None:
    count = 600
    t = 1.7e9 + 0.2 + np.arange(count) / 100.0
    stamps = t.copy()
    stamps[300:] += 3.0  # the FBGS computer's clock stepped 3 s
    path = tmp_path / "shapes.txt"
    write_fbgs(path, stamps, np.zeros((count, 2, 3)))
    assert "clock stepped" in refused(path)
    stamps[300:] -= 2.7  # 0.3 s
    write_fbgs(path, stamps, np.zeros((count, 2, 3)))
    _, notes = read_warned(path)
    assert len(notes) == 1 and "clock stepped" in notes[0]


@pytest.mark.parametrize(("rate", "seconds", "tolerance"), [
    (99.7, 20, 1e-3),  # the phase beats against the clock's seconds: found to < 1 ms
    (100.0, 8, 0.5 / 100.0),  # locked to the clock: half a sample period
    (250.0, 4, 0.5 / 250.0)])
def test_times_within_the_second(tmp_path: Path, rate: float, seconds: int,
                                 tolerance: float) -> None:
    rng = np.random.default_rng(int(rate))
    path = tmp_path / "shapes.txt"
    for _ in range(3):
        count = int(rate * seconds)
        t = 1.7e9 + rng.uniform(0, 1) + np.arange(count) / rate
        write_fbgs(path, t, np.zeros((count, 2, 3)))
        log = read_quietly(path)
        assert np.max(np.abs(log.time - t)) <= tolerance + 1e-6
        assert np.all(np.diff(log.time) > 0)
        assert log.rate_hz == pytest.approx(rate, rel=1e-3)


# -- the writer


def test_written_lines_are_the_format(tmp_path: Path) -> None:
    path = tmp_path / "shapes.txt"
    points = np.array([[[0.0, 0.0, 0.0], [-0.01234, 1.0, 10.0]],
                       [[0.0, 0.0, 0.0], [123.456789, -0.000001, 9.99994]]])
    write_fbgs(path, [0.999, 3600.5], points, sample=[7, 9], utc_offset_h=2, gratings=3)
    lines = path.read_bytes().split(b"\r\n")
    assert lines[-1] == b"" and len(lines) == 3
    fields = lines[0].decode().split("\t")
    assert fields[:4] == ["1970/01/01", "02:00:00", "7", "4"]
    assert lines[1].decode().split("\t")[:3] == ["1970/01/01", "03:00:00", "9"]
    assert fields[4:10] == ["1", "3", "0", "0", "0", "0"]
    assert all(1530 < float(v) < 1570 for v in fields[10:13])
    assert fields[-1] == ""  # a trailing TAB
    kappa = fields.index("Curvature [1/cm]")
    assert kappa == 4 + 4 * (6 + 2 * 3)
    assert fields[kappa + 4] == "Curvature angle [rad]"
    assert fields[kappa + 8:] == ["Shape x [cm]", "2", "0.00000", "-0.00123",
                                  "Shape y [cm]", "2", "0.00000", "0.10000",
                                  "Shape z [cm]", "2", "0.00000", "1.00000", ""]
    second = lines[1].decode().split("\t")
    assert second[kappa + 10: kappa + 12] == ["0.00000", "12.34568"]
    assert second[kappa + 14: kappa + 16] == ["0.00000", "0.00000"]  # not "-0.00000"
    assert second[-2] == "0.99999"


def test_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    count, points = 3000, 60  # 30 s: the phase beats against the clock's seconds
    t = 1_760_000_000.0 + rng.uniform(0, 1) + np.arange(count) / 99.7
    s = np.arange(points, dtype=float)
    bend = 0.003 * np.sin(np.arange(count) / 40.0)[:, None] * s ** 2
    shapes = np.stack([bend, -0.5 * bend, s - 1e-3 * bend ** 2], axis=2)
    shapes += rng.normal(0, 0.01, shapes.shape)
    errors = np.zeros((count, 2), bool)
    errors[[5, 2500], 0] = True
    errors[[7], 1] = True
    path = tmp_path / "shapes.txt"
    write_fbgs(path, t, shapes, sample=np.arange(count) + 40_000, utc_offset_h=-3,
               gratings=(10, 11, 12, 10), errors=errors, header=True, cut_last=True,
               sensors=2)
    for sensor, moved, skipped in ((1, 0.0, [5, 2500]), (2, 10.0, [7])):
        log, notes = read_warned(path, sensor=sensor, utc_offset_h=-3)
        keep = np.setdiff1d(np.arange(count - 1), skipped)  # the last line was cut
        assert len(notes) == 2 and "cut short" in notes[0] and f"skipped {len(skipped)} " \
            "sample" in notes[1]
        np.testing.assert_array_equal(log.sample, keep + 40_000)
        expected = shapes[keep] + [moved, 0.0, 0.0]
        np.testing.assert_allclose(log.points, expected, rtol=0, atol=1e-4)
        np.testing.assert_allclose(log.time, t[keep], rtol=0, atol=1e-3)
        np.testing.assert_array_equal(log.s, s)
        assert log.rate_hz == pytest.approx(99.7, rel=1e-4)
        np.testing.assert_allclose(log.tip, expected[:, -1], atol=1e-4)


def test_writer_arguments(tmp_path: Path) -> None:
    from ujtool.errors import ArgumentError

    path = tmp_path / "shapes.txt"
    with pytest.raises(ArgumentError, match="points_mm"):
        write_fbgs(path, [0.0, 1.0], np.zeros((3, 2, 3)))
    with pytest.raises(ArgumentError, match="gratings"):
        write_fbgs(path, [0.0], np.zeros((1, 2, 3)), gratings=(1, 2))
    with pytest.raises(ArgumentError, match="errors"):
        write_fbgs(path, [0.0], np.zeros((1, 2, 3)), errors=[True, False])
    assert not path.exists() and not list(tmp_path.iterdir())
