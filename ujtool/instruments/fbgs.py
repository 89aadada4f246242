"""FBGS Illumisense shape logs: read into a ``ShapeLog``, and written (simulator, tests).

**The format.** One line per sample, TAB-separated (a trailing TAB and CRLF endings are
allowed)::

    date  time  sample  C
      C times:  channel  G  e1 e2 e3 e4  G wavelengths [nm]  G powers
      per sensor k:  'Curvature [1/cm]'  G curvatures  'Curvature angle [rad]'  G angles
                     'Shape x [cm]'  P  P values  'Shape y [cm]'  P  P values
                     'Shape z [cm]'  P  P values

``date`` is ``YYYY/MM/DD`` and ``time`` ``HH:MM:SS`` (whole seconds) on the FBGS computer's
clock; ``sample`` the interrogator's sample number; each sensor has 4 channels (sensor
``k``'s curvature blocks hold as many values as its first channel, ``4 k``, has gratings;
a block that does not end where that count says is found by its label instead). Shape
points are 1 mm apart along the fibre from 0 mm, in cm in the sensor's frame; the reader
returns them in mm (float32). The TCP stream of the software carries the same line.

**Times.** The clock stamps only whole seconds; the time within a second comes from the
sample numbers at the sampling rate ``R``: ``t = t0 + (sample - first sample) / R``, so
the times are strictly increasing. Each stamp says ``second <= t < second + 1``; what
matters are each second's first and last samples. ``R`` given (``rate_hz``): ``t0``
is the middle of the interval those bounds allow. ``R`` not given: the median count of
samples per whole second over the seconds fully inside the log (crossings of a second
between two samples are taken at their middle), at least 2 of them; when that rate meets
every bound, ``t0`` is again the middle of the interval; when it does not (the
interrogator's rate beats against the clock's seconds), the times of the first and last
samples are the centre of the region the bounds allow for a straight line (a small linear
program), which fixes the phase far better than one sample period; when no straight line
meets them (jittery or stepped stamps), a least-squares line through the crossings (those
beyond 0.5 s left out). For an interrogator locked to a whole rate the phase is known to
half a sample period, the most whole-second stamps tell. Every sample's time is then
checked against its own stamp: more than 1 s outside its second (a wrong
``rate_hz``, a clock that stepped) is an ``InputError`` naming the rate the log shows,
more than 0.1 s a warning. The stamps are read as UTC minus ``utc_offset_h`` hours (the
zone of the FBGS computer's clock).

**Defects** are skipped with one ``InstrumentWarning`` per kind, counting them and naming
the first lines: a last line cut short (when the software was stopped); samples with a
non-zero error status in a channel of the chosen sensor; malformed lines in the middle;
repeated or non-increasing sample numbers; more than two lines before the first sample
(one header line, or a partial line where the recording started mid-stream, is normal
and silent). A file with no valid sample, or whose lines are not this layout, is one
``InputError`` line naming the file and what was expected.

**Speed.** The layout (the columns of the labels, the counts and the values) is taken from
the first sample lines; every line with that many fields (counted on the bytes, no copy)
is parsed in bulk by numpy's C parser (``loadtxt``, one structured row per line: date,
time, labels, counts, error statuses and the chosen sensor's values), a 16 MB block at a
time, and checked column-wise; a block the parser refuses is bisected, and only the odd
lines go through the per-line parser, which knows every layout. A 10-minute 100 Hz log
(60,000 lines of 2,400 fields, 1.2 GB) reads in about 10 s on two 2 GHz-class cores, most
of it converting the 126 million numbers; the points are float32 (500 MB there).
"""

from __future__ import annotations

import datetime
import io
import math
import re
import warnings
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache, lru_cache
from itertools import repeat
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentError, InputError, argument, shorten, show
from ..io.files import atomic_path, describe_os_error
from . import InstrumentWarning, ShapeLog

#: The arguments of ``read_fbgs`` its messages name (the CLI shows its options instead).
RATE = argument("rate_hz", "read_fbgs")
SENSOR = argument("sensor", "read_fbgs")
UTC_OFFSET = argument("utc_offset_h", "read_fbgs")

Array = NDArray[np.float64]

KAPPA = "Curvature [1/cm]"
PHI = "Curvature angle [rad]"
SHAPE = ("Shape x [cm]", "Shape y [cm]", "Shape z [cm]")
#: Arc length between shape points, mm.
SPACING_MM = 1.0
#: Channels per sensor.
CHANNELS = 4
#: A sample's time this far from its whole-second stamp is an error, s ...
CLOCK_ERROR_S = 1.0
#: ... and this far a warning.
CLOCK_WARN_S = 0.1
#: Lines before the first sample that pass silently (a header, a partial first line).
QUIET_PREAMBLE = 2

_EXPECTED = ("expected an FBGS Illumisense shape log: TAB-separated lines of date "
             "(YYYY/MM/DD), time (HH:MM:SS), sample, channels, the channels' blocks and per "
             f"sensor {KAPPA!r}, {PHI!r} and {SHAPE[0]!r}/y/z blocks")
_BLOCK = 16 << 20  # bytes read at a time
_LONGEST_LINE = 64 << 20  # a "line" longer than this is not text of this format
_SEARCH_LINES = 1000  # non-blank lines searched for the first sample
_LAYOUT_VOTES = 8  # sample lines whose layouts vote for the one parsed in bulk
_DATE = re.compile(r"\s*(\d{4})/(\d{1,2})/(\d{1,2})\s*")
_TIME = re.compile(r"\s*(\d{1,2}):(\d{2}):(\d{2})\s*")
_SHOWN_LINES = 5  # first line numbers named in a warning

__all__ = ["read_fbgs", "write_fbgs"]


# ---------------------------------------------------------------------------------------
# The per-line parser: the structure of any line of the format.


class _Bad(Exception):
    """A line that is not a sample of the format; ``depth`` is the field reached."""

    def __init__(self, reason: str, depth: int) -> None:
        super().__init__(reason)
        self.reason, self.depth = reason, depth


@dataclass(frozen=True)
class _Sensor:
    labels: tuple[int, int, int, int, int]  # columns of KAPPA, PHI and the three SHAPE labels
    points: int  # P

    def first(self, axis: int) -> int:
        """Column of the first value of ``axis`` (0, 1, 2 for x, y, z)."""
        return self.labels[2 + axis] + 2


@dataclass(frozen=True)
class _Layout:
    fields: int  # not counting a trailing empty field
    channels: tuple[int, ...]  # column of each channel's number
    sensors: tuple[_Sensor, ...]

    def errors(self, k: int) -> list[int]:
        """Columns of the error statuses of sensor ``k``'s channels (0-based ``k``)."""
        return [c + 2 + e for c in self.channels[CHANNELS * k: CHANNELS * (k + 1)]
                for e in range(4)]


def _field(fields: list[str], i: int, n: int) -> str:
    return shorten(fields[i], 40) if i < n else ""


def _int(fields: list[str], i: int, n: int, what: str, low: int = 0,
         high: int = 1 << 53) -> int:
    if i >= n:
        raise _Bad(f"cut short: ends after {n} fields, where {what} was due", i)
    try:
        value = int(fields[i])
    except ValueError:
        raise _Bad(f"field {i + 1} is {_field(fields, i, n)!r}, expected {what}", i) from None
    if not low <= value <= high:
        raise _Bad(f"field {i + 1} is {value}, expected {what} ({low} to {high})", i)
    return value


def _label(fields: list[str], i: int, n: int, label: str, search: int | None = None) -> int:
    """Column of ``label``: at ``i``, else (given ``search``) the first from ``search``."""
    if i < n and fields[i] == label:
        return i
    if search is not None:
        try:
            return fields.index(label, search, n)
        except ValueError:
            pass
    if i >= n:
        raise _Bad(f"cut short: ends after {n} fields, where {label!r} was due", i)
    raise _Bad(f"field {i + 1} is {_field(fields, i, n)!r}, expected {label!r}", i)


def _walk(fields: list[str]) -> _Layout:
    """The layout of one line split at TABs (raises ``_Bad`` saying why it is not one).

    Checks what the reader relies on: date, time, sample, every count and label in its
    place, nothing after the last sensor; the values (the chosen sensor's error statuses
    and shape) are read and checked by ``_extract``."""
    n = len(fields)
    if n and not fields[-1].strip():
        n -= 1  # a trailing TAB
    if n < 1 or not _DATE.fullmatch(fields[0]):
        raise _Bad(f"field 1 is {_field(fields, 0, n)!r}, expected a date YYYY/MM/DD", 0)
    if n < 2 or not _TIME.fullmatch(fields[1]):
        raise _Bad(f"field 2 is {_field(fields, 1, n)!r}, expected a time HH:MM:SS", 1)
    _int(fields, 2, n, "a sample number", -(1 << 53))
    count = _int(fields, 3, n, "the number of channels", 1, 10_000)
    i, channels, gratings = 4, [], []
    for c in range(count):
        channels.append(i)
        _int(fields, i, n, f"channel {c + 1}'s number", -(1 << 31), 1 << 31)
        g = _int(fields, i + 1, n, f"channel {c + 1}'s number of gratings", 0, 100_000)
        gratings.append(g)
        i += 6 + 2 * g
        if i > n:
            raise _Bad(f"cut short: ends after {n} fields, inside channel {c + 1}", n)
    sensors: list[_Sensor] = []
    while i < n and fields[i] == KAPPA:
        k = len(sensors)
        g = gratings[CHANNELS * k] if CHANNELS * k < count else 0
        kappa = i
        phi = _label(fields, kappa + 1 + g, n, PHI, kappa + 1)
        g = phi - kappa - 1
        labels = [kappa, phi]
        i = _label(fields, phi + 1 + g, n, SHAPE[0], phi + 1)
        points = -1
        for label in SHAPE:
            labels.append(_label(fields, i, n, label))
            p = _int(fields, i + 1, n, f"the number of points of {label!r}", 1, 10_000_000)
            if points >= 0 and p != points:
                raise _Bad(f"sensor {k + 1}: {label!r} has {p} points, {SHAPE[0]!r} "
                           f"{points}", i + 1)
            points = p
            i += 2 + p
            if i > n:
                raise _Bad(f"cut short: ends after {n} fields, inside sensor {k + 1}'s "
                           f"{label!r}", n)
        sensors.append(_Sensor((labels[0], labels[1], labels[2], labels[3], labels[4]),
                               points))
    if not sensors:
        raise _Bad(f"field {i + 1} is {_field(fields, i, n)!r}, expected {KAPPA!r} after "
                   f"the {count} channels", i)
    if i < n:
        raise _Bad(f"{n - i} fields after the last sensor's {SHAPE[2]!r} block "
                   f"(field {i + 1} is {_field(fields, i, n)!r})", i)
    return _Layout(n, tuple(channels), tuple(sensors))


@lru_cache(maxsize=1 << 16)
def _second(date: str, time: str) -> float:
    """Seconds since the epoch of a ``date`` and ``time`` read as UTC; NaN if not one."""
    d, t = _DATE.fullmatch(date), _TIME.fullmatch(time)
    if d is None or t is None:
        return math.nan
    try:
        stamp = datetime.datetime(int(d[1]), int(d[2]), int(d[3]), int(t[1]), int(t[2]),
                                  int(t[3]), tzinfo=datetime.UTC)
    except ValueError:
        return math.nan
    return stamp.timestamp()


@dataclass
class _Sample:
    line: int
    second: float
    sample: int
    xyz: Array | None  # (P, 3) cm; None: an error status


def _extract(fields: list[str], line: int, layout: _Layout, k: int, points: int) -> _Sample:
    """Sensor ``k``'s sample on a line of ``layout`` (raises ``_Bad``)."""
    if k >= len(layout.sensors):
        raise _Bad(f"holds {len(layout.sensors)} sensors, not sensor {k + 1}", 0)
    sensor = layout.sensors[k]
    if sensor.points != points:
        raise _Bad(f"sensor {k + 1} has {sensor.points} shape points, the log's first "
                   f"sample {points}", sensor.labels[2] + 1)
    second = _second(fields[0], fields[1])
    if math.isnan(second):
        raise _Bad(f"{shorten(fields[0], 20)} {shorten(fields[1], 20)} is not a valid date "
                   "and time", 0)
    sample = int(fields[2])
    flagged = False
    for c in layout.errors(k):
        flagged |= _int(fields, c, layout.fields, "an error status (an integer)",
                        -(1 << 63), 1 << 63) != 0
    if flagged:
        return _Sample(line, second, sample, None)
    xyz = np.empty((points, 3))
    for axis in range(3):
        a = sensor.first(axis)
        try:
            xyz[:, axis] = np.asarray(fields[a: a + points], dtype=float)
            fine = bool(np.all(np.isfinite(xyz[:, axis])))
        except ValueError:
            fine = False
        if not fine:
            i = next((j for j in range(a, a + points) if not _finite(fields[j])), a)
            raise _Bad(f"field {i + 1} ({SHAPE[axis]!r} point {i - a + 1}) is "
                       f"{shorten(fields[i], 40)!r}, expected a finite number", i)
    return _Sample(line, second, sample, xyz)


def _finite(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


# ---------------------------------------------------------------------------------------
# Reading.


def _check_args(sensor: object, utc_offset_h: object, rate_hz: object) -> None:
    if isinstance(sensor, bool) or not isinstance(sensor, int | np.integer) or sensor < 1:
        raise InputError(f"{SENSOR} {show(sensor)}: expected a sensor number 1, 2, ...")
    if (isinstance(utc_offset_h, bool) or not isinstance(utc_offset_h, int | float)
            or not abs(utc_offset_h) <= 24):
        raise InputError(f"{UTC_OFFSET} {show(utc_offset_h)}: expected the hours "
                         "between -24 and 24 that the FBGS computer's clock is ahead of "
                         "UTC (2 for UTC+2)")
    if rate_hz is not None and (isinstance(rate_hz, bool) or not isinstance(
            rate_hz, int | float) or not 0 < rate_hz <= 1e6):
        raise InputError(f"{RATE} {show(rate_hz)}: expected the sampling rate in Hz, "
                         "a positive number")


def _blocks(f: io.BufferedReader, path: Path) -> Iterator[tuple[bytes, int, bool]]:
    """(a block of the file, where its whole lines end, whether it is the file's last
    line without an end)."""
    rest, first = b"", True
    while True:
        data = f.read(_BLOCK)
        if not data:
            break
        if first:
            _check_text(data, path)
            data = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
            first = False
        if rest:
            data = rest + data
        end = data.rfind(b"\n")
        if end < 0:
            if len(data) > _LONGEST_LINE:
                raise InputError(f"{path}: no line end in the first {len(data) >> 20} MB; "
                                 f"{_EXPECTED}")
            rest = data
            continue
        rest = data[end + 1:]
        yield data, end + 1, False
    if rest:
        yield rest, len(rest), True


def _check_text(data: bytes, path: Path) -> None:
    """The start of a file must be UTF-8 text (a multi-byte character cut by the end of
    the block aside)."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\x00" in data[:1 << 16]:
        raise InputError(f"{path}: a binary or UTF-16 file, not text; {_EXPECTED}")
    head = data[:1 << 20]
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as exc:
        if exc.start < len(head) - 3:
            raise InputError(f"{path}: not UTF-8 text (byte {exc.start}); "
                             f"{_EXPECTED}") from None


def _spans(data: bytes, size: int) -> tuple[list[tuple[int, int, int]], int]:
    """(index, start, end before CR LF) of every line of ``data[:size]`` that is not blank,
    and the number of lines."""
    spans = []
    pos, i = 0, 0
    while pos < size:
        end = data.find(b"\n", pos, size)
        if end < 0:
            end = size
        stop = end - 1 if end > pos and data[end - 1] == 13 else end
        if stop - pos >= 64 or data[pos:stop].strip():
            spans.append((i, pos, stop))
        pos, i = end + 1, i + 1
    return spans, i


def _split(line: bytes) -> list[str]:
    return line.decode("latin-1").split("\t")


def _count(data: bytes, start: int, stop: int) -> int:
    """Fields of a line, not counting a trailing empty one."""
    return data.count(b"\t", start, stop) + (0 if data[stop - 1] == 9 else 1)


def _decimals(line: bytes) -> int:
    last = line.rstrip(b"\t\r ").rsplit(b"\t", 1)[-1]
    return len(last) - last.index(b".") - 1 if b"." in last else 0


@dataclass
class _Rows:
    """Samples of a block in line order; ``xyz`` (n, P, 3) cm (possibly a view)."""

    lines: NDArray[np.int64]
    seconds: Array
    samples: NDArray[np.int64]
    xyz: Array


class _Reader:
    """The state of one read: the layout, the samples so far, the defects by kind."""

    def __init__(self, path: Path, sensor: int) -> None:
        self.path, self.k = path, sensor - 1
        self.bulk: _Bulk | None = None
        self.points = 0
        self.preamble: list[int] = []
        self.errors: list[int] = []
        self.bad: list[tuple[int, str]] = []
        self.cut: tuple[int, str] | None = None
        self.last_line = 0  # number of the last non-blank line
        self.previous: bytes | None = None  # the last non-blank line so far
        self.lines: list[NDArray[np.int64]] = []
        self.seconds: list[Array] = []
        self.samples: list[NDArray[np.int64]] = []
        self.xyz: NDArray[np.float32] = np.empty((0, 0, 3), np.float32)
        self.n = 0

    def start(self, first: int, data: bytes, spans: list[tuple[int, int, int]],
              size: int) -> int:
        """Find the first sample of the file among ``spans`` (lines of a block starting at
        line ``first``) and fix the layout; returns the index of its line, -1 if the block
        is blank. Lines before it are the preamble; ``size`` the file's."""
        found: list[tuple[int, _Layout, list[str]]] = []
        deepest: tuple[int, int, str] | None = None
        for seen, (i, s, e) in enumerate(spans):
            fields = _split(data[s:e])
            try:
                layout = _walk(fields)
            except _Bad as bad:
                if not found:
                    self.preamble.append(first + i)
                    if deepest is None or bad.depth > deepest[0]:
                        deepest = (bad.depth, first + i, bad.reason)
                    if seen + 1 >= _SEARCH_LINES:
                        break
                continue
            found.append((i, layout, fields))
            if len(found) >= _LAYOUT_VOTES:
                break
        if not found:
            if deepest is None:
                return -1
            raise InputError(f"{self.path}: no sample line found ({_EXPECTED}); line "
                             f"{deepest[1]}: {deepest[2]}")
        layout = Counter(lay for _, lay, _ in found).most_common(1)[0][0]
        if self.k >= len(layout.sensors):
            many = len(layout.sensors)
            raise InputError(f"{SENSOR} {self.k + 1}: {self.path} holds {many} sensor"
                             f"{_s(many)}")
        example = next(fields for _, lay, fields in found if lay == layout)
        self.bulk = _Bulk(layout, self.k, example)
        self.points = layout.sensors[self.k].points
        length = max(1, len("\t".join(example)))
        self.xyz = np.empty((int(size / length * 1.3) + 64, self.points, 3), np.float32)
        return found[0][0]

    def block(self, first: int, data: bytes, lines: list[tuple[int, int, int]], skip: int,
              unterminated: bool) -> None:
        """Read ``lines`` of a block from its ``skip``-th on (line ``first`` is its 0th)."""
        assert self.bulk is not None
        fields = self.bulk.layout.fields
        numbers: list[int] = []
        spans: list[tuple[int, int]] = []
        odd: list[tuple[int, bytes]] = []
        last = (0, 0, 0)
        for i, s, e in lines:
            if i < skip:
                continue
            last = (first + i, s, e)
            if _count(data, s, e) == fields and not unterminated:
                numbers.append(first + i)
                spans.append((s, e))
            else:
                odd.append((first + i, data[s:e]))
        if not spans and not odd:
            return
        parts: list[_Rows] = []
        if spans:
            rows, errors, redo = self.bulk.parse(data, spans, np.asarray(numbers))
            parts.append(rows)
            self.errors.extend(errors.tolist())
            odd += [(numbers[j], data[spans[j][0]: spans[j][1]]) for j in redo.tolist()]
        got = [sample for sample in map(self.one, sorted(odd), repeat(unterminated))
               if sample is not None]
        if got:
            parts.append(_Rows(np.array([g.line for g in got], np.int64),
                               np.array([g.second for g in got]),
                               np.array([g.sample for g in got], np.int64),
                               np.stack([g.xyz for g in got if g.xyz is not None])))
        self.add(parts)
        self.last_line = last[0]
        self.previous = data[last[1]: last[2]]

    def one(self, item: tuple[int, bytes], unterminated: bool) -> _Sample | None:
        """The per-line parser: a sample, or None (the defect recorded)."""
        number, line = item
        assert self.bulk is not None
        fields = _split(line)
        try:
            sample = _extract(fields, number, _walk(fields), self.k, self.points)
        except _Bad as bad:
            self.bad.append((number, bad.reason))
            return None
        previous = self.previous
        if unterminated and previous is not None and (
                line.count(b"\t") != previous.count(b"\t")
                or _decimals(line) != _decimals(previous)):
            self.cut = (number, "it has no line end, and its last number is shorter than "
                                "the line before's")
            return None
        if sample.xyz is None:
            self.errors.append(number)
            return None
        return sample

    def add(self, parts: list[_Rows]) -> None:
        parts = [p for p in parts if len(p.lines)]
        if not parts:
            return
        lines = np.concatenate([p.lines for p in parts])
        count = len(lines)
        if self.n + count > len(self.xyz):
            grown = np.empty((int((self.n + count) * 1.5) + 64, self.points, 3), np.float32)
            grown[: self.n] = self.xyz[: self.n]
            self.xyz = grown
        out = self.xyz[self.n: self.n + count]
        if len(parts) == 1:
            order = np.arange(count)
            np.multiply(parts[0].xyz, 10.0, out=out, casting="same_kind")
        else:
            order = np.argsort(lines, kind="stable")
            np.multiply(np.concatenate([p.xyz for p in parts])[order], 10.0, out=out,
                        casting="same_kind")
        self.n += count
        self.lines.append(lines[order])
        self.seconds.append(np.concatenate([p.seconds for p in parts])[order])
        self.samples.append(np.concatenate([p.samples for p in parts])[order])


class _Bulk:
    """Lines of one layout read by numpy's C parser (``loadtxt``, a structured row per
    line: date, time, labels, counts, error statuses, values) and checked column-wise."""

    def __init__(self, layout: _Layout, k: int, example: list[str]) -> None:
        self.layout, self.k = layout, k
        labels = [c for sensor in layout.sensors for c in sensor.labels]
        counts = [3, *(c + j for c in layout.channels for j in (0, 1)),
                  *(sensor.labels[a] + 1 for sensor in layout.sensors for a in (2, 3, 4))]
        self.labels = np.array([example[c] for c in labels])
        self.counts = np.array([float(example[c]) for c in counts])
        errors = layout.errors(k)
        sensor = layout.sensors[k]
        self.points = sensor.points
        values = [c for axis in range(3)
                  for c in range(sensor.first(axis), sensor.first(axis) + sensor.points)]
        self.usecols = [0, 1, *labels, 2, *counts, *errors, *values]
        self.dtype = np.dtype([("date", "U16"), ("time", "U16"), ("labels", "U24", (len(labels),)),
                               ("numbers", "f8", (1 + len(counts) + len(errors),)),
                               ("values", "f8", (len(values),))])

    def _load(self, data: bytes, spans: list[tuple[int, int]]) -> NDArray[np.void]:
        table = np.loadtxt([data[s:e] for s, e in spans], dtype=self.dtype, delimiter="\t",
                           usecols=self.usecols, comments=None, quotechar=None,
                           encoding="latin-1", ndmin=1)
        if len(table) != len(spans):
            raise ValueError("rows lost")
        return table

    def table(self, data: bytes, spans: list[tuple[int, int]]) -> NDArray[np.void]:
        """The rows of ``spans`` (a row the parser refuses is left empty: its labels are
        wrong, so the per-line parser gets it)."""
        try:
            return self._load(data, spans)
        except ValueError:
            pass
        out = np.zeros(len(spans), self.dtype)
        todo = [(0, len(spans) // 2), (len(spans) // 2, len(spans))]
        while todo:
            a, b = todo.pop()
            if a == b:
                continue
            try:
                out[a:b] = self._load(data, spans[a:b])
            except ValueError:
                if b - a > 4:  # a few lines left: all to the per-line parser
                    todo += [(a, (a + b) // 2), ((a + b) // 2, b)]
        return out

    def parse(self, data: bytes, spans: list[tuple[int, int]], numbers: NDArray[np.int64]
              ) -> tuple[_Rows, NDArray[np.int64], NDArray[np.intp]]:
        """(the good samples, the line numbers of samples with an error status, the indices
        of the lines for the per-line parser)."""
        table = self.table(data, spans)
        ok = np.all(table["labels"] == self.labels, axis=1)
        got = table["numbers"]
        ncounts = len(self.counts)
        ok &= np.all(got[:, 1: 1 + ncounts] == self.counts, axis=1)
        sample = got[:, 0]
        status = got[:, 1 + ncounts:]
        whole_numbers = np.isfinite(got) & (np.mod(np.nan_to_num(got), 1) == 0)
        ok &= np.all(whole_numbers, axis=1) & (np.abs(np.nan_to_num(sample)) < 2.0 ** 53)
        keys, index = np.unique(np.strings.add(np.strings.add(table["date"], "\t"),
                                               table["time"]), return_inverse=True)
        seconds = np.array([_second(*key.split("\t")) for key in keys.tolist()])[index]
        ok &= np.isfinite(seconds)
        flagged = ok & np.any(status != 0, axis=1)
        values = table["values"]
        good = ok & ~flagged & np.all(np.isfinite(values), axis=1)
        xyz = values.reshape(len(table), 3, self.points).transpose(0, 2, 1)
        if not good.all():
            xyz = xyz[good]
        rows = _Rows(numbers[good], seconds[good], sample[good].astype(np.int64), xyz)
        return rows, numbers[flagged], np.flatnonzero(~good & ~flagged)


def read_fbgs(path: str | Path, *, sensor: int = 1, utc_offset_h: float = 0.0,
              rate_hz: float | None = None) -> ShapeLog:
    """Read an FBGS Illumisense shape log (module docstring): sensor ``sensor``'s shapes
    (1-based) with UTC times, the FBGS computer's clock being ``utc_offset_h`` hours ahead
    of UTC; ``rate_hz`` the sampling rate (None: estimated from the log).

    Skipped defects are ``InstrumentWarning``s, one per kind; a missing, empty, binary or
    other file, or one without a valid sample, is one ``InputError`` line."""
    path = Path(path)
    _check_args(sensor, utc_offset_h, rate_hz)
    if path.is_dir():
        raise InputError(f"{path}: is a folder; {_EXPECTED}")
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    reader = _Reader(path, int(sensor))
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            first = 1
            for data, end, unterminated in _blocks(f, path):
                spans, count = _spans(data, end)
                skip = 0 if reader.bulk is not None else reader.start(first, data, spans,
                                                                      size)
                if skip >= 0:
                    reader.block(first, data, spans, skip, unterminated)
                first += count
    except OSError as exc:
        raise InputError(f"{path}: cannot be read ({describe_os_error(exc)})") from None
    if reader.bulk is None:
        raise InputError(f"{path}: empty file; {_EXPECTED}")
    notes = _defects(reader)
    if reader.n == 0:
        raise InputError(f"{path}: no valid sample ({'; '.join(notes)})")
    lines = np.concatenate(reader.lines)
    seconds = np.concatenate(reader.seconds) - float(utc_offset_h) * 3600.0
    samples = np.concatenate(reader.samples)
    keep = np.ones(len(samples), bool)
    keep[1:] = samples[1:] > np.maximum.accumulate(samples)[:-1]
    xyz = reader.xyz[: reader.n]
    if not keep.all():
        skipped = np.flatnonzero(~keep)
        at = int(skipped[0])
        detail = f"sample {samples[at]} after {np.max(samples[:at])}"
        notes.append(f"skipped {len(skipped)} sample{_s(len(skipped))} whose sample number "
                     f"does not increase ({_where(lines[skipped], detail)})")
        _compact(xyz, keep)
        xyz = xyz[: int(keep.sum())]
        lines, seconds, samples = lines[keep], seconds[keep], samples[keep]
    time, rate, note = _clock(path, seconds, samples, lines, rate_hz, float(utc_offset_h))
    if note:
        notes.append(note)
    for note in notes:
        warnings.warn(f"{path}: {note}", InstrumentWarning, stacklevel=2)
    arc = np.arange(reader.points, dtype=np.float64) * SPACING_MM
    return ShapeLog(path, time, arc, xyz, samples, rate, absolute=True)


def _s(count: int) -> str:
    return "" if count == 1 else "s"


def _first(lines: Sequence[int] | NDArray[np.int64]) -> str:
    """'line 7' or 'lines 7, 9, ...': the first few of ``lines``."""
    shown = ", ".join(str(int(v)) for v in lines[:_SHOWN_LINES])
    more = ", ..." if len(lines) > _SHOWN_LINES else ""
    return f"line {shown}" if len(lines) == 1 else f"lines {shown}{more}"


def _where(lines: Sequence[int] | NDArray[np.int64], detail: str) -> str:
    """'line 7: detail' or 'lines 7, 9; line 7: detail'."""
    first = f"line {int(lines[0])}: {detail}"
    return first if len(lines) == 1 else f"{_first(lines)}; {first}"


def _defects(reader: _Reader) -> list[str]:
    notes: list[str] = []
    bad = sorted(reader.bad)
    if bad and bad[-1][0] == reader.last_line and reader.cut is None:
        reader.cut = bad.pop()
    if reader.cut is not None:
        reason = reader.cut[1].removeprefix("cut short: ")
        notes.append(f"skipped the last line (line {reader.cut[0]}), cut short (the "
                     f"software stopped while writing it?): {reason}")
    if len(reader.preamble) > QUIET_PREAMBLE:
        notes.append(f"skipped {len(reader.preamble)} lines before the first sample "
                     f"({_first(reader.preamble)})")
    if reader.errors:
        errors = sorted(reader.errors)
        notes.append(f"skipped {len(errors)} sample{_s(len(errors))} with a non-zero "
                     f"error status in sensor {reader.k + 1}'s channels ("
                     f"{_first(errors)})")
    if bad:
        notes.append(f"skipped {len(bad)} malformed line{_s(len(bad))} "
                     f"({_where([b[0] for b in bad], bad[0][1])})")
    return notes


def _compact(xyz: NDArray[np.float32], keep: NDArray[np.bool_]) -> None:
    """Move the kept rows of ``xyz`` to its front in place, a slab at a time (no copy of
    the whole array: every source row lies at or after its destination)."""
    take = np.flatnonzero(keep)
    step = 4096
    for start in range(0, len(take), step):
        rows = take[start: start + step]
        xyz[start: start + len(rows)] = xyz[rows]


def _clock(path: Path, seconds: Array, samples: NDArray[np.int64], lines: NDArray[np.int64],
           rate_hz: float | None, offset_h: float) -> tuple[Array, float, str | None]:
    """The samples' UTC times from their whole-second stamps (UTC, the FBGS clock being
    ``offset_h`` ahead) and sample numbers (module docstring); returns the times, the rate
    and a warning or None."""
    u = (samples - samples[0]).astype(float)
    base = float(seconds[0])
    w = seconds - base  # small numbers for the fits
    rise = np.flatnonzero(np.diff(w) > 0) + 1
    cross = (u[rise] + u[rise - 1]) / 2.0  # where the clock reached w[rise]
    reached = w[rise]
    tight = (u[rise] - u[rise - 1]) == 1
    if tight.sum() >= 2:  # crossings between consecutive samples are the sharpest
        cross, reached = cross[tight], reached[tight]
    span = reached[-1] - reached[0] if len(reached) else 0.0
    estimate = fitted = None
    if span >= 2:
        estimate = float(np.median(np.diff(cross) / np.diff(reached)))
        fitted = _fit(cross, reached, estimate)[1]
    if rate_hz is None:
        if estimate is None or fitted is None:
            raise InputError(f"{path}: {len(samples)} sample{_s(len(samples))} over less than "
                             "2 whole seconds of the clock, too few to estimate the sampling "
                             f"rate: pass {RATE} HZ")
        low, high = _allowed(u, w, estimate)
        ends = None if low < high else _centre(u, w, rise)
        if low < high:  # the median count fits every stamp: the middle of what they allow
            start, rate = (low + high) / 2.0, estimate
        elif ends is not None and ends[1] > ends[0] and abs(
                u[-1] / (ends[1] - ends[0]) / estimate - 1) <= 0.01:
            start, rate = ends[0], u[-1] / (ends[1] - ends[0])
        else:  # the stamps contradict a steady rate: least squares, outliers left out
            rate = fitted
            start = _fit(cross, reached, rate, fixed=True)[0]
    else:
        rate = float(rate_hz)
        low, high = _allowed(u, w, rate)
        if low < high or not len(reached):  # the middle of what the stamps allow
            start = (low + high) / 2.0
        else:
            start = _fit(cross, reached, rate, fixed=True)[0]
    time = base + (start + u / rate)
    off = np.maximum(np.maximum(seconds - time, time - seconds - 1.0), 0.0)
    worst = int(np.argmax(off))
    if off[worst] <= CLOCK_WARN_S:
        return time, rate, None
    where = (f"line {lines[worst]}'s time is {off[worst]:.2g} s outside the second of its "
             f"stamp {_clock_text(seconds[worst] + offset_h * 3600.0)}")
    if rate_hz is not None and fitted is not None and abs(fitted / rate - 1) > 1e-4:
        message = (f"at {RATE} {rate:g} {where}; the log's own rate is about "
                   f"{fitted:.6g} Hz: pass {RATE} {fitted:.6g}, or leave it out to "
                   "estimate it")
    elif rate_hz is not None and fitted is None:
        message = (f"at {RATE} {rate:g} {where}; is the rate right? (the log is too "
                   "short to estimate it)")
    else:
        message = (f"at {rate:.6g} Hz {where}: the FBGS computer's clock stepped, or "
                   "samples went uncounted")
    if off[worst] > CLOCK_ERROR_S:
        raise InputError(f"{path}: {message}")
    return time, rate, message


def _allowed(u: Array, w: Array, rate: float) -> tuple[float, float]:
    """The first sample's times (low, high) at ``rate`` that keep every sample inside its
    clock second (``low >= high``: none does)."""
    return float(np.max(w - u / rate)), float(np.min(w + 1.0 - u / rate))


def _centre(u: Array, w: Array, rise: NDArray[np.intp]) -> tuple[float, float] | None:
    """The times (t0, t1) of the first and the last sample on a straight line through the
    samples that keeps every sample inside its clock second, as far inside as possible
    (the Chebyshev centre of what the stamps allow, both coordinates in s); None when no
    line does (jittery or stepped stamps). Only each second's first and last samples
    bind: ``w[first] <= t`` and ``t < w[last] + 1``."""
    from scipy.optimize import linprog

    if u[-1] <= 0:
        return None
    first = np.concatenate([[0], rise])
    last = np.concatenate([rise - 1, [len(u) - 1]])
    f_low, f_high = u[first] / u[-1], u[last] / u[-1]
    rows = np.concatenate([-np.column_stack([1 - f_low, f_low]),
                           np.column_stack([1 - f_high, f_high])])
    bound = np.concatenate([-w[first], w[last] + 1.0])
    norm = np.linalg.norm(rows, axis=1)
    result = linprog([0.0, 0.0, -1.0], A_ub=np.column_stack([rows, norm]), b_ub=bound,
                     bounds=[(None, None), (None, None), (None, 1.0)], method="highs")
    if result.status != 0 or result.x[2] < 0:
        return None
    return float(result.x[0]), float(result.x[1])


def _fit(cross: Array, reached: Array, rate: float, fixed: bool = False) -> tuple[float, float]:
    """(start, rate) of ``reached = start + cross / rate`` through the crossings, those
    beyond 0.5 s of a first robust guess left out; ``fixed`` keeps ``rate``; a fitted rate
    more than 1% from ``rate`` (the median count) falls back to it."""
    start = float(np.median(reached - cross / rate))
    inside = np.abs(reached - (start + cross / rate)) <= 0.5
    if not inside.any():
        return start, rate
    c, r = cross[inside], reached[inside]
    if not fixed and len(c) >= 2 and np.ptp(c) > 0:
        slope, intercept = np.polyfit(c, r, 1)
        if slope > 0 and abs(1.0 / slope / rate - 1) <= 0.01:
            return float(intercept), float(1.0 / slope)
    return float(np.mean(r - c / rate)), rate


def _clock_text(second: float) -> str:
    stamp = datetime.datetime.fromtimestamp(math.floor(second), datetime.UTC)
    return stamp.strftime("%H:%M:%S")


# ---------------------------------------------------------------------------------------
# Writing.


@cache
def _digits4() -> NDArray[np.void]:
    """The four digits of 0..9999 as 4-byte records."""
    k = np.arange(10_000)
    table = np.empty((10_000, 4), np.uint8)
    for j in range(4):
        table[:, 3 - j] = 48 + (k // 10 ** j) % 10
    return table.view("V4").ravel()


def _fixed(values: Array, decimals: int) -> list[bytes]:
    """Each row of ``values`` (n, m) as ``\\t%.{decimals}f`` fields joined, with numpy
    (a table of 4-digit groups; ``-0`` written ``0``)."""
    n, m = values.shape
    if m == 0:
        return [b""] * n
    scale = 10 ** decimals
    q = np.rint(np.abs(values) * scale).astype(np.int64)
    neg = (values < 0) & (q != 0)
    groups = -(-len(str(max(int(q.max()), scale))) // 4)
    places = 4 * groups
    whole = places - decimals  # digits before the point
    digits = np.empty((n, m, places), np.uint8)
    view = digits.view("V4")
    rest = q
    for g in range(groups - 1, -1, -1):
        rest, low = np.divmod(rest, 10_000)
        view[:, :, g] = _digits4()[low]
    used = np.ones((n, m), np.int64)
    for j in range(1, whole):
        used += q >= scale * 10 ** j
    tail = 1 + decimals if decimals else 0
    width = 2 + whole + tail
    buf = np.empty((n, m, width), np.uint8)
    buf[:, :, 0] = 9
    buf[:, :, 1] = 45
    buf[:, :, 2: 2 + whole] = digits[:, :, :whole]
    keep = np.empty((n, m, width), bool)
    keep[:, :, 0] = True
    keep[:, :, 1] = neg
    keep[:, :, 2: 2 + whole] = np.arange(whole) >= (whole - used)[..., None]
    if decimals:
        buf[:, :, 2 + whole] = 46
        buf[:, :, 3 + whole:] = digits[:, :, whole:]
        keep[:, :, 2 + whole:] = True
    data = buf[keep].tobytes()
    ends = np.cumsum((1 + neg + used + tail).sum(axis=1)).tolist()
    return [data[s:e] for s, e in zip([0, *ends[:-1]], ends, strict=True)]


def _ints(values: NDArray[np.int64]) -> list[bytes]:
    return [b"".join(b"\t%d" % v for v in row) for row in values.tolist()]


def write_fbgs(path: str | Path, time_utc: ArrayLike, points_mm: ArrayLike, *,
               sample: ArrayLike | None = None, utc_offset_h: float = 0.0,
               gratings: int | Sequence[int] = 8, errors: ArrayLike | None = None,
               header: bool = False, cut_last: bool = False, sensors: int = 1,
               trailing_tab: bool = True, newline: str = "\r\n") -> None:
    """Write an FBGS Illumisense shape log (module docstring), atomically.

    ``time_utc`` (N,) UTC seconds since the epoch of each sample: the date and time fields
    are its whole second (floor) on a clock ``utc_offset_h`` hours ahead of UTC;
    ``points_mm`` (N, P, 3) each sample's shape in mm (written in cm, 0.1 um); ``sample``
    the sample numbers (default 1..N); ``gratings`` per channel of a sensor (one number for
    all four); ``errors`` (N,) or (N, sensors) bool: samples written with a non-zero error
    status (in sensor k's second channel); ``header`` a line of column names first;
    ``cut_last`` cuts the last line inside a number, without its end (the software
    stopped); ``sensors`` > 1 repeats the shape for each further sensor, sensor k moved by
    10 (k - 1) mm along x. Curvatures and their angles come from the shape, wavelengths and
    powers are plausible numbers around 1530-1570 nm and 20-30."""
    times = np.asarray(time_utc, dtype=float)
    shapes = np.asarray(points_mm, dtype=float)
    if times.ndim != 1 or not len(times) or not np.all(np.isfinite(times)):
        raise ArgumentError("time_utc", "expected (N,) finite UTC seconds, N >= 1")
    count = len(times)
    if shapes.ndim != 3 or shapes.shape[0] != count or shapes.shape[2] != 3 \
            or shapes.shape[1] < 1 or not np.all(np.isfinite(shapes)):
        raise ArgumentError("points_mm", f"expected ({count}, P, 3) finite mm, got shape "
                            f"{shapes.shape}")
    numbers = (np.arange(1, count + 1) if sample is None else
               np.asarray(sample)).astype(np.int64)
    if numbers.shape != (count,):
        raise ArgumentError("sample", f"expected ({count},) sample numbers")
    per = [int(gratings)] * CHANNELS if isinstance(gratings, int | np.integer) else [
        int(g) for g in gratings]
    if len(per) != CHANNELS or min(per) < 1:
        raise ArgumentError("gratings", f"expected a positive count, or {CHANNELS} of them")
    if isinstance(sensors, bool) or not isinstance(sensors, int) or sensors < 1:
        raise ArgumentError("sensors", "expected a positive number of sensors")
    flags = np.zeros((count, sensors), bool)
    if errors is not None:
        given = np.asarray(errors, dtype=bool)
        if given.shape not in ((count,), (count, sensors)):
            raise ArgumentError("errors", f"expected ({count},) or ({count}, {sensors}) bool")
        flags[:] = given.reshape(count, -1)
    end = newline.encode() if not trailing_tab else b"\t" + newline.encode()
    local = np.floor(times + float(utc_offset_h) * 3600.0).astype(np.int64)
    stamps = np.datetime_as_string(local.astype("datetime64[s]"), unit="s")
    points = shapes.shape[1]
    step = 64
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        if header:
            f.write(_header(per, sensors, points) + newline.encode())
        for start in range(0, count, step):
            rows = _rows(slice(start, start + step), stamps, numbers, shapes, per, flags,
                         sensors)
            last = start + step >= count
            if last and cut_last:
                cut = rows[-1]
                mark = cut.find(b".", len(cut) * 3 // 5)
                rows[-1] = cut[: mark + 3] if mark > 0 else cut[: len(cut) // 2]
                f.write(b"".join(row + end for row in rows[:-1]) + rows[-1])
            else:
                f.write(b"".join(row + end for row in rows))


def _header(per: list[int], sensors: int, points: int) -> bytes:
    names = ["Date", "Time", "Sample nr", "Nr of channels"]
    for c in range(CHANNELS * sensors):
        g = per[c % CHANNELS]
        names += [f"Channel {c + 1}", "Nr of gratings", "Error 1", "Error 2", "Error 3",
                  "Error 4", *(f"Peak wavelength {j + 1} [nm]" for j in range(g)),
                  *(f"Peak power {j + 1}" for j in range(g))]
    for k in range(sensors):
        names += [f"Sensor {k + 1} {KAPPA}", *[""] * (per[0] - 1), PHI, *[""] * (per[0] - 1)]
        for label in SHAPE:
            names += [label, "Nr of points", *[""] * (points - 1)]
    return "\t".join(names).encode()


def _rows(rows: slice, stamps: NDArray[np.str_], numbers: NDArray[np.int64], shapes: Array,
          per: list[int], flags: NDArray[np.bool_], sensors: int) -> list[bytes]:
    """The lines (without their ends) of samples ``rows``."""
    stamp = stamps[rows]
    n = len(stamp)
    cm = shapes[rows] / 10.0
    points = cm.shape[1]
    parts: list[Iterable[bytes]] = [[
        b"%s\t%s\t%d\t%d" % (s[:10].replace("-", "/").encode(), s[11:19].encode(), v,
                             CHANNELS * sensors)
        for s, v in zip(stamp.tolist(), numbers[rows].tolist(), strict=True)]]
    kappa, phi = _curvature(cm, per[0])
    wave = 1530.0 + 40.0 * (np.arange(max(per)) + 0.5) / max(per)
    beat = np.sin(2 * np.pi * np.arange(rows.start, rows.start + n) / 97.0)[:, None]
    for k in range(sensors):
        for c in range(CHANNELS):
            g = per[c]
            status = np.zeros((n, 4), np.int64)
            if c == 1:
                status[:, 0] = flags[rows, k]
            parts.append(repeat(b"\t%d\t%d" % (CHANNELS * k + c + 1, g), n))
            parts.append(_ints(status))
            strain = 0.05 * kappa[:, :g] * np.cos(phi[:, :g] - c) if c and g <= per[0] else 0
            parts.append(_fixed(wave[:g] + 0.01 * beat + strain, 4))
            parts.append(repeat(_fixed((25.0 + 3 * np.cos(np.arange(g) + c))[None], 2)[0], n))
    for k in range(sensors):
        parts += [repeat(b"\t" + KAPPA.encode(), n), _fixed(kappa, 6),
                  repeat(b"\t" + PHI.encode(), n), _fixed(phi, 6)]
        moved = cm + np.array([k * 1.0, 0.0, 0.0])
        for axis, label in enumerate(SHAPE):
            parts += [repeat(b"\t%s\t%d" % (label.encode(), points), n),
                      _fixed(moved[:, :, axis], 5)]
    return [b"".join(line) for line in zip(*parts, strict=False)]


def _curvature(cm: Array, count: int) -> tuple[Array, Array]:
    """Curvature (1/cm) and its angle (rad) at ``count`` points along each shape."""
    n, points, _ = cm.shape
    if points < 3:
        return np.zeros((n, count)), np.zeros((n, count))
    at = np.linspace(1, points - 2, count).round().astype(int)
    ds = SPACING_MM / 10.0
    bend = (cm[:, at + 1] - 2 * cm[:, at] + cm[:, at - 1]) / ds ** 2
    return np.linalg.norm(bend, axis=2), np.arctan2(bend[:, :, 1], bend[:, :, 0])
