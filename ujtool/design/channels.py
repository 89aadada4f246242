"""Where a tendon channel may run: the one rule `design parts` checks and `design routing`
searches within (mm, deg).

A tendon runs in straight channels of the printed links and crosses each joint in the
free gap between two link faces, along one of two passages (``manufacturing.tendon_passage``):

- ``bore``: through the laser-cut module's open centre (a radially cut ring has no passage
  in its wall), so the crossing, thickened to the channel, stays ``pivot_clearance`` inside
  the tube's bore. A channel cut that stays inside the bore is clear of the pivot necks,
  which stand in the tube wall only.
- ``outside``: links wider than the tube (``manufacturing.link_outer_diameter``) carry the
  channel outside the module; the crossing keeps ``min_wall`` of printed face between the
  channel and the module's seat (the tube's outer radius), and stays clear of the module at
  every pose up to the bend limit (``crossings.outside_clear_radius``).

Inside a link the channel keeps ``min_wall`` of material to the link's outer surface and to
its bore (``manufacturing.link_inner_diameter``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..io.description import Robot
from .crossings import crossing_segments, outside_clear_radius
from .joint import JointGeometry

OVERRUN = 0.1  # mm: a channel's cut runs this far past each link face, along the channel


def passage_of(robot: Robot) -> str:
    """``bore`` or ``outside``: ``manufacturing.tendon_passage`` when the description gives
    it; otherwise ``outside`` when every tendon crosses every joint beyond the tube's outer
    radius at the straight pose, ``bore`` when any crossing comes nearer the axis."""
    if robot.manufacturing.tendon_passage is not None:
        return robot.manufacturing.tendon_passage
    nearest = crossing_radii(robot)
    ro = robot.tube.outer_diameter / 2
    return "outside" if bool(np.all(nearest[np.isfinite(nearest)] > ro)) else "bore"


def crossing_radii(robot: Robot) -> np.ndarray:
    """Smallest distance (mm) from the axis along each straight-pose crossing, (m, n); NaN
    past a tendon's end link."""
    seg = crossing_segments(robot)
    a, b = seg[..., 0, :2], seg[..., 1, :2]
    d = b - a
    dd = (d * d).sum(-1)
    t = np.clip(np.where(dd > 0, -(a * d).sum(-1) / np.where(dd > 0, dd, 1.0), 0.0), 0.0, 1.0)
    return np.linalg.norm(a + t[..., None] * d, axis=-1)


@dataclass(frozen=True)
class ChannelLimits:
    """Radii (mm from the robot axis) of a channel's centre line."""

    passage: str       # "bore" or "outside"
    cross_lo: float    # a crossing's radius range at the straight pose: bore 0 ..
    cross_hi: float    # R_i - channel/2 - pivot_clearance; outside R_o + channel/2 +
                       # min_wall .. outer
    inner: float       # smallest radius in a link: link bore + channel/2 + min_wall
    outer: float       # largest radius in a link: link outer radius - channel/2 - min_wall
    bore: float        # largest radius of a cut that stays clear of the necks: R_i - channel/2
    seat: float        # smallest radius clear of the module's outer surface: R_o + channel/2


def channel_limits(robot: Robot) -> ChannelLimits:
    m = robot.manufacturing
    r = m.tendon_channel_diameter / 2
    ri, ro = robot.tube.inner_diameter / 2, robot.tube.outer_diameter / 2
    rl = (m.link_inner_diameter or robot.tube.inner_diameter) / 2
    outer = robot.outer_diameter / 2 - r - m.min_wall
    passage = passage_of(robot)
    lo, hi = (0.0, ri - r - m.pivot_clearance) if passage == "bore" else (ro + r + m.min_wall,
                                                                          outer)
    return ChannelLimits(passage=passage, cross_lo=lo, cross_hi=hi, inner=rl + r + m.min_wall,
                         outer=outer, bore=ri - r, seat=ro + r)


def helical_radius_range(robot: Robot, twist_deg: float) -> tuple[float, float]:
    """Radius range (mm) of helical tendons with this twist per link that `design parts`
    accepts (empty when lo > hi).

    - The crossings are axial (both ends at the same azimuth): radius within the passage's
      ``cross_lo .. cross_hi``; outside the module, also at least the radius whose crossings
      stay clear of the module up to the bend limit (``outside_clear_radius``).
    - A link's channel is the chord between its way points: it dips to radius
      ``rho cos(twist/2)`` mid-link, which must stay >= ``inner``; its ends stay <= ``outer``.
    - If the chord runs inside the tube's bore, its cut, overrunning the faces by
      ``OVERRUN`` along the chord, must stay in the bore too (clear of the pivot necks);
      that radius is ``sqrt(rho^2 + 2 o rho u + o^2)`` with ``u`` the chord's outward
      component at its end.
    """
    lim = channel_limits(robot)
    half = math.radians(twist_deg) / 2
    lo = max(lim.inner / max(math.cos(half), 1e-9), lim.cross_lo)
    hi = min(lim.cross_hi, lim.outer)
    if lim.passage == "outside":
        geom = JointGeometry.from_robot(robot)
        lo = max(lo, outside_clear_radius(geom, robot.manufacturing.tendon_channel_diameter / 2))
        return lo, hi
    body = float(robot.link_lengths.min()) - 2 * robot.joint.half_gap

    def overrun_radius(rho: float) -> float:
        # chord P -> Q, |P| = |Q| = rho: P . (P - Q) / |P - Q| = rho^2 (1 - cos t) / |P - Q|
        length = math.hypot(2 * rho * math.sin(half), max(body, 0.0))
        out = rho * rho * (1 - math.cos(2 * half)) / length if length > 0 else 0.0
        return math.sqrt(rho * rho + 2 * OVERRUN * out + OVERRUN ** 2)

    if hi > 0 and overrun_radius(hi) > lim.bore:  # monotone in rho: bisect
        a, b = 0.0, hi
        for _ in range(50):
            mid = (a + b) / 2
            a, b = (mid, b) if overrun_radius(mid) <= lim.bore else (a, mid)
        hi = a
    return lo, hi
