"""Printed links: body, the two joint interfaces (neck + lobe per pivot), tendon channels.

Link k (0-based) is built in its own frame (SPEC section 2): joint k at z = 0, joint k+1 at
z = l_k. Its proximal interface carries the y-axis lobes of joint k (azimuth 90/270 deg),
its distal interface the x-axis lobes of joint k+1 (0/180 deg). A lobe is a cylinder about
the pivot axis (so it turns in the module's socket without touching it), on a neck that
stands on the link's end face. The base part carries the x-axis lobes of joint 1. The body
is a tube from the link's bore (``manufacturing.link_inner_diameter``) to its outer radius
(``manufacturing.link_outer_diameter``; the tube's unless the links are wider, as tendon guide
discs whose channels run outside the joint module). The necks and lobes stand in the joint
tube's wall whatever the links' width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import manifold3d as mf
import numpy as np

from ..io.description import Robot, tendon_way_points
from .channels import OVERRUN
from .joint import JointGeometry, tube

CHANNEL_SEGMENTS = 24
LOBE_SEGMENTS = 64
BASE_LENGTH = 10.0  # mm of tube below the base's end face


@dataclass
class Channel:
    """A straight tendon channel: the line through ``start`` along unit ``direction`` (link
    frame, mm), cut between axial heights ``z0`` and ``z1``."""

    tendon: int
    start: np.ndarray
    direction: np.ndarray
    z0: float
    z1: float

    def at_z(self, z: np.ndarray) -> np.ndarray:
        t = (np.asarray(z, dtype=float) - self.start[2]) / self.direction[2]
        return self.start + t[..., None] * self.direction


@dataclass
class LinkSpec:
    """Everything that makes one printed part (link or base)."""

    name: str
    body: tuple[float, float]                      # z range of the tube body
    prongs: list[tuple[float, float]] = field(default_factory=list)  # (azimuth, pivot z)
    channels: list[Channel] = field(default_factory=list)

    def key(self) -> tuple:
        ch = tuple(sorted((round(float(c.z0), 3), round(float(c.z1), 3),
                           *np.round(c.at_z(np.array([c.z0, c.z1])).ravel(), 3))
                          for c in self.channels))
        return (round(self.body[0], 4), round(self.body[1], 4), tuple(self.prongs), ch)


def link_specs(robot: Robot, geom: JointGeometry) -> list[LinkSpec]:
    """The base (index 0) and every link (1..n), before checks; channel ends span the body."""
    lengths, n, f = robot.link_lengths, robot.n_joints, geom.face
    wp = tendon_way_points(robot)
    base = LinkSpec("base", (-f - BASE_LENGTH, -f), [(0.0, 0.0), (math.pi, 0.0)])
    for i in range(len(robot.tendons)):
        p = wp[i, 0]
        base.channels.append(Channel(i, p, np.array([0.0, 0.0, 1.0]), -f - BASE_LENGTH - 0.5,
                                     -f + 0.5))
    specs = [base]
    for k in range(n):
        last = k == n - 1
        top = lengths[k] if last else lengths[k] - f
        spec = LinkSpec(f"link_{k + 1:02d}", (f, float(top)),
                        [(math.pi / 2, 0.0), (3 * math.pi / 2, 0.0)])
        if not last:
            spec.prongs += [(0.0, float(lengths[k])), (math.pi, float(lengths[k]))]
        for i in range(len(robot.tendons)):
            p, q = wp[i, 2 * k + 1], wp[i, 2 * k + 2]
            if np.isnan(p).any():
                continue
            d = (q - p) / np.linalg.norm(q - p)
            # the cut overruns each face by OVERRUN along the channel (a steep helical chord
            # would otherwise wander sideways into the necks)
            over = OVERRUN * float(d[2])
            spec.channels.append(Channel(i, p, d, f - over, float(q[2]) if last else
                                         float(top) + over))
            if last:  # the anchor: from the last way point straight out of the tip face
                spec.channels.append(Channel(i, q, np.array([0.0, 0.0, 1.0]), float(q[2]),
                                             float(top) + OVERRUN))
        specs.append(spec)
    return specs


def prong_solid(geom: JointGeometry, azimuth: float, pivot_z: float, face_z: float) -> mf.Manifold:
    """Neck from the face at ``face_z`` to a lobe about the radial axis at ``azimuth`` through
    (0, 0, pivot_z), clipped to the tube wall."""
    lo, hi = sorted((pivot_z, face_z))
    ro, w = geom.r_outer, geom.neck_half_width
    neck = mf.Manifold.cube((ro + 1, 2 * w, hi - lo + 0.2)).translate((0, -w, lo - 0.1))
    lobe = (mf.Manifold.cylinder(ro + 1, geom.lobe_radius, quality=LOBE_SEGMENTS)
            .rotate((0, 90, 0)).translate((0, 0, pivot_z)))
    wall = tube(geom.r_inner, ro, pivot_z - geom.lobe_radius - 0.2,
                pivot_z + geom.lobe_radius + 0.2) + tube(geom.r_inner, ro, lo - 0.1, hi + 0.1)
    part = (neck + lobe) ^ wall
    # keep the lobe out of the face side's way: clip it to the pivot side of the face
    return part.rotate((0, 0, math.degrees(azimuth)))


def channel_solid(ch: Channel, radius: float) -> mf.Manifold:
    """Cylinder of the channel between its axial heights."""
    a, b = ch.at_z(np.array([ch.z0, ch.z1]))
    length = float(np.linalg.norm(b - a))
    cyl = mf.Manifold.cylinder(length, radius, quality=CHANNEL_SEGMENTS)
    return cyl.transform(_frame(b - a, a))


def _frame(direction: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """3x4 transform taking +z to ``direction`` and the origin to ``origin``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z, origin])


def link_solid(spec: LinkSpec, geom: JointGeometry, channel_radius: float) -> mf.Manifold:
    """The printed part of ``spec``: body + prongs - channels."""
    z0, z1 = spec.body
    parts = [tube(geom.r_link_inner, geom.r_link_outer, z0, z1)]
    for azimuth, pivot_z in spec.prongs:
        face = z0 if pivot_z < z0 else z1
        parts.append(prong_solid(geom, azimuth, pivot_z, face))
    solid = mf.Manifold.batch_boolean(parts, mf.OpType.Add)
    if spec.channels:
        holes = [channel_solid(c, channel_radius) for c in spec.channels]
        solid = mf.Manifold.batch_boolean([solid, *holes], mf.OpType.Subtract)
    return solid
