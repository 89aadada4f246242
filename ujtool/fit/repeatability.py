"""How repeatable the measured robot is: the floor below which no model that maps a command
to one shape can go (`calibrate` and `diagnose` report it; docs/diagnose.md).

Two samples whose commands agree (every tendon within ``tolerance_mm``) would have the same
shape if the robot had no memory. The distance between their measured tips is then noise
and history (friction that depends on how the robot got there), plus what the small
difference of their commands moves the tip. Distances are taken in the instrument's own
frame (the tracker's or the fibre's), so no registration enters. The floor is the RMS tip
error of the best history-free model: each of the two samples errs by an independent share
of their distance, so it is the RMS distance over sqrt(2) *at equal commands*. ujtool takes
it from a straight-line fit of the squared distance against the squared command difference
(Euclidean, mm), at zero difference; with fewer than ``MIN_FIT_PAIRS`` pairs, or a fit
that does not rise, the pairs' RMS is used as it is. For a tracked tip with Gaussian noise
sigma per coordinate and no history the floor is sigma sqrt(3).
The pairs are also split by whether the two samples were reached moving the same way (every
tendon's last move in the same sense: the model's friction direction) or not. History shows
as a gap between the two.

**How much of the history a model reproduces** (``history``): over the same pairs, the
measured tips' differences (in the model frame, after the sensor pose), the model's own
estimates' differences (the dataset estimated in its recorded order, each shape from the one
before, so the model's friction history is there), and what is left of the one after the
other: ``fraction_explained = 1 - (unexplained / measured)^2``. A model without history
explains none of the part that is history, and none explains the noise: with tracker noise
sigma per axis, the pairs' noise alone is sqrt(6) sigma RMS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.dataset import Dataset
from ..model.commands import motion_direction

Array = NDArray[np.float64]

#: Commands agree within this (mm, every tendon) for two samples to count as a pair.
TOLERANCE_MM = 0.3
#: Pairs needed to extrapolate the floor to equal commands.
MIN_FIT_PAIRS = 20
#: Most samples compared pairwise (beyond: evenly spaced ones), to bound memory and time.
MAX_SAMPLES = 4000


@dataclass(frozen=True)
class PairStats:
    pairs: int
    median_mm: float
    rms_mm: float

    def to_json(self) -> dict[str, object]:
        def r(v: float) -> float | None:
            return None if not math.isfinite(v) else round(v, 4)

        return {"pairs": self.pairs, "median_mm": r(self.median_mm), "rms_mm": r(self.rms_mm)}


@dataclass(frozen=True)
class Repeatability:
    """The pairs of samples with equal commands, and what their tips say."""

    tolerance_mm: float
    all: PairStats
    same_way: PairStats
    different_way: PairStats
    at_equal_commands_mm: float  # the pairs' RMS distance extrapolated to equal commands

    @property
    def floor_mm(self) -> float:
        """RMS tip error of the best model without history (mm)."""
        return self.at_equal_commands_mm / math.sqrt(2.0)

    def to_json(self) -> dict[str, Any]:
        return {"tolerance_mm": self.tolerance_mm,
                "floor_rmse_mm": None if not math.isfinite(self.floor_mm)
                else round(self.floor_mm, 4),
                **self.all.to_json(), "same_way": self.same_way.to_json(),
                "different_way": self.different_way.to_json()}


def _stats(d: Array) -> PairStats:
    if not len(d):
        return PairStats(0, math.nan, math.nan)
    return PairStats(int(len(d)), float(np.median(d)), float(np.sqrt(np.mean(d ** 2))))


def measured_tips(dataset: Dataset) -> Array:
    """Each sample's measured tip in the instrument's frame (N, 3): the tracked marker, or
    the fibre's last point."""
    ids = [int(s) for s in dataset.samples]
    if dataset.tip is not None:
        return np.array([dataset.tip[s] for s in ids], dtype=float)
    assert dataset.fbg is not None
    out = []
    for s in ids:
        arc, pts = dataset.fbg[s]
        out.append(pts[int(np.argmax(arc))])
    return np.array(out, dtype=float)


def command_pairs(commanded: Array, tolerance_mm: float = TOLERANCE_MM
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Indices (i, j), i < j, of every two samples whose commands agree within
    ``tolerance_mm`` on every tendon (of at most ``MAX_SAMPLES`` samples, evenly spaced)."""
    commanded = np.asarray(commanded, dtype=float)
    keep = np.arange(len(commanded))
    if len(keep) > MAX_SAMPLES:
        keep = np.unique(np.linspace(0, len(keep) - 1, MAX_SAMPLES).astype(int))
    c = np.nan_to_num(commanded[keep], nan=1e9)
    i, j = np.triu_indices(len(keep), k=1)
    close = np.ones(len(i), dtype=bool)
    for col in range(c.shape[1]):  # tendon by tendon: no (pairs, m) array at once
        close &= np.abs(c[i, col] - c[j, col]) <= tolerance_mm
    return keep[i[close]], keep[j[close]]


def repeatability(dataset: Dataset, tolerance_mm: float = TOLERANCE_MM) -> Repeatability:
    """The dataset's repeatability floor (see the module doc)."""
    commanded = np.asarray(dataset.actuation.displacement, dtype=float)
    gamma = motion_direction(commanded)
    t = measured_tips(dataset)
    i, j = command_pairs(commanded, tolerance_mm)
    c, g = np.nan_to_num(commanded, nan=1e9), gamma
    dist = np.linalg.norm(t[i] - t[j], axis=1)
    delta = np.linalg.norm(c[i] - c[j], axis=1)
    same = np.all(g[i] == g[j], axis=1)
    ok = np.isfinite(dist)
    everything = _stats(dist[ok])
    at_zero = everything.rms_mm
    if ok.sum() >= MIN_FIT_PAIRS and np.ptp(delta[ok]) > 0:
        slope, intercept = np.polyfit(delta[ok] ** 2, dist[ok] ** 2, 1)
        if slope > 0:
            at_zero = math.sqrt(max(float(intercept), 0.0))
    return Repeatability(float(tolerance_mm), everything, _stats(dist[ok & same]),
                         _stats(dist[ok & ~same]), at_zero)


@dataclass(frozen=True)
class History:
    """How much of the robot's history a model reproduces, over the pairs of samples with
    equal commands (see the module doc); RMS distances in mm."""

    tolerance_mm: float
    pairs: int
    measured_pair_diff_rms_mm: float
    model_pair_diff_rms_mm: float
    unexplained_pair_diff_rms_mm: float

    @property
    def fraction_explained(self) -> float:
        m = self.measured_pair_diff_rms_mm
        if not self.pairs or not math.isfinite(m) or m <= 0:
            return math.nan
        return 1.0 - (self.unexplained_pair_diff_rms_mm / m) ** 2

    def to_json(self) -> dict[str, Any]:
        def r(v: float) -> float | None:
            return None if not math.isfinite(v) else round(v, 4)

        return {"tolerance_mm": self.tolerance_mm, "pairs": self.pairs,
                "measured_pair_diff_rms_mm": r(self.measured_pair_diff_rms_mm),
                "model_pair_diff_rms_mm": r(self.model_pair_diff_rms_mm),
                "unexplained_pair_diff_rms_mm": r(self.unexplained_pair_diff_rms_mm),
                "fraction_explained": r(self.fraction_explained)}

    def line(self) -> str:
        """The report's one line."""
        if not self.pairs:
            return (f"history: no two samples with equal commands (within "
                    f"{self.tolerance_mm:g} mm): nothing to compare")
        return (f"history: {self.pairs} pairs of equal commands (within "
                f"{self.tolerance_mm:g} mm) are {self.measured_pair_diff_rms_mm:.2f} mm apart "
                f"(RMS), the model's {self.model_pair_diff_rms_mm:.2f} mm; unexplained "
                f"{self.unexplained_pair_diff_rms_mm:.2f} mm: the model reproduces "
                f"{100 * self.fraction_explained:.0f} % of the robot's history")


def history(commanded: Array, measured: Array, estimated: Array,
            tolerance_mm: float = TOLERANCE_MM) -> History:
    """``commanded`` (N, m) mm, ``measured`` and ``estimated`` tips (N, 3) in one frame,
    in the recorded order: the pairs' measured, model and unexplained differences."""
    i, j = command_pairs(commanded, tolerance_mm)
    measured, estimated = np.asarray(measured, float), np.asarray(estimated, float)
    ok = np.isfinite(measured[i]).all(1) & np.isfinite(measured[j]).all(1)
    i, j = i[ok], j[ok]
    if not len(i):
        return History(float(tolerance_mm), 0, math.nan, math.nan, math.nan)
    dm = measured[i] - measured[j]
    de = estimated[i] - estimated[j]

    def rms(v: Array) -> float:
        return float(np.sqrt(np.mean((v ** 2).sum(axis=1))))

    return History(float(tolerance_mm), int(len(i)), rms(dm), rms(de), rms(dm - de))
