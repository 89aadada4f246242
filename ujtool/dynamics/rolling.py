"""The helix the gait forms and how it rolls without slip (docs/locomote.md, "The gait and
the no-slip advance"): its handedness and pitch, the pull's sense, the no-slip advance
``2 pi r cos(phi)`` and the base's roll ``360 (1 - (r / R) sin(phi))`` per cycle."""

from __future__ import annotations

import math

import numpy as np

from ..io.description import Robot, tendon_way_points
from ..model.estimate import solve


def spin_sense(robot: Robot, tendons: tuple[str, ...]) -> int:
    """+1 when the gait's pull moves from the first tendon toward the second in the
    positive azimuth sense (at the base way points), -1 otherwise."""
    wp = tendon_way_points(robot)
    index = {n: i for i, n in enumerate(robot.tendon_names)}
    az = [math.atan2(wp[index[t], 0, 1], wp[index[t], 0, 0]) for t in tendons[:2]]
    step = (az[1] - az[0] + math.pi) % (2 * math.pi) - math.pi
    return 1 if step >= 0 else -1


def helix_of(robot: Robot, amplitude_mm: float, tendons: tuple[str, ...]
             ) -> tuple[int, float | None]:
    """Handedness (+1 right) and pitch angle (deg) of the free helix the gait forms (the
    model's frictionless estimate at a generic phase); pitch None for the straight robot
    (amplitude 0), which forms none."""
    from ..design.helix import fit_helix

    if amplitude_mm == 0:
        return 1, None
    chain = robot.base_model().replace(friction=0.0)
    index = [robot.tendon_names.index(t) for t in tendons]
    d = np.zeros(len(robot.tendon_names))
    d[index] = amplitude_mm * np.cos(0.8 - 2 * np.pi * np.arange(3) / 3)
    eq = solve(chain, d)
    fit = fit_helix(chain.backbone(eq.joint_angles))
    return int(fit.handedness), float(fit.pitch_deg)


def no_slip_per_cycle(radius_mm: float, pitch_deg: float | None) -> float:
    """``2 pi r cos(phi)`` (mm per cycle), the magnitude of the no-slip advance; 0 without
    a helix."""
    if pitch_deg is None or not math.isfinite(pitch_deg):
        return 0.0
    return 2 * math.pi * radius_mm * math.cos(math.radians(pitch_deg))


def base_roll_per_cycle(radius_mm: float, bore_radius_mm: float, pitch_deg: float) -> float:
    """``360 (1 - (r / R) sin(phi))``: the base's roll per cycle without slip (deg, in the
    sense of the helix's own turning)."""
    return 360.0 * (1.0 - radius_mm / bore_radius_mm * math.sin(math.radians(pitch_deg)))
