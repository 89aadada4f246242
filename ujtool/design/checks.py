"""Manufacturability checks of `design parts`: one-line DescriptionErrors naming the key.

Each check measures the geometry (not a rule of thumb) and says what would be valid.
``check_design`` also marks channels that run centred through a pivot neck (a hollow
pivot: the channel is continued through the neck and lobe) and returns what it found.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..description import Robot, tendon_way_points
from ..errors import DescriptionError
from ..model.kinematics import rot_x, rot_y
from .channels import channel_limits
from .joint import JointGeometry
from .links import Channel, LinkSpec


@dataclass
class Findings:
    """What the checks measured (mm, rad)."""

    min_web: float
    min_wall: float
    bend_limit: float
    narrowest_slot: float
    passage_clearance: float = math.nan  # tendon crossing to the module's bore, straight pose
    # Largest bend (rad, about both axes at once) up to which every crossing stays clear of
    # the module's bore, and the first (tendon, joint) to touch it beyond that.
    passage_clear_to: float = math.nan
    first_contact: tuple[str, int] | None = None


def _max_realizable(robot: Robot, geom: JointGeometry, body_min: float) -> float:
    lo, hi = 0.0, 89.0
    shortest = float(robot.link_lengths.min())
    for _ in range(40):
        mid = (lo + hi) / 2
        g = JointGeometry(**{**geom.__dict__, "bend_limit": math.radians(mid)})
        g = JointGeometry(**{**g.__dict__, "face": g.min_face})
        ok = shortest - 2 * g.face >= body_min and _slot_fits(g)
        lo, hi = (mid, hi) if ok else (lo, mid)
    return lo


def _max_face(geom: JointGeometry) -> float:
    lo, hi = geom.min_face, geom.min_face + 50.0
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _slot_fits(JointGeometry(**{**geom.__dict__, "face": mid})) \
            else (lo, mid)
    return lo


def _slot_fits(g: JointGeometry) -> bool:
    # the x-axis neck slot must stay inside its quarter where it leaves the module's edge
    depth = -float(g.bottom_edge(np.array(math.pi / 4)))
    return bool(g.slot_half_width(np.array(depth)) <= g.r_inner * math.sin(math.pi / 4)
                and g.socket_radius < g.r_inner * math.sin(math.pi / 8))


def _pivots_do_not_fit(robot: Robot, geom: JointGeometry, shortest: float, body_min: float,
                       fail: Callable[[str, str], None]) -> None:
    """Name what keeps even a straight joint from being cut in this tube: the sockets in
    the bore, the links' length, or the neck slots (the conditions of ``_max_realizable``
    as the bend goes to zero)."""
    man, sin8 = robot.manufacturing, math.sin(math.pi / 8)
    face = JointGeometry(**{**geom.__dict__, "bend_limit": 0.0}).min_face
    if geom.socket_radius >= geom.r_inner * sin8:
        most = geom.r_inner * sin8 - man.pivot_clearance
        fail("manufacturing.pivot_radius",
             f"{man.pivot_radius:g} mm pivots (sockets {geom.socket_radius:g} mm) do not fit "
             f"a {robot.tube.inner_diameter:g} mm bore: four sockets need a radius below "
             f"{geom.r_inner * sin8:.2f} mm (bore radius x sin 22.5 deg); pivot_radius "
             f"under {max(most, 0.0):.2f} mm, or tube.inner_diameter over "
             f"{2 * geom.socket_radius / sin8:.2f} mm")
    if shortest - 2 * face < body_min:
        fail("links", f"links of {shortest:g} mm are too short for this joint module even "
             f"straight: its sockets need faces {face:.2f} mm from each joint centre and "
             f"2 x manufacturing.min_wall of body between them; at least "
             f"{math.ceil((2 * face + body_min) * 100) / 100:.2f} mm")
    fail("manufacturing.neck_width",
         f"{man.neck_width:g} mm necks need slots wider than a quarter of the "
         f"{robot.tube.inner_diameter:g} mm bore allows at any bend; use a narrower neck")


def check_design(robot: Robot, geom: JointGeometry, specs: list[LinkSpec],
                 source: str) -> Findings:
    """Raise DescriptionError for the first violated constraint; extend hollow-pivot channels."""
    man = robot.manufacturing

    def fail(key: str, msg: str) -> None:
        raise DescriptionError(source, key, msg)

    n = robot.n_joints
    body_min = 2 * man.min_wall
    shortest = float(robot.link_lengths[:-1].min()) if n > 1 else math.inf
    least = JointGeometry(**{**geom.__dict__, "face": geom.min_face})
    if shortest - 2 * least.face < body_min or not _slot_fits(least):
        best = _max_realizable(robot, geom, body_min)
        if best < 0.05:  # no bend at all: the pivots themselves do not fit this tube
            _pivots_do_not_fit(robot, geom, shortest, body_min, fail)
        fail("joint.bend_limit", f"{robot.joint.bend_limit:g} deg cannot be realized by this "
             f"tube: the relief needs link faces {least.face:.2f} mm from each joint centre "
             f"(links of {shortest:g} mm) and neck slots within a quarter turn; at most "
             f"{best:.1f} deg with these manufacturing settings")
    half_gap = robot.joint.half_gap
    if half_gap < geom.min_face - 5e-3:
        fail("joint.half_gap", f"{half_gap:g} mm is too small for a {robot.joint.bend_limit:g} "
             f"deg bend in a {robot.tube.outer_diameter:g} mm tube with this joint module; need "
             f"at least {math.ceil(geom.min_face * 100) / 100:.2f} mm")
    if shortest - 2 * geom.face < body_min or not _slot_fits(geom):
        most = min((shortest - body_min) / 2, _max_face(geom))
        fail("joint.half_gap", f"{half_gap:g} mm leaves links of {shortest:g} mm less than "
             f"2 x manufacturing.min_wall ({body_min:g} mm) of body, or overruns the neck "
             f"slots; at most {math.floor(most * 100) / 100:.2f} mm")
    if geom.narrowest_slot() < man.kerf:
        fail("manufacturing.neck_width", f"the neck slot ({geom.narrowest_slot():.3f} mm) is "
             f"narrower than the kerf ({man.kerf:g} mm); widen the neck")
    web = geom.webs()
    if web < man.min_web - 1e-6:
        key = ("manufacturing.socket_web" if man.socket_web < man.min_web
               else "manufacturing.min_web")
        fail(key, f"the joint module's narrowest web is {web:.3f} mm, below min_web "
             f"{man.min_web:g} mm; raise manufacturing.socket_web (and joint.half_gap with it) "
             "or lower joint.bend_limit")
    r = man.tendon_channel_diameter / 2
    if geom.r_link_inner > geom.r_inner + 1e-9:
        fail("manufacturing.link_inner_diameter", f"{2 * geom.r_link_inner:g} mm is wider than "
             f"the tube's bore ({2 * geom.r_inner:g} mm); the links would not seat the lobes")
    passage = check_passages(robot, geom, r, source)
    wall = math.inf
    for spec in specs:
        wall = min(wall, _check_link(robot, geom, spec, r, man.min_wall, source))
    clear_to, contact = passage_clear_bend(robot, geom)
    return Findings(min_web=web, min_wall=wall, bend_limit=geom.realized_bend_limit(),
                    narrowest_slot=geom.narrowest_slot(), passage_clearance=passage,
                    passage_clear_to=clear_to, first_contact=contact)


def crossing_segments(robot: Robot) -> np.ndarray:
    """Each tendon's straight segment across each joint at the straight pose, (m, n, 2, 3) mm
    in joint k's frame: from link k-1's distal way point (the base point for joint 1) to link
    k's proximal one. NaN past a tendon's end link."""
    wp = tendon_way_points(robot)
    lengths = robot.link_lengths
    start = wp[:, 0:-1:2].copy()
    start[:, 1:, 2] -= lengths[:-1]
    return np.stack([start, wp[:, 1::2]], axis=2)


def check_passages(robot: Robot, geom: JointGeometry, r: float, source: str) -> float:
    """Every tendon must cross every joint module through its open centre: a radially cut
    ring has no other passage (a slot from edge to edge would cut the ring apart). Returns
    the smallest clearance (mm) from a crossing's channel-sized envelope to the bore."""
    limit = channel_limits(robot).passage  # radius a crossing's centre line may reach
    seg = crossing_segments(robot)
    t = np.linspace(0.0, 1.0, 21)[:, None]
    best = math.inf
    for i, name in enumerate(robot.tendon_names):
        for k in range(seg.shape[1]):
            a, b = seg[i, k]
            if np.isnan(a).any():
                break
            pts = a + t * (b - a)
            rho = np.hypot(pts[:, 0], pts[:, 1])
            spare = geom.r_inner - float(rho.max()) - r
            if rho.max() > limit + 1e-9:
                az = math.degrees(math.atan2(pts[0, 1], pts[0, 0])) % 360
                where = ("inside the joint module's wall" if rho.max() >= geom.r_inner
                         else "against the joint module's bore")
                raise DescriptionError(
                    source, _tkey(robot, i),
                    f"tendon {name} crosses joint {k + 1} at radius {rho.max():.2f} mm, "
                    f"azimuth {az:.0f} deg, {where} ({geom.r_inner:g}..{geom.r_outer:g} mm), "
                    f"which has no passage for it (a laser slot from edge to edge would cut "
                    f"the ring apart); a tendon must cross within "
                    f"{limit:.2f} mm of the axis")
            best = min(best, spare)
    return best


#: Points along each crossing (the largest radius is where it leaves the module: 0.05 mm
#: along a 10 mm crossing).
CROSSING_SAMPLES = 201
#: Poses (signs of alpha, beta) where a crossing swings furthest from the module's axis.
_EXTREMES = np.array([(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)])


def crossing_radius(robot: Robot, geom: JointGeometry, q: np.ndarray
                    ) -> tuple[float, int, int]:
    """Largest distance (mm) from its joint module's axis of any tendon crossing, counted
    where the crossing is within the module's height, at the joint angles ``q``
    ([alpha_1, beta_1, ...], rad); and the (tendon, joint) index where it occurs.

    The module of joint k turns with alpha_k about link k-1's x axis and link k with beta_k
    about the module's y axis (SPEC: R_k = R_{k-1} Rx(alpha) Ry(beta)), so in the module's
    frame the crossing runs from Rx(alpha)^T a to Ry(beta) b.
    """
    seg = crossing_segments(robot)
    m, n = seg.shape[:2]
    alpha, beta = np.asarray(q, dtype=float).reshape(n, 2).T
    rx, ry = rot_x(alpha), rot_y(beta)
    a = np.einsum("kji,mkj->mki", rx, seg[:, :, 0])          # Rx(alpha)^T a
    b = np.einsum("kij,mkj->mki", ry, seg[:, :, 1])          # Ry(beta) b
    t = np.linspace(0.0, 1.0, CROSSING_SAMPLES)[:, None]
    pts = a[:, :, None] + t * (b - a)[:, :, None]            # (m, n, samples, 3)
    theta = np.arctan2(pts[..., 1], pts[..., 0])
    inside = (pts[..., 2] >= geom.bottom_edge(theta)) & (pts[..., 2] <= geom.top_edge(theta))
    rho = np.where(inside, np.hypot(pts[..., 0], pts[..., 1]), 0.0)
    rho = np.nan_to_num(rho, nan=0.0).max(axis=2)            # NaN: past a tendon's end
    i, k = np.unravel_index(int(np.argmax(rho)), (m, n))
    return float(rho[i, k]), int(i), int(k)


def crossing_clearance(robot: Robot, q: np.ndarray, geom: JointGeometry | None = None
                       ) -> tuple[float, str, int]:
    """At joint angles ``q`` (rad): the smallest clearance (mm; negative: it touches) of a
    tendon crossing, as wide as a tendon channel, to its joint module's bore; and that
    tendon's name and joint number (1-based)."""
    geom = geom or JointGeometry.from_robot(robot)
    rho, i, k = crossing_radius(robot, geom, q)
    return channel_limits(robot).bore - rho, robot.tendon_names[i], k + 1


def passage_clear_bend(robot: Robot, geom: JointGeometry, step_deg: float = 0.25
                       ) -> tuple[float, tuple[str, int] | None]:
    """Largest bend (rad, both axes at once, in ``step_deg`` steps up to the realized bend
    limit) at which every crossing, as wide as a tendon channel, stays clear of the joint
    modules' bore; beyond it a tendon touches a module, a contact the straight-crossing
    model does not have. Also the first (tendon name, joint number) to touch, or None."""
    top = geom.realized_bend_limit()
    bends = np.append(np.arange(math.radians(step_deg), top, math.radians(step_deg)), top)
    clear = 0.0
    for bend in bends:
        for signs in _EXTREMES:
            spare, name, joint = crossing_clearance(
                robot, np.tile(signs * bend, robot.n_joints), geom)
            if spare < -1e-9:
                return clear, (name, joint)
        clear = float(bend)
    return clear, None


def _tkey(robot: Robot, i: int) -> str:
    return f"tendons[{i}]"


def _check_link(robot: Robot, geom: JointGeometry, spec: LinkSpec, r: float,
                min_wall: float, source: str) -> float:
    names = robot.tendon_names
    lim = channel_limits(robot)  # the same radii `design routing` searches within
    z0, z1 = spec.body
    wall = math.inf
    pts: list[tuple[int, np.ndarray]] = []
    for c in spec.channels:
        p = c.at_z(np.linspace(max(z0, c.z0), min(z1, c.z1), 61))
        rho = np.hypot(p[:, 0], p[:, 1])
        inner = float(rho.min() - lim.inner) + min_wall
        outer = float(lim.outer - rho.max()) + min_wall
        if min(inner, outer) < min_wall - 1e-9:
            side = "inner" if inner < outer else "outer"
            raise DescriptionError(source, _tkey(robot, c.tendon),
                                   f"the channel of tendon {names[c.tendon]} in {spec.name} "
                                   f"leaves {min(inner, outer):.3f} mm to the tube's {side} "
                                   f"wall, below manufacturing.min_wall {min_wall:g} mm; keep "
                                   f"the channel within {lim.inner:g}..."
                                   f"{lim.outer:g} mm of the axis")
        wall = min(wall, inner, outer)
        pts.append((c.tendon, p))
    for a in range(len(pts)):
        for b in range(a + 1, len(pts)):
            (ta, pa), (tb, pb) = pts[a], pts[b]
            if ta == tb:  # one tendon's chord and its anchor bore
                continue
            gap = float(_segment_distance(pa, pb)) - 2 * r
            if gap < min_wall - 1e-9:
                what = "intersects" if gap < 0 else f"comes within {gap:.3f} mm of"
                raise DescriptionError(source, _tkey(robot, tb),
                                       f"the channel of tendon {names[tb]} {what} the "
                                       f"channel of {names[ta]} in {spec.name} (need "
                                       f"manufacturing.min_wall {min_wall:g} mm between them)")
            wall = min(wall, gap)
    for azimuth, pivot_z in spec.prongs:
        face = z0 if pivot_z < z0 else z1
        lo, hi = sorted((pivot_z, face))
        top = pivot_z - geom.lobe_radius if pivot_z < face else pivot_z + geom.lobe_radius
        for c in spec.channels:
            p = c.at_z(np.linspace(lo - geom.lobe_radius, hi, 41))
            cs, sn = math.cos(azimuth), math.sin(azimuth)
            x, y = p[:, 0] * cs + p[:, 1] * sn, -p[:, 0] * sn + p[:, 1] * cs
            reach = np.abs(y) - r
            if not ((x > 0) & (reach < geom.neck_half_width)).any() or _in_bore(c, lim.bore):
                continue
            spare = geom.neck_half_width - float(np.abs(y).max()) - r
            if spare < min_wall - 1e-9:
                raise DescriptionError(source, _tkey(robot, c.tendon),
                                       f"the channel of tendon {names[c.tendon]} in "
                                       f"{spec.name} cuts the pivot neck at azimuth "
                                       f"{math.degrees(azimuth):g} deg ({spare:.3f} mm wall "
                                       f"left, need {min_wall:g}); move it at least "
                                       f"{geom.neck_half_width + r + min_wall:.2f} mm off the "
                                       "pivot or onto its centre")
            wall = min(wall, spare)
            # a hollow pivot: the channel continues through the neck and out of the lobe
            if pivot_z < face:
                c.z0 = min(c.z0, top - 0.5)
            else:
                c.z1 = max(c.z1, top + 0.5)
    return wall


def _in_bore(c: Channel, bore: float) -> bool:
    """The channel's cut runs inside the module's bore (centre line within ``bore`` =
    R_i - channel/2), clear of the prongs (which stand in the tube wall only)."""
    p = c.at_z(np.linspace(c.z0, c.z1, 41))
    return bool(np.hypot(p[:, 0], p[:, 1]).max() <= bore + 1e-9)


def _segment_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two sampled lines (N, 3), refined on the closest pair."""
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    u, v = a[-1] - a[0], b[-1] - b[0]
    w0 = a[0] - b[0]
    aa, bb, cc, dd, ee = u @ u, u @ v, v @ v, u @ w0, v @ w0
    den = aa * cc - bb * bb
    if den < 1e-12:
        return float(d[i, j])
    s = np.clip((bb * ee - cc * dd) / den, 0, 1)
    t = np.clip((aa * ee - bb * dd) / den, 0, 1)
    return float(min(d[i, j], np.linalg.norm(a[0] + s * u - b[0] - t * v)))
