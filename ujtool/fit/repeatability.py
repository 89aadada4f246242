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


def repeatability(dataset: Dataset, tolerance_mm: float = TOLERANCE_MM) -> Repeatability:
    """The dataset's repeatability floor (see the module doc)."""
    commanded = np.asarray(dataset.actuation.displacement, dtype=float)
    gamma = motion_direction(commanded)
    tips = measured_tips(dataset)
    keep = np.arange(len(commanded))
    if len(keep) > MAX_SAMPLES:
        keep = np.unique(np.linspace(0, len(keep) - 1, MAX_SAMPLES).astype(int))
    c, g, t = np.nan_to_num(commanded[keep], nan=1e9), gamma[keep], tips[keep]
    i, j = np.triu_indices(len(keep), k=1)
    close = np.ones(len(i), dtype=bool)
    for col in range(c.shape[1]):  # tendon by tendon: no (pairs, m) array at once
        close &= np.abs(c[i, col] - c[j, col]) <= tolerance_mm
    i, j = i[close], j[close]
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
