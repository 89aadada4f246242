"""Commands: what the actuators are told and what of it reaches the tendons.

A command is one displacement per tendon (mm, >= 0 pulls), ``FREE`` for a tendon left
loose. Capstan friction needs each tendon's direction of motion (SPEC 3.1: gamma +1 while
pulled, -1 while released, holding the direction of its last change), which a sequence of
commands gives (``motion_direction``). The actuator-side effects (dead band, backlash,
pretension) act on the commands before the model sees them (``CommandEffects``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[Any]

#: A tendon not commanded: loose, never taut.
FREE = -np.inf
#: Largest displacement magnitude taken (mm): far beyond any tendon's length, so a larger
#: value is a unit or typing mistake, refused before it overflows the model.
MAX_DISPLACEMENT_MM = 1e4
#: A change smaller than this (mm) is no motion: the tendon keeps its direction.
MOTION_EPS_MM = 1e-12


def motion_direction(table: ArrayLike) -> Array:
    """gamma (N, m) for a displacement sequence (N, m): +1 where a tendon's displacement
    rises, -1 where it falls; a tendon that does not change keeps its last direction (+1
    at the start). Loose entries (non-finite) count as no change."""
    table = np.asarray(table, dtype=float)
    out = np.ones_like(table)
    if len(table) == 0:
        return out
    current = np.ones(table.shape[1])
    with np.errstate(invalid="ignore"):
        for k in range(1, len(table)):
            delta = table[k] - table[k - 1]
            current = np.where(delta > MOTION_EPS_MM, 1.0,
                               np.where(delta < -MOTION_EPS_MM, -1.0, current))
            out[k] = current
    return out


def play_operator(commanded: Array, width: float) -> Array:
    """Actuator output through play of ``width`` (mm): lags width/2 behind while moving,
    holds on reversal until the play is taken up. (N, m) -> (N, m)."""
    table = np.asarray(commanded, dtype=float)
    if width <= 0 or len(table) == 0:
        return table.copy()
    out = np.empty_like(table)
    half = width / 2.0
    state = np.where(np.isfinite(table[0]), table[0] - half, 0.0)
    for k, row in enumerate(table):
        finite = np.isfinite(row)
        state = np.where(finite, np.clip(state, row - half, row + half), state)
        out[k] = np.where(finite, state, row)
    return out


@dataclass(frozen=True)
class CommandEffects:
    """The actuator-side effects: what of a commanded displacement reaches the tendons."""

    dead_band: Array  # (m,) mm taken up before each tendon engages
    backlash: float   # mm of play, taken up on every reversal
    pretension: Array | None = None  # (m,) mm each tendon is pulled past its free length

    @classmethod
    def none(cls, tendons: int) -> CommandEffects:
        """No actuator-side effect on ``tendons`` tendons."""
        return cls(np.zeros(tendons), 0.0)

    @property
    def offset(self) -> Array:
        """What every command is shifted by (m,), mm: pretension minus dead band."""
        return (0.0 if self.pretension is None else self.pretension) - self.dead_band

    def sequence(self, commanded: Array) -> Array:
        """Commands (N, m) in time order -> what reaches the robot (the play in memory)."""
        return play_operator(commanded, self.backlash) + self.offset

    def single(self, commanded: Array, gamma: Array) -> Array:
        """One command (m,) reached in the direction ``gamma`` (+1 pulling, -1 releasing):
        the play is taken up in that direction."""
        return commanded - 0.5 * self.backlash * gamma + self.offset
