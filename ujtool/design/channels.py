"""Where a tendon channel may run: the one rule `design parts` checks and `design routing`
searches within (mm, deg).

A tendon crosses each joint through the laser-cut module's open bore (a radially cut ring
has no passage in its wall), so the crossing, thickened to the channel, must stay
``pivot_clearance`` inside the tube's bore. Inside a printed link it runs in a straight
channel with ``min_wall`` of material to the link's outer wall and to its bore
(``manufacturing.link_inner_diameter``). A channel cut that stays inside the module's bore
(``bore``) is clear of the pivot necks, which stand in the tube wall only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..description import Robot

OVERRUN = 0.1  # mm: a channel's cut runs this far past each link face, along the channel


@dataclass(frozen=True)
class ChannelLimits:
    """Radii (mm from the robot axis) of a channel's centre line."""

    passage: float  # largest radius of a crossing: R_i - channel/2 - pivot_clearance
    inner: float    # smallest radius in a link: link bore + channel/2 + min_wall
    outer: float    # largest radius in a link: R_o - channel/2 - min_wall
    bore: float     # largest radius of a cut that stays clear of the necks: R_i - channel/2


def channel_limits(robot: Robot) -> ChannelLimits:
    m = robot.manufacturing
    r = m.tendon_channel_diameter / 2
    ri, ro = robot.tube.inner_diameter / 2, robot.tube.outer_diameter / 2
    rl = (m.link_inner_diameter or robot.tube.inner_diameter) / 2
    return ChannelLimits(passage=ri - r - m.pivot_clearance, inner=rl + r + m.min_wall,
                         outer=ro - r - m.min_wall, bore=ri - r)


def helical_radius_range(robot: Robot, twist_deg: float) -> tuple[float, float]:
    """Radius range (mm) of helical tendons with this twist per link that `design parts`
    accepts (empty when lo > hi).

    - The crossings are axial (both ends at the same azimuth): radius <= ``passage``.
    - A link's channel is the chord between its way points: it dips to radius
      ``rho cos(twist/2)`` mid-link, which must stay >= ``inner``; its ends stay <= ``outer``.
    - If the chord runs inside the tube's bore, its cut, overrunning the faces by
      ``OVERRUN`` along the chord, must stay in the bore too (clear of the pivot necks);
      that radius is ``sqrt(rho^2 + 2 o rho u + o^2)`` with ``u`` the chord's outward
      component at its end.
    """
    lim = channel_limits(robot)
    half = math.radians(twist_deg) / 2
    lo = lim.inner / max(math.cos(half), 1e-9)
    hi = min(lim.passage, lim.outer)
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
