"""Motion-capture exports of a tracked tip, read into a ``TipLog`` (and written, for the
simulator and the tests).

``read_mocap`` tells the format from the content, never from the file's suffix, and reads
one tracked point: positions in mm in the tracker's frame, a NaN row wherever the point was
not tracked (a gap: empty cells). ``body`` picks the rigid
body or marker by name; without it a file must hold exactly one candidate. Files may start
with a UTF-8 byte-order mark (Windows tools write one) and use either line ending.

OptiTrack Motive CSV export, format version 1.2x (1.2, 1.21 ... 1.24)
    Line 1 is a metadata row of key,value pairs (``Format Version,1.23,Take Name,cal1,...``);
    then a blank row and the header rows ``Type`` (``Rigid Body``, ``Rigid Body Marker``,
    ``Marker``, ...), ``Name``, ``ID``, a row naming each column's quantity (``Rotation``,
    ``Position``, ``Mean Marker Error``, ``Marker Quality``) and
    ``Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,...``; then one row per frame. A header row's label
    sits in its first or its second cell (``,Type,...`` and ``Type,,...`` both occur); the
    columns of every row line up from the third cell on. The point read is the Position
    X, Y, Z of the name chosen (a rigid body's position, or a marker's); when one name has
    several entries (a rigid body's markers appear as ``Rigid Body Marker`` and as
    ``Marker``), a rigid body is taken before a marker before a rigid body marker. Without
    ``body`` the candidates are the rigid bodies and the markers that belong to none (not
    ``<rigid body>:...``, not ``Unlabeled ...``); when there are none of those, every name.
    Lengths are in ``Length Units`` (Meters, the default; Centimeters; Millimeters).
    Times are ``Time (Seconds)`` from the take's start. ``Capture Start Time``
    (``2026-12-16 01.23.45.678 PM``: a 12-hour clock with AM/PM, or a 24-hour one without)
    is the capture PC's local clock: UTC = local - ``utc_offset_h`` hours (the CLI's
    ``utc_offset_h``), and the times become UTC seconds since the epoch (start +
    Time (Seconds), ``absolute``). Without a Capture Start Time they stay from the take's
    start. The rate is ``Export Frame Rate``, else ``Capture Frame Rate``, else the median
    step of the times.

Vicon Nexus CSV
    Sections (``Devices``, ``Trajectories``, ``Model Outputs``, ...) separated by blank
    lines; only ``Trajectories`` is read: the line ``Trajectories``, the frame rate (Hz), a
    name row with each marker's name (``Subject:Tip``) over the first of its columns, the
    header ``Frame,Sub Frame,X,Y,Z,X,Y,Z,...``, a units row (``,,mm,mm,mm,...``; mm, cm or
    m) and data rows up to a blank line or the end of the file. ``body`` matches the full
    name (``Robot:Tip``) or its marker part (``Tip``). Times are (Frame - first Frame) /
    rate (+ Sub Frame / rate / the number of sub-frames, when there is a Sub Frame column):
    from the first frame, not ``absolute`` (the file does not say when it was recorded).

Plain CSV
    The header ``time,x,y,z`` (any order and case, spaces around names allowed, no other
    column): seconds and mm. When every time is above 1e9 the times are UTC seconds since
    the Unix epoch (``absolute``: 1e9 s is September 2001), when none is they are seconds
    from the recording's start; a file mixing both is refused. The point has no name
    (``body`` is ""; giving one is an error).

Defects, each skipped or kept with one ``InstrumentWarning`` that names the file and counts
them: empty cells (the point not tracked) become NaN rows; a last line cut short (fewer
cells than the line before, or a cell that is not a number) is skipped; rows whose time is
missing, repeated or not after the row before are skipped. Anything else (a missing file,
not UTF-8, an unknown format, missing header rows or columns, unknown units or format
version, no data row, a point never tracked) is one ``InputError`` line naming the file and
what is wrong or valid. ``utc_offset_h`` only matters for a Motive export with a Capture
Start Time; epoch seconds in a plain CSV are UTC already.
"""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentError, InputError, argument, shorten, show
from ..io.dataset import MAX_ABS_MM
from ..io.files import atomic_write_text, describe_os_error
from . import Array, InstrumentWarning, TipLog

__all__ = ["BODY", "EPOCH_AFTER_S", "UTC_OFFSET", "read_mocap", "write_motive",
           "write_vicon"]

#: The CLI's names of ``body`` and ``utc_offset_h``, which messages use.
#: The arguments of ``read_mocap`` its messages name (the CLI shows its options instead).
BODY = argument("body", "read_mocap")
UTC_OFFSET = argument("utc_offset_h", "read_mocap")
#: Plain CSV times all above this are UTC seconds since the epoch (September 2001).
EPOCH_AFTER_S = 1e9

FORMATS = ("an OptiTrack Motive CSV export (format version 1.2x), a Vicon Nexus CSV (with a "
           "Trajectories section) or a plain CSV with the header time,x,y,z")
MOTIVE_UNITS = {"Meters": 1000.0, "Centimeters": 10.0, "Millimeters": 1.0}  # mm per unit
VICON_UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
VICON_SECTIONS = ("Devices", "Trajectories", "Model Outputs", "Segments", "Joints")
PLAIN_COLUMNS = ("time", "x", "y", "z")
_MOTIVE_VERSION = re.compile(r"1\.2\d?")
_MOTIVE_KEYS = ("Format Version", "Take Name", "Take Notes", "Capture Frame Rate",
                "Export Frame Rate", "Capture Start Time", "Capture Start Frame",
                "Total Frames in Take", "Total Exported Frames", "Rotation Type",
                "Length Units", "Coordinate Space")
# Which entry of a name shared by several is the point: lower first.
_RANK = {"Rigid Body": 0, "Marker": 1, "Rigid Body Marker": 2}
_CLOCK = re.compile(r"(\d{4})-(\d{1,2})-(\d{1,2})[ T](\d{1,2})[.:](\d{2})[.:](\d{2})"
                    r"(?:[.,](\d{1,6}))?(?:\s*([AaPp])\.?[Mm]\.?)?")
_UTC_RANGE = (-14.0, 14.0)  # a time zone, hours from UTC (as the CLI checks)


@dataclass
class _Row:
    """One CSV record and the (last) line it ends on."""

    line: int
    cells: list[str]

    def cell(self, i: int) -> str:
        return self.cells[i].strip() if i < len(self.cells) else ""

    @property
    def blank(self) -> bool:
        return not any(c.strip() for c in self.cells)

    def echo(self, limit: int = 80) -> str:
        return show(",".join(self.cells), limit)


@dataclass
class _Parsed:
    time: Array
    points: Array
    body: str
    rate_hz: float
    absolute: bool


def read_mocap(path: str | Path, *, body: str | None = None,
               utc_offset_h: float = 0.0) -> TipLog:
    """Read one tracked point from a motion-capture export (the format from the content).

    ``body`` names the rigid body or marker (a Vicon marker also by its part after the
    subject, ``Tip`` for ``Robot:Tip``); ``utc_offset_h`` is the capture PC's zone (local =
    UTC + offset) for a Motive export's Capture Start Time. Formats, time rules (a plain
    CSV's times are UTC epoch seconds when every one is above 1e9, else seconds from its
    start), units and defects: see the module's docstring. Raises ``InputError`` (one line,
    naming the file); warns ``InstrumentWarning`` for each kind of defect skipped or kept.
    """
    path = Path(path)
    if (isinstance(utc_offset_h, bool) or not isinstance(utc_offset_h, int | float)
            or not _UTC_RANGE[0] <= utc_offset_h <= _UTC_RANGE[1]):
        raise InputError(f"{UTC_OFFSET} {show(utc_offset_h)}: expected hours from "
                         f"{_UTC_RANGE[0]:+g} to {_UTC_RANGE[1]:+g} (the capture PC's zone: "
                         "local time = UTC + offset)")
    chosen = body.strip() if body is not None and body.strip() else None
    rows = _read_rows(path)
    notes: list[str] = []
    kind = _detect(rows)
    if kind == "motive":
        parsed = _motive(path, rows, chosen, float(utc_offset_h), notes)
    elif kind == "vicon":
        parsed = _vicon(path, rows, chosen, notes)
    elif kind == "plain":
        parsed = _plain(path, rows, chosen, notes)
    else:
        first = next((r for r in rows if not r.blank), None)
        if first is None:
            raise InputError(f"{path}: empty file; expected {FORMATS}")
        raise InputError(f"{path}: not a motion-capture export read here (line {first.line}: "
                         f"{first.echo()}); expected {FORMATS}")
    for note in notes:
        warnings.warn(f"{path}: {note}", InstrumentWarning, stacklevel=2)
    return TipLog(path, parsed.time, parsed.points, parsed.body, parsed.rate_hz,
                  parsed.absolute)


# --- reading: shared ---------------------------------------------------------------------

def _read_rows(path: Path) -> list[_Row]:
    """The file's CSV records; a missing file, non-UTF-8 bytes or broken quoting is one
    line. A UTF-8 byte-order mark is dropped."""
    if not path.is_file():
        raise InputError(f"{path}: file not found" if not path.exists() else
                         f"{path}: not a file; expected a motion-capture export")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({describe_os_error(exc)})") from None
    bom = 3 if data.startswith(b"\xef\xbb\xbf") else 0
    try:
        text = data[bom:].decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start + bom}); save it as UTF-8 "
                         "CSV") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[_Row] = []
    try:
        for cells in reader:
            rows.append(_Row(reader.line_num, cells))
    except csv.Error as exc:
        raise InputError(f"{path}: line {reader.line_num}: not readable as CSV "
                         f"({shorten(str(exc), 80)})") from None
    return rows


def _detect(rows: list[_Row]) -> str | None:
    first = next((r for r in rows if not r.blank), None)
    if first is None:
        return None
    head = first.cell(0)
    if head == "Format Version":
        return "motive"
    if head in VICON_SECTIONS and all(not c.strip() for c in first.cells[1:]):
        return "vicon"
    names = {c.strip().lower() for c in first.cells}
    if "time" in names or {"x", "y", "z"} <= names:
        return "plain"
    return None


def _number(path: Path, text: str, line: int, label: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{path}: line {line}, {label}: expected a number, got "
                         f"{show(text, 40)}") from None
    if math.isinf(value):
        raise InputError(f"{path}: line {line}, {label}: expected a finite number, got "
                         f"{show(text, 40)}")
    return value


def _readable(row: _Row, cols: Sequence[int]) -> bool:
    for col in cols:
        text = row.cell(col)
        if text:
            try:
                if math.isinf(float(text)):
                    return False
            except ValueError:
                return False
    return True


def _numbers(path: Path, rows: list[_Row], cols: Sequence[int], labels: Sequence[str],
             notes: list[str], *, at_eof: bool, width: int) -> tuple[Array, list[int]]:
    """The cells ``cols`` of ``rows`` as numbers (NaN for an empty cell) and the rows' lines.

    When the rows run to the end of the file, the last one was cut short if it has fewer
    cells than the row before (than ``width``, the header's, when it is the only one) or a
    cell that is not a number: it is skipped with a note. Elsewhere such a cell is an error,
    and missing cells at the end of a row are empty."""
    if rows and at_eof:
        last = rows[-1]
        before = len(rows[-2].cells) if len(rows) > 1 else width
        if len(last.cells) < before or not _readable(last, cols):
            notes.append(f"the last line ({last.line}) is cut short: skipped")
            rows = rows[:-1]
    values = np.full((len(rows), len(cols)), np.nan)
    for i, row in enumerate(rows):
        for k, col in enumerate(cols):
            text = row.cell(col)
            if text:
                values[i, k] = _number(path, text, row.line, labels[k])
    return values, [r.line for r in rows]


def _finish(path: Path, time: Array, points: Array, lines: list[int], what: str,
            units: str, header_line: int, notes: list[str]) -> tuple[Array, Array]:
    """Rows in time order with their points (mm): rows without a time or not after the row
    before skipped, a row with any coordinate missing made all NaN, each counted in a note;
    no row left, a position beyond +-MAX_ABS_MM or a point never tracked is an error."""
    if len(time) == 0:
        raise InputError(f"{path}: no data rows after the header (line {header_line})")
    stamped = np.flatnonzero(np.isfinite(time))
    if not len(stamped):
        raise InputError(f"{path}: no data row has a time (lines {lines[0]} to {lines[-1]})")
    back = np.flatnonzero(np.diff(time[stamped]) < 0)
    if len(back):  # a clock that runs back cannot be put on the run's
        i, j = stamped[back[0]], stamped[back[0] + 1]
        raise InputError(f"{path}: line {lines[j]}: the time {time[j]:g} s is before line "
                         f"{lines[i]}'s {time[i]:g} s; the times must not run back")
    keep = np.zeros(len(time), dtype=bool)
    keep[stamped] = np.r_[True, np.diff(time[stamped]) > 0]  # a repeated time: skipped
    if not keep.all():
        first = lines[int(np.flatnonzero(~keep)[0])]
        notes.append(f"{int((~keep).sum())} rows skipped whose time is missing or repeats the "
                     f"row before's (the first at line {first})")
    time, points = time[keep], points[keep]
    kept_lines = [line for line, k in zip(lines, keep, strict=True) if k]
    wild = np.abs(points) > MAX_ABS_MM  # False for NaN
    if wild.any():
        i, axis = (int(v) for v in np.argwhere(wild)[0])
        raise InputError(f"{path}: line {kept_lines[i]}: {what} {'xyz'[axis]} = "
                         f"{points[i, axis]:g} mm, beyond +-{MAX_ABS_MM:g} mm; check the units "
                         f"({units})")
    gap = _gaps(points)
    if gap.all():
        raise InputError(f"{path}: {what} was never tracked: all {len(gap)} frames are "
                         "empty")
    if gap.any():
        points[gap] = np.nan
        where = ", ".join(str(kept_lines[i]) for i in np.flatnonzero(gap)[:8])
        more = " ..." if gap.sum() > 8 else ""
        notes.append(f"{int(gap.sum())} of {len(gap)} frames where {what} was not tracked "
                     f"(empty or NaN cells, lines {where}{more}): kept as gaps")
    return np.ascontiguousarray(time, dtype=float), np.ascontiguousarray(points, dtype=float)


def _gaps(points: Array) -> NDArray[np.bool_]:
    """Which rows (N, 3) miss a coordinate."""
    return np.asarray(np.isnan(points).any(axis=1), dtype=bool)


def _rate_from(time: Array) -> float:
    steps = np.diff(time)
    return float(1.0 / np.median(steps)) if len(steps) else math.nan


def _positive(path: Path, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{path}: {key} {show(text, 40)}: expected a positive number (Hz)")
    return value


# --- reading: Motive ---------------------------------------------------------------------

def _motive_meta(row: _Row) -> dict[str, str]:
    """The metadata row's known keys and their values (a key's value is the next cell)."""
    meta: dict[str, str] = {}
    i = 0
    while i < len(row.cells):
        key = row.cell(i)
        if key in _MOTIVE_KEYS:
            meta.setdefault(key, row.cell(i + 1))
            i += 2
        else:
            i += 1
    return meta


def _motive_start(path: Path, text: str, utc_offset_h: float) -> float:
    """Capture Start Time (the capture PC's local clock) as UTC seconds since the epoch."""
    match = _CLOCK.fullmatch(text)
    problem = f"{path}: Capture Start Time {show(text, 60)}: expected YYYY-MM-DD " \
              "hh.mm.ss.fff AM/PM (or a 24-hour hh.mm.ss.fff without AM/PM)"
    if not match:
        raise InputError(problem)
    year, month, day, hour, minute, second = (int(g) for g in match.groups()[:6])
    fraction, half = match[7] or "", match[8]
    if half:
        if not 1 <= hour <= 12:
            raise InputError(problem)
        hour = hour % 12 + (12 if half.upper() == "P" else 0)
    try:
        local = datetime(year, month, day, hour, minute, second, tzinfo=UTC).timestamp()
    except ValueError:
        raise InputError(problem) from None
    sub = int(fraction) / 10 ** len(fraction) if fraction else 0.0
    return local + sub - utc_offset_h * 3600.0


def _motive(path: Path, rows: list[_Row], body: str | None, utc_offset_h: float,
            notes: list[str]) -> _Parsed:
    start_i = next(i for i, r in enumerate(rows) if not r.blank)
    meta = _motive_meta(rows[start_i])
    version = meta.get("Format Version", "")
    if not _MOTIVE_VERSION.fullmatch(version):
        raise InputError(f"{path}: Motive CSV format version {show(version, 20)}; this reads "
                         "format versions 1.2x (1.2, 1.21, 1.22, 1.23, 1.24): export again "
                         "with one of those")
    units = meta.get("Length Units") or "Meters"
    factor = next((f for u, f in MOTIVE_UNITS.items() if u.lower() == units.lower()), None)
    if factor is None:
        raise InputError(f"{path}: Length Units {show(units, 40)}: unknown; valid: "
                         f"{', '.join(MOTIVE_UNITS)}")
    labelled: dict[str, _Row] = {}
    quantity: _Row | None = None
    frame: _Row | None = None
    data_i = len(rows)
    for i in range(start_i + 1, len(rows)):
        row = rows[i]
        if row.blank:
            continue
        label = row.cell(0) or row.cell(1)
        if label == "Frame":
            frame, data_i = row, i + 1
            break
        if label in ("Type", "Name", "ID"):
            labelled.setdefault(label, row)
        elif not label and any(c.strip() in ("Position", "Rotation") for c in row.cells[2:]):
            quantity = quantity or row
        elif _readable(row, [0]) and label:
            break  # a data row before the Frame header
    for label, got in (("Name", labelled.get("Name")), ("Position/Rotation", quantity),
                       ("Frame,Time (Seconds),X,Y,Z,...", frame)):
        if got is None:
            raise InputError(f"{path}: no {label!r} header row; a Motive export has the rows "
                             "Type, Name, ID, Position/Rotation and Frame,Time (Seconds),... "
                             "after the metadata row")
    assert frame is not None and quantity is not None
    names, types, ids = labelled["Name"], labelled.get("Type"), labelled.get("ID")
    time_col = next((j for j, c in enumerate(frame.cells) if c.strip() == "Time (Seconds)"),
                    None)
    if time_col is None:
        raise InputError(f"{path}: line {frame.line}: no 'Time (Seconds)' column; expected "
                         "Frame,Time (Seconds),X,Y,Z,...")
    # every (type, name, id) with its Position X, Y, Z columns
    axes: dict[tuple[str, str, str], dict[str, int]] = {}
    for j in range(2, max(len(names.cells), len(frame.cells))):
        name, axis = names.cell(j), frame.cell(j)
        if name and quantity.cell(j) == "Position" and axis in ("X", "Y", "Z"):
            key = (types.cell(j) if types else "", name, ids.cell(j) if ids else "")
            axes.setdefault(key, {}).setdefault(axis, j)
    by_name: dict[str, list[tuple[str, str, str]]] = {}
    for key, cols in axes.items():
        if len(cols) == 3:
            by_name.setdefault(key[1], []).append(key)
    if not by_name:
        raise InputError(f"{path}: no rigid body or marker has Position X, Y, Z columns "
                         f"(header rows at lines {names.line} to {frame.line})")
    if body is None:
        rigid = [n for n, keys in by_name.items() if any(k[0] == "Rigid Body" for k in keys)]
        loose = [n for n, keys in by_name.items()
                 if n not in rigid and any(k[0] == "Marker" for k in keys)
                 and not n.startswith("Unlabeled") and not any(n.startswith(r + ":")
                                                               for r in rigid)]
        candidates = rigid + loose or list(by_name)
        if len(candidates) > 1:
            raise InputError(f"{path}: {len(candidates)} rigid bodies or markers; choose one "
                             f"with {BODY} NAME: {shorten(', '.join(candidates))}")
        body = candidates[0]
    elif body not in by_name:
        raise InputError(f"{path}: {BODY} {show(body, 60)}: no rigid body or marker of "
                         f"that name; valid: {shorten(', '.join(by_name))}")
    keys = by_name[body]
    rank = min(_RANK.get(k[0], 3) for k in keys)
    best = [k for k in keys if _RANK.get(k[0], 3) == rank]
    if len(best) > 1:
        raise InputError(f"{path}: {BODY} {show(body, 60)}: {len(best)} "
                         f"{best[0][0] or 'entries'} of that name (IDs "
                         f"{shorten(', '.join(k[2] for k in best), 60)}); rename one in Motive")
    xyz = [axes[best[0]][a] for a in ("X", "Y", "Z")]
    what = show(body, 60)
    data = [r for r in rows[data_i:] if not r.blank]
    values, lines = _numbers(path, data, [time_col, *xyz],
                             ["Time (Seconds)", *(f"{what} Position {a}" for a in "XYZ")],
                             notes, at_eof=True, width=len(frame.cells))
    time, points = _finish(path, values[:, 0], values[:, 1:] * factor, lines, what,
                           f"Length Units {units}", frame.line, notes)
    rate = math.nan
    for rate_key in ("Export Frame Rate", "Capture Frame Rate"):
        if meta.get(rate_key):
            rate = _positive(path, rate_key, meta[rate_key])
            break
    else:
        rate = _rate_from(time)
    start = meta.get("Capture Start Time")
    if start:
        time = time + _motive_start(path, start, utc_offset_h)
    return _Parsed(time, points, body, rate, bool(start))


# --- reading: Vicon Nexus ----------------------------------------------------------------

def _vicon(path: Path, rows: list[_Row], body: str | None, notes: list[str]) -> _Parsed:
    sections = [(i, r.cell(0)) for i, r in enumerate(rows)
                if r.cell(0) in VICON_SECTIONS and all(not c.strip() for c in r.cells[1:])]
    start = next((i for i, name in sections if name == "Trajectories"), None)
    if start is None:
        raise InputError(f"{path}: a Vicon Nexus CSV without a Trajectories section (it has "
                         f"{', '.join(dict.fromkeys(n for _, n in sections))}); export the "
                         "marker trajectories")
    head = rows[start + 1:start + 5]
    section_line = rows[start].line
    if len(head) < 4 or any(r.blank for r in head):
        raise InputError(f"{path}: the Trajectories section (line {section_line}) ends before "
                         "its header: expected the frame rate, the marker names, "
                         "Frame,Sub Frame,X,Y,Z,... and the units")
    rate_row, names, header, units_row = head
    rate = _positive(path, f"line {rate_row.line}: the Trajectories frame rate",
                     rate_row.cell(0))
    if header.cell(0) != "Frame":
        raise InputError(f"{path}: line {header.line}: expected the header Frame,Sub Frame,"
                         f"X,Y,Z,... of the Trajectories section, got {header.echo()}")
    if units_row.cell(0) or units_row.cell(1):
        raise InputError(f"{path}: line {units_row.line}: expected the units row ,,mm,mm,mm,"
                         f"... of the Trajectories section, got {units_row.echo()}")
    starts = [j for j in range(2, len(names.cells)) if names.cell(j)]
    markers: dict[str, list[int]] = {}
    for k, j in enumerate(starts):
        end = starts[k + 1] if k + 1 < len(starts) else max(len(header.cells), j + 3)
        span = {header.cell(c): c for c in range(end - 1, j - 1, -1)}  # first of each wins
        if all(a in span for a in "XYZ"):
            markers.setdefault(names.cell(j), [span[a] for a in "XYZ"])
    if not markers:
        raise InputError(f"{path}: line {names.line}: no marker with X, Y, Z columns in the "
                         "Trajectories section")
    if body is None:
        if len(markers) > 1:
            raise InputError(f"{path}: {len(markers)} markers; choose one with {BODY} "
                             f"NAME: {shorten(', '.join(markers))}")
        name = next(iter(markers))
    elif body in markers:
        name = body
    else:
        matches = [m for m in markers if m.rsplit(":", 1)[-1] == body]
        if len(matches) != 1:
            problem = (f"{len(matches)} markers end in it ({shorten(', '.join(matches))}); "
                       "give the full Subject:Marker" if matches else
                       f"no marker of that name; valid: {shorten(', '.join(markers))}")
            raise InputError(f"{path}: {BODY} {show(body, 60)}: {problem}")
        name = matches[0]
    xyz = markers[name]
    factors = []
    for axis, col in zip("XYZ", xyz, strict=True):
        unit = units_row.cell(col)
        if unit.lower() not in VICON_UNITS:
            raise InputError(f"{path}: line {units_row.line}: unit {show(unit, 20)} of "
                             f"{show(name, 60)} {axis}; expected mm (or cm, m)")
        factors.append(VICON_UNITS[unit.lower()])
    data: list[_Row] = []
    at_eof = True
    for row in rows[start + 5:]:
        if row.blank or (row.cell(0) in VICON_SECTIONS and not any(
                c.strip() for c in row.cells[1:])):
            at_eof = False
            break
        data.append(row)
    has_sub = header.cell(1) == "Sub Frame"
    cols = [0, 1, *xyz] if has_sub else [0, 0, *xyz]
    what = show(name, 60)
    values, lines = _numbers(path, data, cols, ["Frame", "Sub Frame",
                                                *(f"{what} {a}" for a in "XYZ")],
                             notes, at_eof=at_eof, width=len(header.cells))
    frames = values[:, 0]
    known = frames[~np.isnan(frames)]
    first = known[0] if len(known) else 0.0
    time = (frames - first) / rate
    if has_sub and np.isfinite(values[:, 1]).any():
        subs = float(np.nanmax(values[:, 1])) + 1.0
        time = time + np.where(np.isnan(values[:, 1]), 0.0, values[:, 1]) / rate / subs
    points = values[:, 2:] * np.array(factors)
    time, points = _finish(path, time, points, lines, what,
                           f"units row {units_row.cell(xyz[0])}", header.line, notes)
    return _Parsed(time, points, name, rate, False)


# --- reading: plain CSV ------------------------------------------------------------------

def _plain(path: Path, rows: list[_Row], body: str | None, notes: list[str]) -> _Parsed:
    if body is not None:
        raise InputError(f"{path}: {BODY} {show(body, 60)}: a plain time,x,y,z CSV holds "
                         f"one unnamed point; leave {BODY} out")
    header_i = next(i for i, r in enumerate(rows) if not r.blank)
    header = rows[header_i]
    names = [c.strip().lower() for c in header.cells]
    expected = ", ".join(PLAIN_COLUMNS)
    for name in names:
        if names.count(name) > 1:
            raise InputError(f"{path}: column {show(name, 40)} appears twice; expected "
                             f"{expected} once each")
    for name in PLAIN_COLUMNS:
        if name not in names:
            raise InputError(f"{path}: missing column {name!r}; expected {expected} (s, mm)")
    for cell, name in zip(header.cells, names, strict=True):
        if name not in PLAIN_COLUMNS:
            raise InputError(f"{path}: unknown column {show(cell.strip(), 40)}; expected only "
                             f"{expected} (s, mm)")
    cols = [names.index(n) for n in PLAIN_COLUMNS]
    data = [r for r in rows[header_i + 1:] if not r.blank]
    values, lines = _numbers(path, data, cols, [repr(n) for n in PLAIN_COLUMNS], notes,
                             at_eof=True, width=len(header.cells))
    time, points = _finish(path, values[:, 0], values[:, 1:], lines, "the point",
                           "a plain CSV is in mm", header.line, notes)
    epoch = time > EPOCH_AFTER_S
    if epoch.any() and not epoch.all():
        raise InputError(f"{path}: column 'time' mixes epoch seconds (above {EPOCH_AFTER_S:g}) "
                         "and seconds from the start; expected one or the other")
    return _Parsed(time, points, "", _rate_from(time), bool(epoch.all()))


# --- writing -----------------------------------------------------------------------------

def _series(time_s: ArrayLike, points_mm: ArrayLike, label: str = "points_mm"
            ) -> tuple[Array, Array]:
    time = np.asarray(time_s, dtype=float)
    points = np.asarray(points_mm, dtype=float)
    if time.ndim != 1 or len(time) == 0:
        raise ArgumentError("time_s", f"expected a non-empty 1-D array of seconds, got shape "
                            f"{time.shape}")
    if not np.isfinite(time).all() or np.any(np.diff(time) <= 0):
        raise ArgumentError("time_s", "expected finite, increasing times")
    if points.shape != (len(time), 3):
        raise ArgumentError(label, f"expected shape ({len(time)}, 3), got {points.shape}")
    if np.isinf(points).any():
        raise ArgumentError(label, "expected finite values, or NaN where not tracked")
    return time, points


def _line(cells: Sequence[str]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\r\n").writerow(cells)
    return out.getvalue()


def _cells(values: Array, decimals: Sequence[int]) -> list[list[str]]:
    """Rows of formatted numbers, an empty cell for NaN."""
    return [["" if math.isnan(v) else f"{v:.{d}f}" for v, d in zip(row, decimals, strict=True)]
            for row in values.tolist()]


def _motive_clock(utc: float, utc_offset_h: float) -> str:
    """UTC seconds as Motive's Capture Start Time in zone UTC+offset, to the ms."""
    ms = round((utc + utc_offset_h * 3600.0) * 1000.0)
    clock = datetime.fromtimestamp(ms // 1000, tz=UTC)
    half = "PM" if clock.hour >= 12 else "AM"
    return (f"{clock:%Y-%m-%d} {clock.hour % 12 or 12:02d}.{clock:%M.%S}.{ms % 1000:03d} "
            f"{half}")


#: Offsets (mm) of the three markers write_motive gives each rigid body (identity rotation).
_MARKER_OFFSETS = ((20.0, 0.0, 0.0), (0.0, 20.0, 0.0), (-15.0, -15.0, 5.0))


def write_motive(path: str | Path, time_s: ArrayLike, points_mm: ArrayLike, *,
                 body: str = "tip", start_utc: float | None, utc_offset_h: float = 0.0,
                 rate_hz: float, units: str = "Meters", rigid_body: bool = True,
                 version: str = "1.23", others: Mapping[str, ArrayLike] | None = None
                 ) -> None:
    """Write an OptiTrack Motive CSV export (as Motive 2.x/3.x write format 1.23) atomically.

    ``time_s`` (N,) from the take's start; ``points_mm`` (N, 3) mm, NaN rows are gaps
    (empty cells); ``start_utc`` the take's start as UTC epoch seconds, written as the
    Capture Start Time in the local clock of zone UTC+``utc_offset_h`` with AM/PM (to the
    ms), or None for no start time. ``rigid_body``: each point is a rigid body (identity
    quaternion, position, Mean Marker Error, and three markers as Rigid Body Marker and
    Marker columns), else a labelled marker. ``others`` maps further names to (N, 3) points,
    written the same way, after ``body``. Positions are in ``units`` (Meters, Centimeters,
    Millimeters) to 1e-6 mm, times to 1 us."""
    time, points = _series(time_s, points_mm)
    if body in (others or {}):
        raise ArgumentError("others", f"holds {show(body, 60)}, the name of body")
    tracked = {body: points}
    for name, pts in (others or {}).items():
        tracked[name] = _series(time, pts, f"others[{show(name, 60)}]")[1]
    for name in tracked:
        if not name.strip() or name != name.strip() or any(c in name for c in "\r\n"):
            raise ArgumentError("body", f"{show(name, 60)}: expected a non-empty name on one "
                                "line without surrounding spaces")
    if units not in MOTIVE_UNITS:
        raise ArgumentError("units", f"{show(units, 40)}: valid: {', '.join(MOTIVE_UNITS)}")
    if not _MOTIVE_VERSION.fullmatch(version):
        raise ArgumentError("version", f"{show(version, 20)}: expected a 1.2x format version")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ArgumentError("rate_hz", f"expected a positive frame rate, got {rate_hz!r}")
    if start_utc is not None and not math.isfinite(start_utc):
        raise ArgumentError("start_utc", f"expected UTC epoch seconds, got {start_utc!r}")
    if not _UTC_RANGE[0] <= utc_offset_h <= _UTC_RANGE[1]:
        raise ArgumentError("utc_offset_h", f"expected hours from {_UTC_RANGE[0]:+g} to "
                            f"{_UTC_RANGE[1]:+g}, got {utc_offset_h!r}")
    factor = MOTIVE_UNITS[units]
    places = 6 + round(math.log10(factor))  # 1e-6 mm
    n = len(time)
    frames = np.rint(time * rate_hz).astype(np.int64)
    meta = ["Format Version", version, "Take Name", Path(path).stem, "Take Notes", "",
            "Capture Frame Rate", f"{rate_hz:.6f}", "Export Frame Rate", f"{rate_hz:.6f}"]
    if start_utc is not None:
        meta += ["Capture Start Time", _motive_clock(start_utc, utc_offset_h)]
    meta += ["Capture Start Frame", str(int(frames[0])), "Total Frames in Take", str(n),
             "Total Exported Frames", str(n), "Rotation Type", "Quaternion", "Length Units",
             units, "Coordinate Space", "Global"]
    # columns: (type, name, id, quantity, axis, values (N,), decimals)
    columns: list[tuple[str, str, str, str, str, Array, int]] = []
    loose: list[tuple[str, str, Array]] = []  # markers: name, id, points in units
    for number, (name, pts) in enumerate(tracked.items(), start=1):
        gap = _gaps(pts)
        here = np.where(gap[:, None], np.nan, pts) / factor
        if not rigid_body:
            loose.append((name, str(number), here))
            continue
        quat = np.where(gap[:, None], np.nan, np.array([0.0, 0.0, 0.0, 1.0]))
        for axis, col in zip("XYZW", quat.T, strict=True):
            columns.append(("Rigid Body", name, str(number), "Rotation", axis, col, 6))
        for axis, col in zip("XYZ", here.T, strict=True):
            columns.append(("Rigid Body", name, str(number), "Position", axis, col, places))
        error = np.where(gap, np.nan, 0.1 / factor)
        columns.append(("Rigid Body", name, str(number), "Mean Marker Error", "", error,
                        places))
        for k, offset in enumerate(_MARKER_OFFSETS, start=1):
            marker, ident = f"{name}:Marker{k}", f"{number}:{k}"
            at = here + np.array(offset) / factor
            for axis, col in zip("XYZ", at.T, strict=True):
                columns.append(("Rigid Body Marker", marker, ident, "Position", axis, col,
                                places))
            columns.append(("Rigid Body Marker", marker, ident, "Marker Quality", "",
                            np.where(gap, np.nan, 1.0), 6))
            loose.append((marker, ident, at))
    for name, ident, at in loose:
        for axis, col in zip("XYZ", at.T, strict=True):
            columns.append(("Marker", name, ident, "Position", axis, col, places))
    header = [_line(["", label, *(str(c[i]) for c in columns)])
              for i, label in ((0, "Type"), (1, "Name"), (2, "ID"))]
    header.append(_line(["", "", *(c[3] for c in columns)]))
    header.append(_line(["Frame", "Time (Seconds)", *(c[4] for c in columns)]))
    table = np.column_stack([c[5] for c in columns])
    body_rows = _cells(table, [c[6] for c in columns])
    lines = [_line([str(f), f"{t:.6f}", *cells])
             for f, t, cells in zip(frames.tolist(), time.tolist(), body_rows, strict=True)]
    atomic_write_text(path, "".join([_line(meta), "\r\n", *header, *lines]))


def write_vicon(path: str | Path, time_s: ArrayLike, points_mm: ArrayLike, *,
                marker: str = "Robot:Tip", rate_hz: float) -> None:
    """Write a Vicon Nexus CSV with one marker's Trajectories section, atomically.

    ``time_s`` (N,) must lie on the frame grid of ``rate_hz`` (frame = time * rate, the
    first written as frame time_s[0] * rate + 1, as Nexus counts); ``points_mm`` (N, 3) mm
    to 1e-6 mm, NaN rows are gaps (empty cells). The reader gives times from the first
    frame: time_s - time_s[0]."""
    time, points = _series(time_s, points_mm)
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ArgumentError("rate_hz", f"expected a positive frame rate, got {rate_hz!r}")
    if not marker.strip() or any(c in marker for c in "\r\n"):
        raise ArgumentError("marker", f"{show(marker, 60)}: expected a name on one line")
    ticks = time * rate_hz
    frames = np.rint(ticks).astype(np.int64)
    if np.any(np.abs(ticks - frames) > 1e-6):
        raise ArgumentError("time_s", f"expected times on the frame grid of {rate_hz:g} Hz "
                            "(a Nexus CSV has frame numbers only)")
    frames = frames + 1
    gap = _gaps(points)
    points = np.where(gap[:, None], np.nan, points)
    body_rows = _cells(points, [6, 6, 6])
    text = "".join([_line(["Trajectories"]), _line([f"{rate_hz:.10g}"]),
                    _line(["", "", marker, "", ""]), _line(["Frame", "Sub Frame", "X", "Y", "Z"]),
                    _line(["", "", "mm", "mm", "mm"]),
                    *(_line([str(f), "0", *cells])
                      for f, cells in zip(frames.tolist(), body_rows, strict=True)), "\r\n"])
    atomic_write_text(path, text)
