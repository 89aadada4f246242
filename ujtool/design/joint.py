"""The synovial universal joint module: one geometry definition, flat pattern and solid.

The module is a ring cut from the tube. Both pivot pairs lie on its mid-plane (z = 0, the
joint centre), so both joint axes pass through the joint centre exactly as SPEC section 2
assumes (no axial offset). The x-axis pair (azimuth 0 and 180 deg) takes lobes of the
proximal link, the y-axis pair (90 and 270 deg) lobes of the distal link.

Everything is defined in tube coordinates ``(theta, z)`` (rad, mm); every cut is radial
(a rotary-axis tube laser). ``cut_regions`` is the single definition: the flat pattern
(``outline``) is the tube strip minus these regions, the solid (``module_solid``) is the
tube minus the same regions extruded radially. Unrolled coordinates are ``u = R_o theta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d as mf
import numpy as np

from ..io.description import Robot

Array = np.ndarray
TUBE_SEGMENTS = 144        # facets of a tube cylinder (chord sag < 0.002 mm at 15 mm)
EDGE_STEP = math.radians(1.0)  # sampling of curved cut edges
SEAM = math.pi / 4         # azimuth of the pattern's seam: between two pivots, no cut there


@dataclass(frozen=True)
class JointGeometry:
    """Parameters of the joint module, all derived from the description (mm, rad).

    ``face`` is the distance from the joint centre to the flat end face of each link: the
    description's ``joint.half_gap``, so the SPEC way points (z = half_gap) lie on the faces.
    The relieved edges are cut so that their gap to those faces closes exactly at
    ``bend_limit``; that needs ``face >= min_face`` (checked by ``check_design``).
    """

    r_outer: float
    r_inner: float
    bend_limit: float
    lobe_radius: float
    clearance: float
    socket_web: float
    neck_half_width: float
    stop_margin: float
    kerf: float
    face: float
    r_link_inner: float  # bore of the printed links (mm), <= r_inner
    r_link_outer: float  # outer radius of the printed links (mm), >= r_outer

    @classmethod
    def from_robot(cls, robot: Robot) -> JointGeometry:
        m = robot.manufacturing
        return cls(r_outer=robot.tube.outer_diameter / 2, r_inner=robot.tube.inner_diameter / 2,
                   bend_limit=math.radians(robot.joint.bend_limit), lobe_radius=m.pivot_radius,
                   clearance=m.pivot_clearance, socket_web=m.socket_web,
                   neck_half_width=m.neck_width / 2, stop_margin=math.radians(m.stop_margin),
                   kerf=m.kerf, face=robot.joint.half_gap,
                   r_link_inner=(m.link_inner_diameter or robot.tube.inner_diameter) / 2,
                   r_link_outer=robot.outer_diameter / 2)

    @property
    def socket_radius(self) -> float:
        return self.lobe_radius + self.clearance

    @property
    def min_face(self) -> float:
        """Smallest joint-centre-to-face distance (mm) that realizes the bend limit: the
        relieved edge at the other axis's pivot (|sin| or |cos| = 1) must still leave
        ``socket_web`` of material beyond the socket, (face - R_o sin lam)/cos lam >= socket
        radius + socket_web."""
        lam = self.bend_limit
        return (self.socket_radius + self.socket_web) * math.cos(lam) + self.r_outer * math.sin(lam)

    @property
    def socket_web_realized(self) -> float:
        """Material (mm) between a socket and the module's edge at that socket's azimuth."""
        lam = self.bend_limit
        return (self.face - self.r_outer * math.sin(lam)) / math.cos(lam) - self.socket_radius

    @property
    def z_far(self) -> float:
        """Half height of the tube piece the module is cut from (mm)."""
        return self.face / math.cos(self.bend_limit) + 0.5

    def bottom_edge(self, theta: Array) -> Array:
        """z of the module's lower edge: rotating about x by the bend limit brings its outer
        corner exactly onto the proximal link's face at z = -face."""
        lam = self.bend_limit
        return (-self.face + self.r_outer * np.abs(np.sin(theta)) * math.sin(lam)) / math.cos(lam)

    def top_edge(self, theta: Array) -> Array:
        """z of the module's upper edge (the same about y, against the distal link's face)."""
        lam = self.bend_limit
        return (self.face - self.r_outer * np.abs(np.cos(theta)) * math.sin(lam)) / math.cos(lam)

    def slot_half_width(self, depth: Array) -> Array:
        """Tangential half width (mm, at the inner surface, where a radial cut is narrowest)
        the neck slot needs at ``depth`` from the pivot axis: the neck swings by
        bend limit + stop margin without touching it."""
        swing = self.bend_limit + self.stop_margin
        return (self.neck_half_width + self.clearance) / math.cos(swing) + depth * math.tan(swing)

    # -- the one geometry definition ------------------------------------------------------
    def keyhole(self, pivot: int) -> Array:
        """Socket circle + flared neck slot of pivot 0..3 (azimuth pivot*90 deg), (N, 2)
        polygon in (theta, z), counter-clockwise. Pivots 0, 2 open down, 1, 3 up."""
        centre = pivot * math.pi / 2
        sign = -1.0 if pivot % 2 == 0 else 1.0
        ri, rs = self.r_inner, self.socket_radius
        t = np.linspace(0, 2 * np.pi, 97)[:-1]
        # the socket is a circle of radius rs at the inner surface: wider further out,
        # so the printed lobe (a cylinder about the pivot axis) fits at every radius
        circle = np.stack([centre + np.arcsin(np.clip(rs * np.cos(t) / ri, -1, 1)),
                           rs * np.sin(t)], axis=1)
        depth = np.linspace(0.0, self.z_far + 1.0, 40)
        half = np.arcsin(np.clip(self.slot_half_width(depth) / ri, -1, 1))
        right = np.stack([centre + half, sign * depth], axis=1)
        left = np.stack([centre - half, sign * depth], axis=1)[::-1]
        slot = np.vstack([right, left])
        if sign > 0:
            slot = slot[::-1]
        cs = _cs([circle]) + _cs([slot])
        return _largest(cs.to_polygons())

    def cut_regions(self) -> list[Array]:
        """Every radial cut of the module as polygons in (theta, z), one per quarter of the
        circumference (quarter k centred on pivot k), slightly overlapping."""
        out = []
        zf = self.z_far + 1.0
        for k in range(4):
            c = k * math.pi / 2
            th = np.arange(c - math.pi / 4 - 0.02, c + math.pi / 4 + 0.02 + 1e-9, EDGE_STEP)
            below = np.vstack([np.stack([th, self.bottom_edge(th)], axis=1)[::-1],
                               [[th[0], -zf], [th[-1], -zf]]])
            above = np.vstack([np.stack([th, self.top_edge(th)], axis=1),
                               [[th[-1], zf], [th[0], zf]]])
            cs = _cs([below[::-1]]) + _cs([above]) + _cs([self.keyhole(k)])
            out.extend(cs.to_polygons())
        return out

    def outline(self) -> list[Array]:
        """The flat pattern: material of the module unrolled, polygons in (u, z) mm,
        u from ``R_o * SEAM`` over one circumference (the seam edges are not cuts)."""
        strip = mf.CrossSection.square((2 * math.pi, 2 * self.z_far)).translate(
            (SEAM, -self.z_far))
        cuts = mf.CrossSection()
        for poly in self.cut_regions():
            for shift in (-2 * math.pi, 0.0, 2 * math.pi):
                cuts = cuts + _cs([poly + [shift, 0.0]])
        material = strip - cuts
        return [np.column_stack([p[:, 0] * self.r_outer, p[:, 1]]) for p in material.to_polygons()]

    # -- measured properties ---------------------------------------------------------------
    def realized_bend_limit(self) -> float:
        """Smallest rotation (rad) about either axis at which a module corner of the pattern
        meets a link face, or the neck meets its slot (stop margin past the limit)."""
        best = self.bend_limit + self.stop_margin
        for poly in self.outline():
            theta, z = poly[:, 0] / self.r_outer, poly[:, 1]
            for lever, height in ((np.abs(np.sin(theta)), -z), (np.abs(np.cos(theta)), z)):
                y = self.r_outer * lever
                keep = (height > 0) & (y > self.neck_half_width + self.clearance)
                h, y = height[keep], y[keep]
                reach = np.hypot(h, y)
                ok = reach >= self.face  # nearer points never reach the face
                # h cos a + y sin a = face  <=>  reach cos(a - phi) = face, phi = atan2(y, h)
                contact = np.arctan2(y[ok], h[ok]) - np.arccos(self.face / reach[ok])
                if contact.size:
                    best = min(best, float(contact.min()))
        return best

    def webs(self) -> float:
        """Narrowest material (mm) between the lower and the upper cut, measured at the inner
        surface, where tangential widths of a radial cut are smallest."""
        lower: list[Array] = []
        upper: list[Array] = []
        for poly in self.cut_regions():
            pts = _dense(poly)
            (lower if poly[:, 1].mean() < 0 else upper).append(pts)
        from scipy.spatial import cKDTree

        a, b = np.vstack(lower), np.vstack(upper)
        scale = np.array([self.r_inner, 1.0])
        dist, _ = cKDTree(b * scale).query(a * scale)
        return float(dist.min())

    def slot_exit(self) -> float:
        """Depth (mm from the pivot's centre line) at which a neck slot leaves its socket,
        the keyhole's narrowest point: at the bore the socket is a circle of radius r_s and
        the slot's half width h(z) = a + b z, so (a + b z)^2 + z^2 = r_s^2."""
        a = float(self.slot_half_width(np.array(0.0)))
        b = float(self.slot_half_width(np.array(1.0))) - a
        rs = self.socket_radius
        disc = (a * b) ** 2 - (1 + b * b) * (a * a - rs * rs)
        return max(0.0, (-a * b + math.sqrt(max(disc, 0.0))) / (1 + b * b))

    def narrowest_slot(self) -> float:
        """Narrowest laser slot (mm): the neck slot where it leaves the socket, at the bore
        (where a radial cut is narrowest); inside the socket there is no slot to cut."""
        return 2 * float(self.slot_half_width(np.array(self.slot_exit())))


def _cs(polys: list[Array]) -> mf.CrossSection:
    """Cross-section of (possibly overlapping) polygons, read by the non-zero winding rule."""
    return mf.CrossSection.non_zero([np.asarray(p, dtype=float) for p in polys])


def _largest(polys: list[Array]) -> Array:
    return max(polys, key=lambda p: abs(_area(p)))


def _area(p: Array) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _dense(poly: Array, step: float = 0.002) -> Array:
    """Boundary of a (theta, z) polygon resampled every ``step`` (rad-or-mm)."""
    closed = np.vstack([poly, poly[:1]])
    out = []
    for p, q in zip(closed[:-1], closed[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(q - p)) / step)))
        out.append(p + (q - p) * np.linspace(0, 1, n, endpoint=False)[:, None])
    return np.vstack(out)


def radial_extrusion(polys: list[Array], r_inner: float, r_outer: float,
                     refine: float = 1.0) -> mf.Manifold:
    """Solid swept by (theta, z) polygons along every radius from r_inner to r_outer."""
    if not polys:
        return mf.Manifold()
    scale = r_outer  # work in unrolled mm so refine_to_length is isotropic at the surface
    cs = _cs([np.column_stack([p[:, 0] * scale, p[:, 1]]) for p in polys])
    prism = mf.Manifold.extrude(cs, r_outer - r_inner).refine_to_length(refine)

    def warp(v: Array) -> Array:
        theta, rho = v[:, 0] / scale, r_inner + v[:, 2]
        return np.column_stack([rho * np.cos(theta), rho * np.sin(theta), v[:, 1]])

    return prism.warp_batch(warp)


def tube(r_inner: float, r_outer: float, z0: float, z1: float) -> mf.Manifold:
    """Tube section between z0 and z1 (mm)."""
    h = z1 - z0
    outer = mf.Manifold.cylinder(h, r_outer, quality=TUBE_SEGMENTS)
    inner = mf.Manifold.cylinder(h + 2, r_inner, quality=TUBE_SEGMENTS).translate(
        (0, 0, -1))
    return (outer - inner).translate((0, 0, z0))


def module_solid(geom: JointGeometry) -> mf.Manifold:
    """The joint module: the flat pattern's material wrapped radially onto the tube.

    Wrapped as two half-turn pieces (a whole turn cannot be warped in one piece: its seam
    faces would coincide unjoined); they overlap by 0.05 mm half a turn from the seam, where
    both carry the very same outline, so their union is one watertight solid.
    """
    half, overlap = math.pi * geom.r_outer, 0.05
    pieces = []
    for k in range(2):
        window = mf.CrossSection.square((half + 2 * overlap, 4 * geom.z_far)).translate(
            (geom.r_outer * SEAM + k * half - overlap, -2 * geom.z_far))
        part = _cs(geom.outline()) ^ window
        polys = [np.column_stack([q[:, 0] / geom.r_outer, q[:, 1]]) for q in part.to_polygons()]
        pieces.append(radial_extrusion(polys, geom.r_inner, geom.r_outer))
    return mf.Manifold.batch_boolean(pieces, mf.OpType.Add)
