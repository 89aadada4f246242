"""Motion patterns: the training samples grouped by what moves, for `diagnose`'s check that a
candidate helps on motions it was not fitted on (docs/diagnose.md, "Held out by motion").

A sample's pattern is the set of what is commanded away from rest: on a robot of several
segments, the segments with a tendon pulled beyond ``PULLED_MM``; on one segment, the
tendons pulled so far (which tendons, so which way it bends). Samples with nothing pulled
(the robot at rest) belong to no pattern and stay in every fit. A pattern with fewer than
``MIN_SAMPLES`` samples joins no fold either; with fewer than ``MIN_PATTERNS`` patterns left
the data has too few to group, and the held-out blocks alone decide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..io.description import Robot

#: A tendon counts as pulled beyond this (mm).
PULLED_MM = 1.0
#: A pattern needs this many training samples to be held out.
MIN_SAMPLES = 8
#: Fewer patterns than this: too few to cross-validate on.
MIN_PATTERNS = 3


@dataclass(frozen=True)
class Patterns:
    """The training samples by pattern: ``groups`` (name -> sample indices into the
    dataset), in order of size."""

    groups: dict[str, NDArray[np.int64]]

    @property
    def enough(self) -> bool:
        return len(self.groups) >= MIN_PATTERNS

    def describe(self) -> str:
        if not self.groups:
            return "no motion pattern with enough samples"
        return ", ".join(f"{k} ({len(v)})" for k, v in self.groups.items())


def pattern_names(robot: Robot, commanded: NDArray[np.float64]) -> list[str]:
    """Each sample's pattern ("" at rest): ``seg1+seg3`` or ``h1+p0``."""
    pulled = np.nan_to_num(np.asarray(commanded, float), nan=0.0) > PULLED_MM
    segments = robot.segments
    names = []
    for row in pulled:
        if len(segments) > 1:
            parts = [f"seg{s + 1}" for s, (_, idx) in enumerate(segments) if row[idx].any()]
        else:
            parts = sorted(t for t, on in zip(robot.tendon_names, row, strict=True) if on)
        names.append("+".join(parts))
    return names


def motion_patterns(robot: Robot, commanded: NDArray[np.float64],
                    train: NDArray[np.int64]) -> Patterns:
    """The training samples (``train``: indices into ``commanded``'s rows) by pattern."""
    names = pattern_names(robot, np.asarray(commanded, float)[train])
    groups: dict[str, list[int]] = {}
    for k, name in zip(train, names, strict=True):
        if name:
            groups.setdefault(name, []).append(int(k))
    kept = {k: np.array(v, dtype=np.int64) for k, v in groups.items() if len(v) >= MIN_SAMPLES}
    return Patterns(dict(sorted(kept.items(), key=lambda kv: (-len(kv[1]), kv[0]))))
