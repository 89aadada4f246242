"""Tendon millimetres <-> servo ticks, and the servo's signed register values.

A Dynamixel X servo counts 4096 ticks per output turn. A tendon wound on a spool of radius
r moves ``2 pi r`` mm per turn; ``direction`` (+1/-1) says which way of turning pulls.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

TICKS_PER_TURN = 4096
#: Present/Goal Position range in the multi-turn modes (extended / current-based position).
POSITION_RANGE = (-1_048_575, 1_048_575)
#: Unit of Profile Velocity and Velocity Limit (rev/min per unit).
VELOCITY_UNIT_RPM = 0.229


def mm_per_tick(spool_radius_mm: float) -> float:
    """Tendon travel per tick (mm)."""
    return 2.0 * math.pi * spool_radius_mm / TICKS_PER_TURN


def mm_to_ticks(displacement_mm: ArrayLike, spool_radius_mm: float, direction: int,
                zero_ticks: int) -> NDArray[np.int64]:
    """Goal position (ticks) for tendon displacements (mm, >= 0 pulls), rounded."""
    d = np.asarray(displacement_mm, dtype=float)
    return (zero_ticks + direction * np.rint(d / mm_per_tick(spool_radius_mm))).astype(np.int64)


def ticks_to_mm(ticks: ArrayLike, spool_radius_mm: float, direction: int,
                zero_ticks: int) -> NDArray[np.float64]:
    """Tendon displacement (mm) at servo positions (ticks)."""
    t = np.asarray(ticks, dtype=float)
    return direction * (t - zero_ticks) * mm_per_tick(spool_radius_mm)


def signed(value: int, bits: int) -> int:
    """Two's-complement reading of an unsigned register value (Present Position: 32 bits,
    Present Current: 16 bits)."""
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def unsigned(value: int, bits: int) -> int:
    """Register bytes of a signed value (Goal Position may be negative in multi-turn modes)."""
    return int(value) & ((1 << bits) - 1)


def rpm_to_mm_s(rpm: float, spool_radius_mm: float) -> float:
    """Tendon speed (mm/s) at a spool speed (rev/min)."""
    return rpm * 2.0 * math.pi * spool_radius_mm / 60.0
