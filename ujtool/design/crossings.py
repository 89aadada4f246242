"""Where each tendon crosses each joint, at any pose, and how far it stays from the module.

Between the distal face of link k-1 and the proximal face of link k a tendon runs straight
from one way point to the next (SPEC section 2: the way points lie on the faces, at
z = -/+ half_gap from the joint centre). The model loads the joint through that straight
crossing only, so it must touch nothing: a touch is a contact, and a friction point, the
model does not have. The crossing passes either through the joint module's open centre
(``bore``) or, between links wider than the tube, outside the module (``outside``).

The module of joint k turns with alpha_k about link k-1's x axis and link k turns with
beta_k about the module's y axis (R_k = R_{k-1} Rx(alpha) Ry(beta)), so in the module's own
frame a crossing runs from ``Rx(alpha)^T a`` to ``Ry(beta) b``, with ``a`` and ``b`` its
straight-pose ends in joint k's frame. Its clearance is the distance from that segment to
the module's material, counted as the whole tube wall between the two relieved edges (the
keyholes counted as material: conservative), less half the channel diameter.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..io.description import Robot, tendon_way_points
from ..model.kinematics import rot_x, rot_y
from .joint import JointGeometry

Array = np.ndarray

#: Points along each crossing: 0.05 mm apart on a 10 mm crossing.
CROSSING_SAMPLES = 201
#: Poses (signs of alpha, beta) where a crossing swings furthest: both axes, or one.
EXTREMES = np.array([(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)])
#: Bend steps (deg) of the search for the last clear bend.
STEP_DEG = 0.25


def crossing_segments(robot: Robot) -> Array:
    """Each tendon's straight segment across each joint at the straight pose, (m, n, 2, 3) mm
    in joint k's frame: from link k-1's distal way point (the base point for joint 1) to link
    k's proximal one. NaN past a tendon's end link."""
    wp = tendon_way_points(robot)
    lengths = robot.link_lengths
    start = wp[:, 0:-1:2].copy()
    start[:, 1:, 2] -= lengths[:-1]
    return np.stack([start, wp[:, 1::2]], axis=2)


def module_distance(geom: JointGeometry, pts: Array) -> Array:
    """Distance (mm) from points (..., 3) in a module's frame to the module's material: the
    wall ``r_inner <= rho <= r_outer`` between the lower and the upper relieved edge at the
    point's azimuth (the edges are taken as level near the point). Negative inside it."""
    rho = np.hypot(pts[..., 0], pts[..., 1])
    theta = np.arctan2(pts[..., 1], pts[..., 0])
    z = pts[..., 2]
    dr = np.maximum(geom.r_inner - rho, rho - geom.r_outer)
    dz = np.maximum(geom.bottom_edge(theta) - z, z - geom.top_edge(theta))
    outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
    return np.where((dr <= 0) & (dz <= 0), np.maximum(dr, dz), outside)


def crossing_spare(robot: Robot, geom: JointGeometry, q: Array,
                   segments: Array | None = None) -> Array:
    """Clearance (mm, (m, n); negative: it cuts into the module) of every tendon crossing,
    as wide as a tendon channel, to its joint module at joint angles ``q`` ([alpha_1,
    beta_1, ...], rad). +inf past a tendon's end link."""
    seg = crossing_segments(robot) if segments is None else segments
    n = seg.shape[1]
    alpha, beta = np.asarray(q, dtype=float).reshape(n, 2).T
    a = np.einsum("kji,mkj->mki", rot_x(alpha), seg[:, :, 0])  # Rx(alpha)^T a
    b = np.einsum("kij,mkj->mki", rot_y(beta), seg[:, :, 1])   # Ry(beta) b
    t = np.linspace(0.0, 1.0, CROSSING_SAMPLES)[:, None]
    pts = a[:, :, None] + t * (b - a)[:, :, None]               # (m, n, samples, 3)
    gap = np.nan_to_num(module_distance(geom, pts), nan=np.inf).min(axis=2)
    return gap - robot.manufacturing.tendon_channel_diameter / 2


def crossing_clearance(robot: Robot, q: Array, geom: JointGeometry | None = None
                       ) -> tuple[float, str, int]:
    """At joint angles ``q`` (rad): the smallest clearance (mm; negative: it touches) of a
    tendon crossing, as wide as a tendon channel, to its joint module; and that tendon's
    name and joint number (1-based)."""
    geom = geom or JointGeometry.from_robot(robot)
    spare = crossing_spare(robot, geom, q)
    i, k = np.unravel_index(int(np.argmin(spare)), spare.shape)
    return float(spare[i, k]), robot.tendon_names[i], int(k) + 1


def bends_to(top: float, step_deg: float = STEP_DEG) -> Array:
    """Bends (rad) in ``step_deg`` steps up to ``top``, ``top`` included."""
    return np.append(np.arange(math.radians(step_deg), top, math.radians(step_deg)), top)


def passage_clear_bend(robot: Robot, geom: JointGeometry, step_deg: float = STEP_DEG
                       ) -> tuple[float, tuple[str, int] | None]:
    """Largest bend (rad, in ``step_deg`` steps up to the realized bend limit, about both
    axes at once or one) at which every crossing, as wide as a tendon channel, stays clear
    of its joint module; beyond it a tendon touches a module. Also the first (tendon name,
    joint number) to touch, or None when every crossing is clear up to the limit."""
    seg = crossing_segments(robot)
    clear = 0.0
    for bend in bends_to(geom.realized_bend_limit(), step_deg):
        for signs in EXTREMES:
            spare = crossing_spare(robot, geom, np.tile(signs * bend, robot.n_joints), seg)
            if spare.min() < -1e-9:
                i, k = np.unravel_index(int(np.argmin(spare)), spare.shape)
                return clear, (robot.tendon_names[i], int(k) + 1)
        clear = float(bend)
    return clear, None


def outside_clear_radius(geom: JointGeometry, channel_radius: float,
                         margin: float = 0.01) -> float:
    """Smallest radius (mm) at which an axial crossing outside the module (both ends at the
    same azimuth, any azimuth) stays ``margin`` clear of the module, channel-wide, at the
    extreme poses (``EXTREMES``) of the realized bend limit and of half of it."""
    return _outside_clear_radius(geom, round(channel_radius, 6), margin)


@functools.lru_cache(maxsize=64)
def _outside_clear_radius(geom: JointGeometry, r: float, margin: float) -> float:
    # the module is symmetric under theta -> -theta and theta -> pi - theta: a quarter turn
    # of azimuths, with every sign of the bend, covers them all
    az = np.radians(np.arange(0.0, 90.0 + 1e-9, 1.5))
    ring = np.stack([np.cos(az), np.sin(az), np.zeros_like(az)], axis=1)
    face = np.array([0.0, 0.0, geom.face])
    rotations = []
    top = geom.realized_bend_limit()
    # a crossing outside the module nears it monotonically with the bend: the largest bend
    # (and, to be safe, half of it) decides; `passage_clear_bend` checks every step
    for bend in (top, 0.5 * top):
        q = EXTREMES * bend
        rotations.append((rot_x(q[:, 0]).transpose(0, 2, 1), rot_y(q[:, 1])))  # (8, 3, 3)
    t = np.linspace(0.0, 1.0, CROSSING_SAMPLES)[:, None]

    def spare(rho: float) -> float:
        least = math.inf
        for ra, rb in rotations:
            a = np.einsum("pij,aj->pai", ra, rho * ring - face)
            b = np.einsum("pij,aj->pai", rb, rho * ring + face)
            pts = a[:, :, None] + t * (b - a)[:, :, None]
            least = min(least, float(module_distance(geom, pts).min()) - r - margin)
            if least < 0:
                break
        return least

    lo, hi = geom.r_outer, geom.r_outer + r + margin + 2 * geom.face + 1.0
    if spare(hi) < 0:
        return math.inf
    for _ in range(30):  # lo touches, hi clears
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if spare(mid) >= 0 else (mid, hi)
    return hi
