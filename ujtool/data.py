"""Datasets (SPEC section 4) <-> arrays, with pandas. Errors name the file and column."""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from .errors import InputError

Array = NDArray[np.float64]
_EXTRA = re.compile(r"^(?P<tendon>[A-Za-z][A-Za-z0-9_]*)\.(?P<kind>current|position)$")


class DataWarning(UserWarning):
    """Isolated bad rows were excluded; the message names them."""


@dataclass
class Actuation:
    """An actuation table: samples (N,), time (N,) s, displacement (N, m) mm, columns as in
    the robot description; ``extras`` holds the optional ``<tendon>.current/.position``."""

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
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a readable CSV file ({str(exc).splitlines()[0]})") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame


def _numeric(frame: pd.DataFrame, path: Path, columns: list[str]) -> pd.DataFrame:
    for col in columns:
        converted = pd.to_numeric(frame[col], errors="coerce")
        bad = converted.isna() & frame[col].notna()
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0]) + 2  # header is line 1
            raise InputError(f"{path}: column {col!r} line {row}: expected a number, "
                             f"got {frame[col].iloc[row - 2]!r}")
        frame[col] = converted
    return frame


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
        if not match or match["tendon"] not in tendons:
            raise InputError(f"{path}: unknown column {col!r}; valid: sample, time, "
                             f"{', '.join(tendons)}, <tendon>.current, <tendon>.position")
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
    samples = frame["sample"].to_numpy()
    if not np.all(np.equal(np.mod(samples, 1), 0)):
        raise InputError(f"{path}: column 'sample' must hold whole numbers")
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


def write_backbones(path: str | Path, samples: list[int], arc: Array,
                    backbones: list[Array]) -> None:
    """Write backbone points per sample: columns sample, point, s, x, y, z (base frame, mm)."""
    rows = []
    for sample, pts in zip(samples, backbones, strict=True):
        block = pd.DataFrame(pts, columns=["x", "y", "z"])
        block.insert(0, "s", arc)
        block.insert(0, "point", np.arange(len(pts)))
        block.insert(0, "sample", sample)
        rows.append(block)
    frame = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(
        columns=["sample", "point", "s", "x", "y", "z"])
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(path, index=False, float_format="%.6f")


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


META_KEYS = ("robot", "gravity", "fibre_ends_at_tip", "notes")


def read_dataset(folder: str | Path, tendons: tuple[str, ...] | list[str]) -> Dataset:
    """Read actuation.csv with fbg.csv and/or tip.csv and meta.yaml; errors name the file.

    Samples present in one file and not the other are excluded with a warning that names
    them while they are isolated (at most a quarter of the samples); more is an error.
    """
    import yaml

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
        try:
            meta = yaml.safe_load((folder / "meta.yaml").read_text()) or {}
        except yaml.YAMLError:
            raise InputError(f"{folder / 'meta.yaml'}: not valid YAML") from None
        if not isinstance(meta, dict):
            raise InputError(f"{folder / 'meta.yaml'}: expected a mapping of "
                             f"{', '.join(META_KEYS)}")
        for key in meta:
            if key not in META_KEYS:
                raise InputError(f"{folder / 'meta.yaml'}: {key}: unknown key; valid: "
                                 f"{', '.join(META_KEYS)}")
        g = meta.get("gravity")
        if g is not None and (not isinstance(g, list) or len(g) != 3 or not all(
                isinstance(v, int | float) for v in g) or np.linalg.norm(g) == 0):
            raise InputError(f"{folder / 'meta.yaml'}: gravity: expected [gx, gy, gz], a "
                             f"non-zero vector in the robot base frame, got {g!r}")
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
    return frame
