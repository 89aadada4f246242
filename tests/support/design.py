"""The bundled prototype as `design parts` can build it, for the design tests.

The joint module is a ring cut through the tube's whole wall, so a tendon can cross a joint
only through the module's open centre (a laser slot from edge to edge would cut the ring
apart). The bundled descriptions route their tendons inside the wall, and the description
validator rejects helical radii below the tube's inner radius. So this variant is built in
code: the bundled geometry (tube, joint, links) with the three tendons moved to radius
4.0 mm, where they cross inside the 4.5 mm bore, and 6 mm link bores that give their
channels a printed wall.
"""

from __future__ import annotations

import math
from pathlib import Path

import manifold3d as mf
import numpy as np

import ujtool
from ujtool.design.joint import JointGeometry
from ujtool.design.links import LinkSpec
from ujtool.io.description import tendon_way_points
from ujtool.model.kinematics import link_frames, rot_x, world_way_points

ROOT = Path(__file__).resolve().parents[2]
PROTOTYPE = ROOT / "designs" / "ujtdcr-170.yaml"
BORE_TENDONS = [dict(radius=4.0, azimuth=0.0, twist=0.0),
                dict(radius=4.0, azimuth=20.0, twist=12.0),
                dict(radius=4.0, azimuth=340.0, twist=-12.0)]


def bore_routed(robot: ujtool.Robot | None = None, **manufacturing) -> ujtool.Robot:
    """The prototype (or ``robot``) with tendons through the joint modules' open centre."""
    robot = robot or ujtool.load(PROTOTYPE)
    if robot.joint.half_gap < 5.25:  # the bundled file's 1.5 mm cannot hold a 25 deg relief
        robot = robot.model_copy(update={"joint": robot.joint.model_copy(
            update={"half_gap": 5.25})})
    tendons = [t.model_copy(update=u) for t, u in zip(robot.tendons, BORE_TENDONS, strict=True)]
    man = robot.manufacturing.model_copy(update={"link_inner_diameter": 6.0, **manufacturing})
    return robot.model_copy(update={"tendons": tendons, "manufacturing": man})


def with_tendon(robot: ujtool.Robot, i: int, **update) -> ujtool.Robot:
    tendons = list(robot.tendons)
    tendons[i] = tendons[i].model_copy(update=update)
    return robot.model_copy(update={"tendons": tendons})


def crossing_clearance_through_the_chain(robot, geom, alpha, beta=None) -> float:
    """Independent route to the tendon crossings' clearance (mm, channel-wide; negative:
    into the module): world way points of the posed chain (SPEC kinematics), each crossing
    taken into its module's frame R_{k-1} Rx(alpha_k) at joint k, and per point along it the
    distance to the module's wall (R_i..R_o between the relieved edges at that azimuth).
    ``alpha``: one angle for every joint (with ``beta``), or the whole state q."""
    n = robot.n_joints
    q = np.tile([alpha, beta], n) if beta is not None else np.asarray(alpha)
    frames, origins = link_frames(q, robot.link_lengths)
    wp = world_way_points(q, robot.link_lengths, tendon_way_points(robot))
    worst = np.inf
    for k in range(n):
        module = (np.eye(3) if k == 0 else frames[k - 1]) @ rot_x(q[2 * k])
        for a, b in zip(wp[:, 2 * k], wp[:, 2 * k + 1], strict=True):
            if np.isnan(a).any():
                continue
            for t in np.linspace(0.0, 1.0, 201):
                p = (a + t * (b - a) - origins[k]) @ module
                rho, theta = float(np.hypot(p[0], p[1])), float(np.arctan2(p[1], p[0]))
                lo, hi = float(geom.bottom_edge(theta)), float(geom.top_edge(theta))
                radial = max(geom.r_inner - rho, rho - geom.r_outer)  # < 0 within R_i..R_o
                axial = max(lo - p[2], p[2] - hi)                     # < 0 between the edges
                if radial <= 0 and axial <= 0:  # inside the wall: how deep
                    gap = max(radial, axial)
                else:
                    gap = float(np.hypot(max(radial, 0.0), max(axial, 0.0)))
                worst = min(worst, gap)
    return worst - robot.manufacturing.tendon_channel_diameter / 2


# -- closed forms of the parts' volumes: independent of the solids they check --------------

def module_volume_estimate(geom: JointGeometry) -> float:
    """Closed form of the module's volume (mm^3): the band between the two relieved edges,
    (4 pi face - 8 R_o sin lam) / cos lam in (rad x mm), times (R_o^2 - R_i^2)/2, minus the
    four keyholes' area inside the band (polygon area of the same definition)."""
    lam = geom.bend_limit
    band = (4 * math.pi * geom.face - 8 * geom.r_outer * math.sin(lam)) / math.cos(lam)
    th = np.linspace(-np.pi / 4, 7 * np.pi / 4, 20001)
    band_cs = mf.CrossSection.non_zero([np.vstack([np.stack([th, geom.bottom_edge(th)], axis=1),
                              np.stack([th, geom.top_edge(th)], axis=1)[::-1]])])
    holes = sum((mf.CrossSection.non_zero([geom.keyhole(k)]) ^ band_cs).area() for k in range(4))
    return (band - holes) * (geom.r_outer ** 2 - geom.r_inner ** 2) / 2


def link_volume_estimate(spec: LinkSpec, geom: JointGeometry, channel_radius: float) -> float:
    """Volume (mm^3) from the part's definition in closed form: tube body, plus per prong
    the neck and lobe sections in the (tangential y, axial z) plane weighted by the wall's
    radial depth t(y) = sqrt(R_o^2 - y^2) - sqrt(R_i^2 - y^2) (1-D quadrature), minus the
    channels (pi r^2 x body length / cos tilt). The body runs from the link's bore to its
    outer radius (wider than the tube for links that carry tendons outside the module)."""
    ro, ri, w, rl = geom.r_outer, geom.r_inner, geom.neck_half_width, geom.lobe_radius
    z0, z1 = spec.body
    vol = math.pi * (geom.r_link_outer ** 2 - geom.r_link_inner ** 2) * (z1 - z0)
    y = np.linspace(-rl, rl, 4001)
    depth = np.sqrt(ro ** 2 - y ** 2) - np.sqrt(ri ** 2 - y ** 2)
    half_chord = np.sqrt(np.clip(rl ** 2 - y ** 2, 0, None))
    neck = np.abs(y) <= w
    for _, pivot_z in spec.prongs:
        length = abs((z0 if pivot_z < z0 else z1) - pivot_z)
        # neck |y| <= w from the pivot to the face, lobe disc radius rl; minus their overlap
        section = 2 * half_chord + np.where(neck, length - half_chord, 0.0)
        vol += float(np.trapezoid(section * depth, y))
    for c in spec.channels:
        lo, hi = max(c.z0, z0), min(c.z1, z1)
        vol -= math.pi * channel_radius ** 2 * (hi - lo) / c.direction[2]
    return vol
