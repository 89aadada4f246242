"""ujtool.instruments.mocap: Motive, Vicon Nexus and plain CSV exports read into a TipLog
(hand-written files, so the reader is checked against the formats), and the writers."""

from __future__ import annotations

import warnings
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from ujtool.errors import ArgumentError, InputError
from ujtool.instruments import InstrumentWarning, TipLog
from ujtool.instruments.mocap import read_mocap, write_motive, write_vicon


def put(tmp_path: Path, text: str, name: str = "take.csv") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    return path


def clean(path: Path, **kwargs) -> TipLog:
    """Read, failing on any warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return read_mocap(path, **kwargs)


def refused(path: Path, match: str, **kwargs) -> str:
    """The reader's one-line InputError that names the file."""
    with pytest.raises(InputError, match=match) as info:
        read_mocap(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def utc(*fields: int, ms: int = 0) -> float:
    return datetime(*fields, ms * 1000, tzinfo=UTC).timestamp()


# --- Motive --------------------------------------------------------------------------------

META = ("Format Version,{version},Take Name,cal1,Take Notes,,Capture Frame Rate,120.000000,"
        "Export Frame Rate,120.000000,Capture Start Time,{start},Capture Start Frame,246045,"
        "Total Frames in Take,5,Total Exported Frames,5,Rotation Type,Quaternion,"
        "Length Units,{units},Coordinate Space,Global\n")

# One rigid body with one of its markers (as Rigid Body Marker and as Marker), `,Type,` rows.
RIGID_HEADER = (
    "\n"
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Rigid Body,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,Rigid Body Marker,"
    "Marker,Marker,Marker\n"
    ",Name,tip,tip,tip,tip,tip,tip,tip,tip,tip:Marker1,tip:Marker1,tip:Marker1,tip:Marker1,"
    "tip:Marker1,tip:Marker1,tip:Marker1\n"
    ",ID,1,1,1,1,1,1,1,1,1:1,1:1,1:1,1:1,1:1,1:1,1:1\n"
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,"
    "Position,Position,Position,Marker Quality,Position,Position,Position\n"
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z,,X,Y,Z\n")
RIGID_ROWS = (
    "0,0.000000,0.000000,0.000000,0.000000,1.000000,0.100000,0.200000,0.300000,0.000120,"
    "0.120000,0.200000,0.300000,1.000000,0.120011,0.199990,0.300002\n"
    "1,0.008333,0.000000,0.000000,0.000000,1.000000,0.101000,0.200500,0.299000,0.000110,"
    "0.121000,0.200500,0.299000,1.000000,0.121010,0.200490,0.299001\n"
    "2,0.016667,,,,,,,,,,,,,,,\n"
    "3,0.025000,0.000000,0.000000,0.000000,1.000000,0.103000,0.201500,0.297000,0.000100,"
    "0.123000,0.201500,0.297000,1.000000,0.123010,0.201490,0.297001\n"
    "4,0.033333,0.000000,0.000000,0.000000,1.000000,0.104000,0.202000,0.296000,0.000100,"
    "0.124000,0.202000,0.296000,1.000000,0.124010,0.201990,0.296001\n")
RIGID_MM = np.array([[100.0, 200.0, 300.0], [101.0, 200.5, 299.0], [np.nan] * 3,
                     [103.0, 201.5, 297.0], [104.0, 202.0, 296.0]])
NO_GAP = RIGID_ROWS.replace("2,0.016667,,,,,,,,,,,,,,,\n", "")
RIGID_T = np.array([0.0, 0.008333, 0.016667, 0.025, 0.033333])


def motive(version: str = "1.23", start: str = "2026-12-16 01.23.45.678 PM",
           units: str = "Meters", rows: str = RIGID_ROWS) -> str:
    return META.format(version=version, start=start, units=units) + RIGID_HEADER + rows


def test_motive_rigid_body_quaternion_metres(tmp_path: Path) -> None:
    path = put(tmp_path, motive())
    with pytest.warns(InstrumentWarning, match=r"1 of 5 frames where 'tip' was not tracked"):
        log = read_mocap(path)
    assert log.body == "tip" and log.absolute and log.rate_hz == 120.0 and log.path == path
    start = utc(2026, 12, 16, 13, 23, 45, ms=678)
    np.testing.assert_allclose(log.time - start, RIGID_T, atol=1e-6)
    np.testing.assert_allclose(log.points, RIGID_MM, atol=1e-9)
    with pytest.warns(InstrumentWarning):
        marker = read_mocap(path, body="tip:Marker1")  # the rigid body's marker, by name
    assert marker.body == "tip:Marker1"
    np.testing.assert_allclose(marker.points[0], [120.011, 199.990, 300.002], atol=1e-9)


def test_motive_type_first_euler_millimetres_crlf(tmp_path: Path) -> None:
    text = ("Format Version,1.21,Take Name,cal2,Take Notes,,Capture Frame Rate,100.000000,"
            "Export Frame Rate,50.000000,Capture Start Frame,0,Total Frames in Take,3,"
            "Total Exported Frames,3,Rotation Type,XYZ,Length Units,Millimeters,"
            "Coordinate Space,Global\n"
            "\n"
            "Type,,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
            "Rigid Body\n"
            "Name,,tip,tip,tip,tip,tip,tip,tip\n"
            "ID,,1,1,1,1,1,1,1\n"
            ",,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error\n"
            "Frame,Time (Seconds),X,Y,Z,X,Y,Z,\n"
            "0,0.000000,1.5,-2.0,90.0,100.000000,200.000000,300.000000,0.120000\n"
            "1,0.020000,1.5,-2.0,90.0,100.500000,200.250000,300.000000,0.120000\n"
            "2,0.040000,1.5,-2.0,90.0,101.000000,200.500000,299.750000,0.120000\n")
    log = clean(put(tmp_path, text.replace("\n", "\r\n")))
    assert not log.absolute and log.rate_hz == 50.0  # Export Frame Rate, not Capture's
    np.testing.assert_allclose(log.time, [0.0, 0.02, 0.04])
    np.testing.assert_allclose(log.points, [[100, 200, 300], [100.5, 200.25, 300],
                                            [101, 200.5, 299.75]])


def test_motive_rate_from_times_without_rate_keys(tmp_path: Path) -> None:
    text = ("Format Version,1.2,Take Name,t\n"
            "\n"
            ",Type,Marker,Marker,Marker\n"
            ",Name,Tip,Tip,Tip\n"
            ",ID,1,1,1\n"
            ",,Position,Position,Position\n"
            "Frame,Time (Seconds),X,Y,Z\n"
            "0,0.000,0.1,0.2,0.3\n1,0.004,0.1,0.2,0.3\n2,0.008,0.1,0.2,0.3\n")
    log = clean(put(tmp_path, text))  # one marker: taken without --mocap-body
    assert log.body == "Tip" and not log.absolute
    assert log.rate_hz == pytest.approx(250.0)
    np.testing.assert_allclose(log.points, [[100, 200, 300]] * 3)


def test_motive_cut_last_line_is_skipped(tmp_path: Path) -> None:
    path = put(tmp_path, motive(rows=RIGID_ROWS + "5,0.041667,0.000000,0.000000,0.0"))
    with pytest.warns(InstrumentWarning) as caught:
        log = read_mocap(path)
    messages = [str(w.message) for w in caught]
    assert any("last line (13) is cut short: skipped" in m for m in messages)
    assert all(str(path) in m for m in messages)
    assert len(log.time) == 5


def test_motive_repeated_times_are_skipped_and_backward_ones_refused(tmp_path: Path) -> None:
    """A frame that repeats the time before it is skipped (a note); a clock that runs back
    is one line naming the file and the line where it does."""
    row = "0,{t},0,0,0,1,0.1,0.2,0.3,0.0001,0.1,0.2,0.3,1,0.1,0.2,0.3\n"
    repeated = row.format(t="0.000000") + 2 * row.format(t="0.008333") + row.format(
        t="0.016667")
    with pytest.warns(InstrumentWarning, match=r"1 rows skipped whose time is missing or "
                                               r"repeats the row before's .*line 10"):
        log = read_mocap(put(tmp_path, motive(rows=repeated)))
    np.testing.assert_allclose(log.time - log.time[0], [0.0, 0.008333, 0.016667], atol=1e-6)
    backward = repeated + row.format(t="0.000000")
    refused(put(tmp_path, motive(rows=backward), "back.csv"),
            r"back\.csv: line 12: the time 0 s is before line 11's 0.016667 s; the times "
            r"must not run back$")


SEVERAL = (
    "Format Version,1.24,Take Name,two,Take Notes,,Export Frame Rate,120.000000,"
    "Length Units,Centimeters\n"
    "\n"
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Marker,Marker,Marker,Marker,Marker,Marker\n"
    ",Name,tip,tip,tip,tip,tip,tip,base,base,base,base,base,base,"
    "tip:Marker1,tip:Marker1,tip:Marker1,Unlabeled 1001,Unlabeled 1001,Unlabeled 1001\n"
    ",ID,1,1,1,1,1,1,2,2,2,2,2,2,1:1,1:1,1:1,1001,1001,1001\n"
    ",,Rotation,Rotation,Rotation,Position,Position,Position,"
    "Rotation,Rotation,Rotation,Position,Position,Position,"
    "Position,Position,Position,Position,Position,Position\n"
    "Frame,Time (Seconds),X,Y,Z,X,Y,Z,X,Y,Z,X,Y,Z,X,Y,Z,X,Y,Z\n"
    "0,0.0,0,0,0,1,2,3,0,0,0,4,5,6,1.5,2,3,7,8,9\n"
    "1,0.5,0,0,0,1,2,3,0,0,0,4,5,6,1.5,2,3,7,8,9\n")


def test_motive_several_bodies_need_a_name(tmp_path: Path) -> None:
    path = put(tmp_path, SEVERAL)
    message = refused(path, r"2 rigid bodies or markers; choose one with body NAME: "
                            r"tip, base$")
    assert "Unlabeled" not in message and "Marker1" not in message
    base = clean(path, body="base")
    np.testing.assert_allclose(base.points, [[40, 50, 60]] * 2)  # centimetres
    assert clean(path, body="Unlabeled 1001").points[0] == pytest.approx([70, 80, 90])
    assert clean(path, body=" tip ").body == "tip"
    refused(path, r"body 'knee': no rigid body or marker of that name; valid: tip, "
                  r"base, tip:Marker1, Unlabeled 1001$", body="knee")


def test_motive_name_without_x_y_z_is_not_a_point(tmp_path: Path) -> None:
    text = ("Format Version,1.23\n\n"
            ",Type,Rigid Body,Rigid Body,Marker,Marker,Marker\n"
            ",Name,tip,tip,Tip2,Tip2,Tip2\n"
            ",,Position,Position,Position,Position,Position\n"
            "Frame,Time (Seconds),X,Y,X,Y,Z\n"
            "0,0.0,1,2,0.001,0.002,0.003\n")
    path = put(tmp_path, text)
    assert clean(path).body == "Tip2"
    refused(path, r"body 'tip': no rigid body or marker of that name; valid: Tip2$",
            body="tip")


def test_motive_names_in_messages_are_cut(tmp_path: Path) -> None:
    names = [f"rigid_body_with_a_long_name_{k:03d}" for k in range(60)]
    text = ("Format Version,1.23,Length Units,Meters\n\n"
            ",Type," + ",".join(["Rigid Body"] * 180) + "\n"
            ",Name," + ",".join(n for n in names for _ in range(3)) + "\n"
            ",," + ",".join(["Position"] * 180) + "\n"
            "Frame,Time (Seconds)," + ",".join(["X", "Y", "Z"] * 60) + "\n"
            "0,0.0," + ",".join(["0.1"] * 180) + "\n")
    path = put(tmp_path, text)
    message = refused(path, r"60 rigid bodies or markers")
    assert len(message) <= len(str(path)) + 300
    message = refused(path, r"no rigid body or marker of that name", body="x" * 5000)
    assert len(message) <= len(str(path)) + 400


@pytest.mark.parametrize(("clock", "local"), [
    ("2026-12-16 12.00.00.000 AM", (2026, 12, 16, 0, 0, 0, 0)),
    ("2026-12-16 12.30.00.250 PM", (2026, 12, 16, 12, 30, 0, 250)),
    ("2026-12-16 01.23.45.678 PM", (2026, 12, 16, 13, 23, 45, 678)),
    ("2026-12-16 01.23.45.678 AM", (2026, 12, 16, 1, 23, 45, 678)),
    ("2026-12-16 11.59.59.999 PM", (2026, 12, 16, 23, 59, 59, 999)),
    ("2026-12-16 13.23.45.678", (2026, 12, 16, 13, 23, 45, 678)),  # a 24-hour clock
])
@pytest.mark.parametrize("offset", [0.0, 1.0, -5.0, 5.5])
def test_motive_capture_start_time(tmp_path: Path, clock: str, local: tuple[int, ...],
                                   offset: float) -> None:
    path = put(tmp_path, motive(start=clock, rows=NO_GAP))
    log = clean(path, utc_offset_h=offset)
    expected = utc(*local[:6], ms=local[6]) - offset * 3600
    assert log.absolute
    assert log.time[0] == pytest.approx(expected, abs=1e-6)
    assert round(log.time[0] * 1000) == round(expected * 1000)  # exact to the ms


@pytest.mark.parametrize("clock", ["2026-12-16 13.23.45.678 PM", "2026-12-16 00.10.00.000 AM",
                                   "2026-02-30 01.00.00.000 PM", "yesterday at noon"])
def test_motive_bad_capture_start_time(tmp_path: Path, clock: str) -> None:
    refused(put(tmp_path, motive(start=clock)), r"Capture Start Time .*: expected "
                                                r"YYYY-MM-DD hh\.mm\.ss\.fff AM/PM")


def test_motive_units(tmp_path: Path) -> None:
    log = clean(put(tmp_path, motive(units="Centimeters", rows=NO_GAP)))
    assert log.points[0] == pytest.approx([1.0, 2.0, 3.0])  # 0.1 cm = 1 mm
    log = clean(put(tmp_path, motive(units="Millimeters", rows=NO_GAP), "mm.csv"))
    assert log.points[0] == pytest.approx([0.1, 0.2, 0.3])
    message = refused(put(tmp_path, motive(units="Inches"), "in.csv"),
                      r"Length Units 'Inches': unknown; valid: Meters, Centimeters, "
                      r"Millimeters$")
    assert "Inches" in message
    # millimetre values in a file that says metres: far beyond any tracking volume
    wild = RIGID_ROWS.replace("0.100000,0.200000", "250.000000,0.200000")
    refused(put(tmp_path, motive(rows=wild), "wild.csv"),
            r"line 8: 'tip' x = 250000 mm, beyond \+-100000 mm; check the units "
            r"\(Length Units Meters\)")


@pytest.mark.parametrize("version", ["1.1", "1.0", "1.3", "2.0", ""])
def test_motive_other_versions_refused(tmp_path: Path, version: str) -> None:
    refused(put(tmp_path, motive(version=version)),
            r"Motive CSV format version .*; this reads format versions 1\.2x "
            r"\(1\.2, 1\.21, 1\.22, 1\.23, 1\.24\)")


@pytest.mark.parametrize("version", ["1.2", "1.21", "1.22", "1.23", "1.24"])
def test_motive_versions_read(tmp_path: Path, version: str) -> None:
    with pytest.warns(InstrumentWarning):  # the gap
        assert read_mocap(put(tmp_path, motive(version=version))).body == "tip"


def test_motive_missing_rows_columns_and_data(tmp_path: Path) -> None:
    lines = motive().splitlines(keepends=True)
    no_name = "".join(line for line in lines if not line.startswith(",Name"))
    refused(put(tmp_path, no_name, "a.csv"), r"no 'Name' header row; a Motive export has")
    no_frame = "".join(line for line in lines if not line.startswith("Frame"))
    refused(put(tmp_path, no_frame, "b.csv"), r"no 'Frame,Time \(Seconds\),X,Y,Z,\.\.\.' "
                                              r"header row")
    no_time = motive().replace("Time (Seconds)", "Time")
    refused(put(tmp_path, no_time, "c.csv"), r"line 7: no 'Time \(Seconds\)' column")
    refused(put(tmp_path, motive(rows=""), "d.csv"), r"no data rows after the header "
                                                     r"\(line 7\)$")
    lost = "".join(f"{k},{k / 120:.6f}" + "," * 15 + "\n" for k in range(4))
    refused(put(tmp_path, motive(rows=lost), "e.csv"), r"'tip' was never tracked: all 4 "
                                                       r"frames are empty$")
    bad = RIGID_ROWS.replace("0.101000", "0.1o1000")
    refused(put(tmp_path, motive(rows=bad), "f.csv"), r"line 9, 'tip' Position X: expected "
                                                      r"a number, got '0\.1o1000'$")


# --- Vicon Nexus ---------------------------------------------------------------------------

VICON = (
    "Devices\n"
    "1000\n"
    ",,Force Plate 1 - Force,,,Force Plate 1 - Moment,,\n"
    "Frame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz\n"
    ",,N,N,N,N.mm,N.mm,N.mm\n"
    "101,0,0.1,0.2,9.8,0,0,0\n"
    "101,1,0.1,0.2,9.8,0,0,0\n"
    "\n"
    "Trajectories\n"
    "100\n"
    ",,Robot:Tip,,,Robot:Base,,\n"
    "Frame,Sub Frame,X,Y,Z,X,Y,Z\n"
    ",,mm,mm,mm,mm,mm,mm\n"
    "101,0,10.5,20.25,30.125,1.0,2.0,3.0\n"
    "102,0,11.5,20.25,30.125,1.0,2.0,3.0\n"
    "103,0,,,,1.0,2.0,3.0\n"
    "104,0,13.5,20.25,30.125,1.0,2.0,3.0\n"
    "\n"
    "Model Outputs\n"
    "100\n"
    ",,Robot:Angle,,\n"
    "Frame,Sub Frame,X,Y,Z\n"
    ",,deg,deg,deg\n"
    "101,0,1,2,3\n")


def test_vicon_after_devices_by_full_or_marker_name(tmp_path: Path) -> None:
    path = put(tmp_path, VICON)
    for name in ("Tip", "Robot:Tip"):
        with pytest.warns(InstrumentWarning, match=r"1 of 4 frames where 'Robot:Tip' was not "
                                                   r"tracked"):
            log = read_mocap(path, body=name)
        assert log.body == "Robot:Tip" and not log.absolute and log.rate_hz == 100.0
        np.testing.assert_allclose(log.time, [0.0, 0.01, 0.02, 0.03])
        np.testing.assert_allclose(log.points, [[10.5, 20.25, 30.125], [11.5, 20.25, 30.125],
                                                [np.nan] * 3, [13.5, 20.25, 30.125]])
    assert clean(path, body="Base").points[0] == pytest.approx([1.0, 2.0, 3.0])
    refused(path, r"2 markers; choose one with body NAME: Robot:Tip, Robot:Base$")
    refused(path, r"body 'Knee': no marker of that name; valid: Robot:Tip, "
                  r"Robot:Base$", body="Knee")


def test_vicon_metres_cut_last_line_and_one_marker(tmp_path: Path) -> None:
    text = ("Trajectories\n100\n,,Tip,,\nFrame,Sub Frame,X,Y,Z\n,,m,m,m\n"
            "1,0,0.1,0.2,0.3\n2,0,0.1,0.2,0.3\n3,0,0.1,0.2,0.3\n4,0,0.1,0.")
    path = put(tmp_path, text)
    with pytest.warns(InstrumentWarning, match=r"the last line \(9\) is cut short"):
        log = read_mocap(path)  # the only marker
    assert log.body == "Tip"
    np.testing.assert_allclose(log.points, [[100, 200, 300]] * 3)
    np.testing.assert_allclose(log.time, [0.0, 0.01, 0.02])


def test_vicon_refusals(tmp_path: Path) -> None:
    inches = VICON.replace(",,mm,mm,mm,mm,mm,mm", ",,in,in,in,mm,mm,mm")
    refused(put(tmp_path, inches, "a.csv"), r"line 13: unit 'in' of 'Robot:Tip' X; expected "
                                            r"mm \(or cm, m\)$", body="Tip")
    two = VICON.replace("Robot:Base", "Other:Tip")
    refused(put(tmp_path, two, "b.csv"), r"body 'Tip': 2 markers end in it "
                                         r"\(Robot:Tip, Other:Tip\); give the full", body="Tip")
    devices = VICON.split("\nTrajectories")[0]
    refused(put(tmp_path, devices, "c.csv"), r"a Vicon Nexus CSV without a Trajectories "
                                             r"section \(it has Devices\)")
    no_data = "Trajectories\n100\n,,Tip,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n\n"
    refused(put(tmp_path, no_data, "d.csv"), r"no data rows after the header \(line 4\)$")
    no_units = "Trajectories\n100\n,,Tip,,\nFrame,Sub Frame,X,Y,Z\n1,0,1,2,3\n2,0,1,2,3\n"
    refused(put(tmp_path, no_units, "e.csv"), r"line 5: expected the units row")
    bad_rate = VICON.replace("Trajectories\n100\n", "Trajectories\nfast\n")
    refused(put(tmp_path, bad_rate, "f.csv"), r"line 10: the Trajectories frame rate 'fast': "
                                              r"expected a positive number \(Hz\)$")


# --- plain CSV -----------------------------------------------------------------------------

def test_plain_relative_times_with_a_gap(tmp_path: Path) -> None:
    path = put(tmp_path, "time,x,y,z\n0.0,1,2,3\n0.01,1.5,2,3\n0.02,,,\n0.03,2,2.5,3\n")
    with pytest.warns(InstrumentWarning, match=r"1 of 4 frames where the point was not "
                                               r"tracked \(empty or NaN cells, lines 4\): "
                                               r"kept as gaps"):
        log = read_mocap(path)
    assert log.body == "" and not log.absolute and log.rate_hz == pytest.approx(100.0)
    np.testing.assert_allclose(log.time, [0.0, 0.01, 0.02, 0.03])
    np.testing.assert_allclose(log.points, [[1, 2, 3], [1.5, 2, 3], [np.nan] * 3,
                                            [2, 2.5, 3]])


def test_plain_epoch_times_bom_case_and_spaces(tmp_path: Path) -> None:
    text = "\ufeff Time , X ,y,Z \r\n1797420225.000,1,2,3\r\n1797420225.010,4,5,6\r\n"
    log = clean(put(tmp_path, text))
    assert log.absolute
    np.testing.assert_allclose(log.time, [1797420225.0, 1797420225.01], rtol=0, atol=1e-6)
    np.testing.assert_allclose(log.points, [[1, 2, 3], [4, 5, 6]])
    swapped = clean(put(tmp_path, "z,y,x,time\n3,2,1,0\n6,5,4,1\n", "b.csv"))
    np.testing.assert_allclose(swapped.points, [[1, 2, 3], [4, 5, 6]])


def test_plain_refusals(tmp_path: Path) -> None:
    refused(put(tmp_path, "time,x,y,z,quality\n0,1,2,3,9\n", "a.csv"),
            r"unknown column 'quality'; expected only time, x, y, z \(s, mm\)$")
    refused(put(tmp_path, "time,x,y\n0,1,2\n", "b.csv"),
            r"missing column 'z'; expected time, x, y, z \(s, mm\)$")
    refused(put(tmp_path, "t,x,y,z\n0,1,2,3\n", "c.csv"), r"missing column 'time'")
    refused(put(tmp_path, "time,x,X,y,z\n0,1,1,2,3\n", "d.csv"), r"column 'x' appears twice")
    refused(put(tmp_path, "time,x,y,z\n0,1,2,3\n", "e.csv"),
            r"body 'tip': a plain time,x,y,z CSV holds one unnamed point; leave "
            r"body out$", body="tip")
    refused(put(tmp_path, "time,x,y,z\n999999999,1,2,3\n1000000001,1,2,3\n", "f.csv"),
            r"column 'time' mixes epoch seconds")
    refused(put(tmp_path, "time,x,y,z\n", "g.csv"), r"no data rows after the header "
                                                    r"\(line 1\)$")
    refused(put(tmp_path, "time,x,y,z\n0,1,2,inf\n1,1,2,3\n", "h.csv"),
            r"line 2, 'z': expected a finite number, got 'inf'$")


def test_plain_cut_and_unordered_rows(tmp_path: Path) -> None:
    path = put(tmp_path, "time,x,y,z\n0,1,2,3\n1,1,2,3\n1,1,2,3\n,1,2,3\n2,1,2,3\n3,1,2")
    with pytest.warns(InstrumentWarning) as caught:
        log = read_mocap(path)
    messages = sorted(str(w.message) for w in caught)
    assert len(messages) == 2
    assert "2 rows skipped whose time is missing or repeats the row before's " \
           "(the first at line 4)" in messages[0]
    assert "the last line (7) is cut short: skipped" in messages[1]
    np.testing.assert_allclose(log.time, [0, 1, 2])


# --- files that are not read ---------------------------------------------------------------

FORMATS = (r"expected an OptiTrack Motive CSV export \(format version 1\.2x\), a Vicon Nexus "
           r"CSV \(with a Trajectories section\) or a plain CSV with the header time,x,y,z$")


@pytest.mark.parametrize("text", [
    "2026/12/16\t13:23:45.678\t2\t0\t120\t0.0\t0.1\t0.2\n",  # an FBGS shapes line
    "Lorem ipsum dolor sit amet\nconsectetur adipiscing elit\n",
    '{"take": "cal1", "frames": []}\n',  # JSON
])
def test_unknown_formats(tmp_path: Path, text: str) -> None:
    message = refused(put(tmp_path, text), r"not a motion-capture export read here \(line 1: "
                      + ".*" + FORMATS)
    assert len(message) < len(str(tmp_path)) + 400


def test_file_errors(tmp_path: Path) -> None:
    refused(tmp_path / "missing.csv", r"missing\.csv: file not found$")
    refused(tmp_path, r"not a file")
    refused(put(tmp_path, "", "empty.csv"), r"empty file; " + FORMATS)
    latin = tmp_path / "latin.csv"
    latin.write_bytes("time,x,y,z\n0,1,2,3\n# café\n".encode("latin-1"))
    refused(latin, r"not UTF-8 text \(byte 24\); save it as UTF-8 CSV$")
    bom = "\ufeff" + motive()
    with pytest.warns(InstrumentWarning):
        assert read_mocap(put(tmp_path, bom, "bom.csv")).body == "tip"
    path = put(tmp_path, "time,x,y,z\n0,1,2,3\n", "ok.csv")
    with pytest.raises(InputError, match=r"^utc_offset_h 20: expected hours from -14 "
                                         r"to \+14 \(the capture PC's zone"):
        read_mocap(path, utc_offset_h=20)  # the argument's fault, checked before reading


# --- writers -------------------------------------------------------------------------------

def track(n: int = 240, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    time = 0.25 + np.arange(n) / 120.0
    points = rng.uniform(-500.0, 500.0, (n, 3))
    points[[k for k in (1, 5, 6, 100) if k < n]] = np.nan  # gaps: 4 in a long track
    return time, points


@pytest.mark.parametrize("units", ["Meters", "Centimeters", "Millimeters"])
@pytest.mark.parametrize("rigid_body", [True, False])
def test_motive_round_trip(tmp_path: Path, units: str, rigid_body: bool) -> None:
    time, points = track()
    start = utc(2026, 12, 16, 17, 5, 0, ms=123) + 0.0004  # written to the ms
    others = {"base": points[:, ::-1] + 1.0}
    path = tmp_path / "take.csv"
    write_motive(path, time, points, body="tip", start_utc=start, utc_offset_h=-5.0,
                 rate_hz=120.0, units=units, rigid_body=rigid_body, others=others)
    assert "Capture Start Time,2026-12-16 12.05.00.123 PM," in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["take.csv"]  # no temporary file left
    for name, expected in (("tip", points), ("base", others["base"])):
        with pytest.warns(InstrumentWarning, match=r"4 of 240 frames"):
            log = read_mocap(path, body=name, utc_offset_h=-5.0)
        assert log.absolute and log.rate_hz == 120.0 and log.body == name
        np.testing.assert_allclose(log.time, time + round(start, 3), rtol=0, atol=1e-6)
        assert round((log.time[0] - time[0]) * 1000) == round(start * 1000)
        np.testing.assert_allclose(log.points, expected, rtol=0, atol=1e-6)
    if rigid_body:  # its markers are there too, and do not make the choice ambiguous
        refused(path, r"2 rigid bodies or markers; choose one with body NAME: tip, "
                      r"base$")
        with pytest.warns(InstrumentWarning):
            marker = read_mocap(path, body="tip:Marker1", utc_offset_h=-5.0)
        np.testing.assert_allclose(marker.points, points + [20.0, 0.0, 0.0], atol=1e-6)


def test_motive_writer_clock_and_options(tmp_path: Path) -> None:
    time, points = track(10)
    path = tmp_path / "take.csv"
    write_motive(path, time, points, start_utc=utc(2026, 12, 16, 5, 30, 0), utc_offset_h=-5.5,
                 rate_hz=120.0, version="1.21")
    text = path.read_bytes().decode("utf-8")  # as written: Windows line endings
    assert text.startswith("Format Version,1.21,Take Name,take,")
    assert "Capture Start Time,2026-12-16 12.00.00.000 AM," in text
    assert "\r\n\r\n,Type,Rigid Body," in text and "Mean Marker Error" in text
    with pytest.warns(InstrumentWarning):
        log = read_mocap(path, utc_offset_h=-5.5)  # one rigid body: no --mocap-body needed
    assert log.body == "tip" and log.time[0] == pytest.approx(utc(2026, 12, 16, 5, 30, 0)
                                                              + time[0], abs=1e-6)
    write_motive(path, time, points, start_utc=None, rate_hz=120.0)  # replaces the file
    assert "Capture Start Time" not in path.read_text()
    with pytest.warns(InstrumentWarning):
        log = read_mocap(path)
    assert not log.absolute
    np.testing.assert_allclose(log.time, time, rtol=0, atol=1e-6)


def test_vicon_round_trip(tmp_path: Path) -> None:
    time, points = track(300)
    time = 2.0 + np.arange(300) / 100.0
    path = tmp_path / "trial.csv"
    write_vicon(path, time, points, marker="Robot:Tip", rate_hz=100.0)
    assert [p.name for p in tmp_path.iterdir()] == ["trial.csv"]
    with pytest.warns(InstrumentWarning, match=r"4 of 300 frames where 'Robot:Tip'"):
        log = read_mocap(path, body="Tip")
    assert not log.absolute and log.rate_hz == 100.0
    np.testing.assert_allclose(log.time, time - time[0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.points, points, rtol=0, atol=1e-6)


def test_writers_refuse_bad_arguments(tmp_path: Path) -> None:
    time, points = track(5)
    path = tmp_path / "x.csv"
    with pytest.raises(ArgumentError, match="units"):
        write_motive(path, time, points, start_utc=None, rate_hz=120.0, units="Inches")
    with pytest.raises(ArgumentError, match="version"):
        write_motive(path, time, points, start_utc=None, rate_hz=120.0, version="1.1")
    with pytest.raises(ArgumentError, match="points_mm"):
        write_motive(path, time, points[:, :2], start_utc=None, rate_hz=120.0)
    with pytest.raises(ArgumentError, match="time_s"):
        write_vicon(path, time[::-1], points, rate_hz=120.0)
    with pytest.raises(ArgumentError, match="frame grid"):
        write_vicon(path, time + 0.001, points, rate_hz=120.0)
    with pytest.raises(ArgumentError, match="others"):
        write_motive(path, time, points, start_utc=None, rate_hz=120.0,
                     others={"tip": points})
    assert not path.exists() and list(tmp_path.iterdir()) == []
