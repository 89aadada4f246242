"""What the lab's instruments write, read into arrays on their own clocks.

Each reader returns one of two records and nothing else: ``ShapeLog`` (a shape sensor:
every sample's points along the fibre, in the sensor's frame) or ``TipLog`` (a tracked
point: motion capture or anything that writes ``time,x,y,z``). Lengths are mm whatever the
file used; times are seconds, either since the Unix epoch in UTC (``absolute``: the file
says when it was recorded) or from the recording's first sample (the file does not).
Putting them on the run's clock is ``ujtool.instruments.build``'s job, not the
readers'.

Defects real files have (a last line cut short, samples flagged bad by the instrument,
gaps) are skipped with one ``InstrumentWarning`` each that counts them; a file with no
usable sample, an unknown layout or unknown units is one ``InputError`` line naming the
file and what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..io.dataset import DataWarning

Array = NDArray[np.float64]


class InstrumentWarning(DataWarning):
    """Part of an instrument's file was skipped; the message names the file and counts it."""


@dataclass(frozen=True)
class ShapeLog:
    """Shapes from a shape-sensing fibre over time, in the sensor's own frame.

    ``time`` (N,) s, increasing; ``s`` (P,) mm, arc length of each point from the fibre's
    zero; ``points`` (N, P, 3) mm (float32: a 10-minute log at 100 Hz stays small);
    ``sample`` (N,) the instrument's sample numbers; ``rate_hz`` the sampling rate used for
    the times within a second; ``absolute``: ``time`` is UTC seconds since the epoch."""

    path: Path
    time: Array
    s: Array
    points: NDArray[np.float32]
    sample: NDArray[np.int64]
    rate_hz: float
    absolute: bool

    @property
    def tip(self) -> Array:
        """The last point of every sample (N, 3), mm."""
        return self.points[:, -1, :].astype(float)


@dataclass(frozen=True)
class TipLog:
    """A tracked point over time (a motion-capture marker or rigid body), tracker frame.

    ``time`` (N,) s, increasing; ``points`` (N, 3) mm, NaN where the tracker lost it;
    ``body`` the rigid body's or marker's name in the file; ``rate_hz`` the file's frame
    rate; ``absolute``: ``time`` is UTC seconds since the epoch."""

    path: Path
    time: Array
    points: Array
    body: str
    rate_hz: float
    absolute: bool


__all__ = ["InstrumentWarning", "ShapeLog", "TipLog"]
