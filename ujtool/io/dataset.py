"""Datasets (SPEC section 4) <-> arrays, with pandas. Errors name the file and column."""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ..errors import InputError, UjtoolWarning, shorten, show
from .files import atomic_path
from .yamlio import dump_yaml

Array = NDArray[np.float64]
_EXTRA = re.compile(r"^(?P<tendon>[A-Za-z][A-Za-z0-9_]*)\.(?P<kind>current|position)$")


class DataWarning(UjtoolWarning):
    """Isolated bad rows were excluded; the message names them."""


@dataclass
class Actuation:
    """An actuation table: samples (N,), time (N,) s, displacement (N, m) mm, columns as in
    the robot description; ``extras`` holds the optional ``<tendon>.current/.position`` and
    ``wallclock`` (an actuate log's host UTC time of each cycle, s since the epoch)."""

    samples: NDArray[np.int64]
    time: Array
    displacement: Array
    tendons: tuple[str, ...]
    extras: pd.DataFrame


def read_csv(path: Path) -> pd.DataFrame:
    """A CSV file as a frame with stripped column names; one-line errors naming the file."""
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        frame = pd.read_csv(path, encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start}); save it as UTF-8 "
                         "CSV") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(f"{path}: not a readable CSV file "
                         f"({shorten(str(exc).splitlines()[0])})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame


# Largest magnitude a column may hold; beyond it a value is a unit or export mistake
# (a position of 1e300 mm), refused rather than carried into the model.
MAX_ABS = {"sample": 2.0 ** 53, "time": 1e9, "wallclock": 1e10}
MAX_ABS_MM = 1e5  # every length column (displacements, positions, arc lengths), mm


def _numeric(frame: pd.DataFrame, path: Path, columns: list[str]) -> pd.DataFrame:
    """Columns as numbers; a cell that is not a number, not finite or beyond the column's
    limit is a one-line error naming the file, the column and the line (empty cells stay
    NaN, for the callers to exclude and name)."""
    for col in columns:
        converted = pd.to_numeric(frame[col], errors="coerce")
        bad = converted.isna() & frame[col].notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 2  # header is line 1
            raise InputError(f"{path}: column {col!r} line {row}: expected a number, "
                             f"got {show(frame[col].iloc[row - 2])}")
        limit = MAX_ABS.get(col, MAX_ABS_MM)
        values = converted.to_numpy(dtype=float)
        wild = ~np.isnan(values) & ~(np.abs(values) <= limit)
        if wild.any():
            row = int(np.flatnonzero(wild)[0]) + 2
            raise InputError(f"{path}: column {col!r} line {row}: expected a finite number "
                             f"within +-{limit:g}, got {values[row - 2]:g}")
        frame[col] = converted
    return frame


def _whole(values: NDArray[np.float64], path: Path, column: str = "sample") -> None:
    """Sample ids must be whole numbers (never silently truncated)."""
    frac = np.mod(values, 1) != 0
    if frac.any():
        row = int(np.flatnonzero(frac)[0]) + 2
        raise InputError(f"{path}: column {column!r} line {row}: expected a whole number "
                         f"(a sample id), got {values[row - 2]:g}")


def read_actuation(path: str | Path, tendons: tuple[str, ...] | list[str]) -> Actuation:
    """Read ``actuation.csv``: columns sample, time, one per tendon (mm), optional extras.

    Raises ``InputError`` for missing or unknown columns, duplicate or unordered samples;
    rows with missing values are excluded with a ``DataWarning`` that names them.
    """
    path = Path(path)
    frame = read_csv(path)
    tendons = tuple(tendons)
    required = ["sample", "time", *tendons]
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column {missing[0]!r}; expected sample, time and "
                         f"one column per tendon ({', '.join(tendons)})")
    extra_cols = []
    for col in frame.columns:
        if col in required:
            continue
        match = _EXTRA.match(col)
        if col != "wallclock" and (not match or match["tendon"] not in tendons):
            raise InputError(f"{path}: unknown column {col!r}; valid: sample, time, "
                             f"{', '.join(tendons)}, <tendon>.current, <tendon>.position, "
                             "wallclock")
        extra_cols.append(col)
    frame = _numeric(frame, path, required + extra_cols)
    if len(frame) == 0:
        raise InputError(f"{path}: no samples")
    bad = frame[required].isna().any(axis=1).to_numpy()
    if bad.all():
        raise InputError(f"{path}: every row has a missing value")
    if bad.any():
        names = ", ".join(str(int(s)) if pd.notna(s) else f"line {i + 2}"
                          for i, s in zip(np.flatnonzero(bad), frame["sample"][bad], strict=True))
        warnings.warn(f"{path}: excluded rows with missing values: samples {names}",
                      DataWarning, stacklevel=2)
        frame = frame[~bad].reset_index(drop=True)
    samples = frame["sample"].to_numpy(dtype=float)
    _whole(samples, path)
    samples = samples.astype(np.int64)
    dup = pd.Series(samples).duplicated()
    if dup.any():
        raise InputError(f"{path}: column 'sample': sample {samples[dup.to_numpy()][0]} "
                         "appears twice; samples must be unique")
    if np.any(np.diff(samples) <= 0):
        raise InputError(f"{path}: column 'sample' must increase (samples in time order)")
    return Actuation(samples, frame["time"].to_numpy(float),
                     frame[list(tendons)].to_numpy(float), tendons,
                     frame[extra_cols].copy())


#: A servo-measured position this far (mm) from its command marks a sample as not settled.
SETTLED_MM = 0.2


def unsettled(act: Actuation, tolerance_mm: float = SETTLED_MM) -> tuple[Array, Array] | None:
    """Which samples were logged while the actuators still moved: per sample (N,) whether
    some tendon's measured position (``<tendon>.position``) lies more than ``tolerance_mm``
    from its command, and that largest lag (mm). None without position columns.

    Quasi-static models assume every shape has settled; servo lag and settling read as a
    residual that depends on the direction of motion."""
    cols = [f"{t}.position" for t in act.tendons]
    have = [c in act.extras.columns for c in cols]
    if not any(have):
        return None
    measured = np.column_stack([act.extras[c].to_numpy(float) if h else
                                np.full(len(act.samples), np.nan) for c, h in zip(cols, have,
                                                                                  strict=True)])
    lag = np.abs(measured - act.displacement)
    lag = np.where(np.isfinite(lag), lag, 0.0).max(axis=1)
    return lag > tolerance_mm, lag


def write_backbones(path: str | Path, samples: list[int], arc: Array,
                    backbones: list[Array]) -> None:
    """Write backbone points per sample: columns sample, point, s, x, y, z (base frame, mm),
    built from the arrays in one go and written atomically."""
    k = len(arc)
    pts = np.asarray(backbones, dtype=float).reshape(-1, 3)
    frame = pd.DataFrame({"sample": np.repeat(np.asarray(samples, dtype=np.int64), k),
                          "point": np.tile(np.arange(k), len(samples)),
                          "s": np.tile(np.asarray(arc, dtype=float), len(samples)),
                          "x": pts[:, 0], "y": pts[:, 1], "z": pts[:, 2]})
    write_csv(frame, path)


def write_csv(frame: pd.DataFrame, path: str | Path, float_format: str = "%.6f") -> None:
    """Write a table as CSV atomically (its folder created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format=float_format)


def parse_utc(text: object) -> float | None:
    """An ISO 8601 time (``2026-12-16T12:48:19.123456Z``; no zone is read as UTC) as seconds
    since the epoch, or None when it is not one."""
    import datetime

    if isinstance(text, datetime.datetime):  # YAML reads an unquoted timestamp as one
        stamp = text
    elif isinstance(text, str):
        try:
            stamp = datetime.datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
        except ValueError:
            return None
    else:
        return None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=datetime.UTC)
    return stamp.timestamp()


@dataclass
class Dataset:
    """A SPEC dataset folder (section 4), validated and aligned on common samples.

    ``fbg``: per sample (s (k,), points (k, 3)) in the sensor frame; ``tip``: per sample a
    (3,) point in the tracker frame. Either may be None (not both).
    """

    path: Path
    actuation: Actuation
    fbg: dict[int, tuple[Array, Array]] | None
    tip: dict[int, Array] | None
    meta: dict

    @property
    def samples(self) -> NDArray[np.int64]:
        return self.actuation.samples


META_KEYS = ("robot", "gravity", "fibre_ends_at_tip", "start_utc", "notes")


def read_dataset(folder: str | Path, tendons: tuple[str, ...] | list[str]) -> Dataset:
    """Read actuation.csv with fbg.csv and/or tip.csv and meta.yaml; errors name the file.

    Samples present in one file and not the other are excluded with a warning that names
    them while they are isolated (at most a quarter of the samples); more is an error.
    """
    from .yamlio import read_yaml

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a dataset folder (expected actuation.csv and "
                         "fbg.csv or tip.csv inside)")
    act = read_actuation(folder / "actuation.csv", tendons)
    fbg_path, tip_path = folder / "fbg.csv", folder / "tip.csv"
    if not fbg_path.is_file() and not tip_path.is_file():
        raise InputError(f"{folder}: needs fbg.csv (FBG shapes) or tip.csv (tracked tip)")
    meta: dict = {}
    if (folder / "meta.yaml").is_file():
        # the strict reader of descriptions: UTF-8, no duplicate keys or aliases, YAML 1.2
        meta = read_yaml(folder / "meta.yaml") or {}
        if not isinstance(meta, dict):
            raise InputError(f"{folder / 'meta.yaml'}: expected a mapping of "
                             f"{', '.join(META_KEYS)}")
        for key in meta:
            if key not in META_KEYS:
                raise InputError(f"{folder / 'meta.yaml'}: {key}: unknown key; valid: "
                                 f"{', '.join(META_KEYS)}")
        g = meta.get("gravity")
        if g is not None and (not isinstance(g, list) or len(g) != 3 or not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in g) or np.linalg.norm(g) == 0):
            raise InputError(f"{folder / 'meta.yaml'}: gravity: expected [gx, gy, gz], a "
                             f"finite non-zero vector in the robot base frame, got "
                             f"{show(g)}")
        start = meta.get("start_utc")
        if start is not None and parse_utc(start) is None:
            raise InputError(f"{folder / 'meta.yaml'}: start_utc: expected an ISO 8601 UTC "
                             f"time such as 2026-12-16T12:48:19.123456Z, got {show(start)}")
        end = meta.get("fibre_ends_at_tip")
        if end is not None and not isinstance(end, bool):
            raise InputError(f"{folder / 'meta.yaml'}: fibre_ends_at_tip: expected true or false "
                             f"(whether the fibre's last point is the robot's tip), got {end!r}")
    fbg = _read_points(fbg_path, ["sample", "s", "x", "y", "z"]) if fbg_path.is_file() else None
    tip = _read_points(tip_path, ["sample", "x", "y", "z"]) if tip_path.is_file() else None
    have = set(act.samples.tolist())
    for name, table in (("fbg.csv", fbg), ("tip.csv", tip)):
        if table is None:
            continue
        measured = set(table["sample"].astype(int).tolist())
        only_act = sorted(have - measured)
        only_meas = sorted(measured - have)
        if len(only_act) + len(only_meas) > max(1, len(have) // 4):
            raise InputError(f"{folder}: {name} and actuation.csv disagree on "
                             f"{len(only_act) + len(only_meas)} samples (e.g. "
                             f"{(only_act + only_meas)[:5]}); they must describe the same samples")
        if only_act or only_meas:
            warnings.warn(f"{folder}: samples in only one of actuation.csv and {name} excluded: "
                          f"{', '.join(map(str, (only_act + only_meas)[:20]))}",
                          DataWarning, stacklevel=2)
        have &= measured
    keep = np.isin(act.samples, sorted(have))
    act = Actuation(act.samples[keep], act.time[keep], act.displacement[keep], act.tendons,
                    act.extras[keep].reset_index(drop=True))
    fbg_by = None
    if fbg is not None:
        fbg_by = {}
        for sample, block in fbg.groupby("sample"):
            if int(sample) in have:
                block = block.sort_values("s")
                fbg_by[int(sample)] = (block["s"].to_numpy(float),
                                       block[["x", "y", "z"]].to_numpy(float))
    tip_by = None
    if tip is not None:
        tip_by = {int(r.sample): np.array([r.x, r.y, r.z], float)
                  for r in tip.itertuples() if int(r.sample) in have}
    return Dataset(folder, act, fbg_by, tip_by, meta)


def _read_points(path: Path, columns: list[str]) -> pd.DataFrame:
    frame = read_csv(path)
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column {missing[0]!r}; expected {', '.join(columns)}")
    extra = [c for c in frame.columns if c not in columns]
    if extra:
        raise InputError(f"{path}: unknown column {extra[0]!r}; expected {', '.join(columns)}")
    frame = _numeric(frame, path, columns)
    bad = frame.isna().any(axis=1).to_numpy()
    if bad.all():
        raise InputError(f"{path}: every row has a missing value")
    if bad.any():
        lines = ", ".join(str(i + 2) for i in np.flatnonzero(bad)[:20])
        warnings.warn(f"{path}: excluded rows with missing values (lines {lines})",
                      DataWarning, stacklevel=3)
        frame = frame[~bad].reset_index(drop=True)
    _whole(frame["sample"].to_numpy(dtype=float), path)
    return frame


def write_dataset_folder(out: str | Path, actuation: pd.DataFrame, fbg: pd.DataFrame | None,
                         tip: pd.DataFrame | None, meta: dict,
                         extra: dict[str, str] | None = None) -> Path:
    """Write a dataset (SPEC section 4): actuation.csv, fbg.csv and/or tip.csv, meta.yaml,
    and ``extra`` text files (name -> text, such as truth.yaml), all appearing together or
    not at all. Written over an earlier dataset (``--force``), a fbg.csv or tip.csv this one
    does not have would be read with the new samples: it is removed once the new set is in
    place."""

    from ..errors import OutputError
    from .files import describe_os_error, output_folder

    out = Path(out)
    with output_folder(out) as tmp:
        actuation.to_csv(tmp / "actuation.csv", index=False, float_format="%.6f")
        for name, table in (("fbg.csv", fbg), ("tip.csv", tip)):
            if table is not None:
                table.to_csv(tmp / name, index=False, float_format="%.5f")
        (tmp / "meta.yaml").write_text(dump_yaml(meta))
        for name, text in (extra or {}).items():
            (tmp / name).write_text(text)
    for name, table in (("fbg.csv", fbg), ("tip.csv", tip)):
        stale = out / name
        if table is None:
            try:
                stale.unlink(missing_ok=True)
            except OSError as exc:
                raise OutputError(f"{stale}: left from an earlier dataset and could not be "
                                  f"removed ({describe_os_error(exc)}); remove it before "
                                  f"using {out}") from exc
    return out


def read_targets(path: str | Path) -> tuple[NDArray[np.int64], Array, Array]:
    """targets.csv: ``sample, time, x, y, z`` (mm, base frame), in time order: the samples,
    the times (s) and the targets (N, 3); one-line errors naming the file and column."""
    path = Path(path)
    frame = read_csv(path)
    expected = ["sample", "time", "x", "y", "z"]
    missing = [c for c in expected if c not in frame.columns]
    if missing:
        raise InputError(f"{path}: missing column {missing[0]!r}; expected sample, time, x, y, "
                         "z (mm, base frame)")
    unknown = [c for c in frame.columns if c not in expected]
    if unknown:
        raise InputError(f"{path}: unknown column {unknown[0]!r}; expected sample, time, x, "
                         "y, z")
    if len(frame) == 0:
        raise InputError(f"{path}: no rows")
    for col in expected:
        values = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise InputError(f"{path}: column {col!r} line {row + 2}: expected a number, got "
                             f"{frame[col].iloc[row]!r}")
        frame[col] = values
    samples = frame["sample"].to_numpy(float)
    if np.any(samples != np.round(samples)) or pd.Series(samples).duplicated().any():
        raise InputError(f"{path}: column 'sample' must hold distinct whole numbers")
    time = frame["time"].to_numpy(float)
    if np.any(np.diff(time) < 0):
        row = int(np.flatnonzero(np.diff(time) < 0)[0]) + 3
        raise InputError(f"{path}: column 'time' line {row}: times must not decrease")
    return samples.astype(np.int64), time, frame[["x", "y", "z"]].to_numpy(float)
