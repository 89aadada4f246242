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

from ..errors import DescriptionError
from ..io.description import Robot
from .channels import ChannelLimits, channel_limits, crossing_radii
from .crossings import crossing_segments, crossing_spare, outside_clear_radius, passage_clear_bend
from .joint import JointGeometry
from .links import Channel, LinkSpec


@dataclass
class Findings:
    """What the checks measured (mm, rad)."""

    min_web: float
    min_wall: float
    bend_limit: float
    narrowest_slot: float
    passage: str = "bore"                # how the tendons cross the joints (channels.py)
    passage_clearance: float = math.nan  # tendon crossing to the module, straight pose
    # Largest bend (rad, about both axes at once or one) up to which every crossing stays
    # clear of its module, and the first (tendon, joint) to touch it beyond that.
    passage_clear_to: float = math.nan
    first_contact: tuple[str, int] | None = None
    flange_contact: float = math.nan     # tilt (rad) at which neighbouring link faces touch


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
    flange = check_flanges(robot, geom, source)
    passage = check_passages(robot, geom, source)
    wall = math.inf
    for spec in specs:
        wall = min(wall, _check_link(robot, geom, spec, r, man.min_wall, source))
    passage_kind = channel_limits(robot).passage
    if passage_kind == "outside":
        clear_to, contact = check_outside_bend(robot, geom, source)
    else:
        clear_to, contact = passage_clear_bend(robot, geom)
    return Findings(min_web=web, min_wall=wall, bend_limit=geom.realized_bend_limit(),
                    narrowest_slot=geom.narrowest_slot(), passage=passage_kind,
                    passage_clearance=passage, passage_clear_to=clear_to,
                    first_contact=contact, flange_contact=flange)


def check_passages(robot: Robot, geom: JointGeometry, source: str) -> float:
    """Every tendon must cross every joint along the design's passage (``channels``): through
    the joint module's open centre (a radially cut ring has no passage in its wall: a slot
    from edge to edge would cut the ring apart), or outside the module between links wider
    than the tube, with ``min_wall`` of printed face to the module's seat. Returns the
    smallest clearance (mm) from a crossing's channel-sized envelope to the module, straight."""
    lim = channel_limits(robot)
    seg = crossing_segments(robot)
    nearest = crossing_radii(robot)  # a crossing's radius is largest at one of its ends
    farthest = np.hypot(seg[..., 0], seg[..., 1]).max(axis=2)
    for i, name in enumerate(robot.tendon_names):
        for k in range(seg.shape[1]):
            a = seg[i, k, 0]
            if np.isnan(a).any():
                break
            az = math.degrees(math.atan2(a[1], a[0])) % 360
            at = f"tendon {name} crosses joint {k + 1} at radius {{:.2f}} mm, azimuth {az:.0f} deg"
            low, high = float(nearest[i, k]), float(farthest[i, k])
            if lim.passage == "bore" and high > lim.cross_hi + 1e-9:
                raise DescriptionError(source, _tkey(robot, i), at.format(high) + ", "
                                       + _bore_miss(robot, geom, lim, high))
            if lim.passage == "outside" and low < lim.cross_lo - 1e-9:
                where = ("inside the joint module's bore" if low < geom.r_inner else
                         "inside the joint module's wall" if low < geom.r_outer else
                         "too close to the joint module")
                raise DescriptionError(
                    source, _tkey(robot, i), at.format(low) + f", {where} "
                    f"({geom.r_inner:g}..{geom.r_outer:g} mm); with the tendons outside the "
                    f"module (manufacturing.tendon_passage: outside) a tendon must cross "
                    f"{lim.cross_lo:.2f}..{lim.cross_hi:.2f} mm from the axis, its channel "
                    f"keeping manufacturing.min_wall of printed face to the module's seat")
    return float(crossing_spare(robot, geom, np.zeros(2 * robot.n_joints), seg).min())


def _bore_miss(robot: Robot, geom: JointGeometry, lim: ChannelLimits, rho: float) -> str:
    """Why a crossing at ``rho`` cannot pass a bore-passage joint, and what would."""
    cross = f"a tendon must cross within {lim.cross_hi:.2f} mm of the axis"
    if rho < geom.r_inner:
        return f"against the joint module's bore ({geom.r_inner:g} mm); {cross}"
    if rho < geom.r_outer:
        return (f"inside the joint module's wall ({geom.r_inner:g}..{geom.r_outer:g} mm), "
                "which has no passage for it (a laser slot from edge to edge would cut the "
                f"ring apart); {cross}")
    if robot.manufacturing.tendon_passage == "bore":
        why = "manufacturing.tendon_passage is bore"
    elif geom.r_link_outer <= geom.r_outer:
        why = ("the links are no wider than the tube (give manufacturing.link_outer_diameter "
               "to carry tendons outside the module)")
    else:
        why = "other tendons cross inside the tube, so the passage is bore"
    return f"outside the joint module, but {why}; {cross}"


def check_flanges(robot: Robot, geom: JointGeometry, source: str) -> float:
    """The faces of two neighbouring links touch when their tilt reaches
    ``2 atan(half_gap / link radius)`` (the distal face's rim dips to ``face cos t - R sin t``
    in the proximal link's frame), which must stay beyond the joint's own stop, both axes at
    the realized bend limit (tilt ``acos(cos^2 limit)``): the module's relieved edges, not
    the link faces, stop the joint. Returns the flanges' contact tilt (rad)."""
    contact = 2 * math.atan2(geom.face, geom.r_link_outer)
    stop = math.acos(math.cos(geom.realized_bend_limit()) ** 2)
    if contact <= stop + 1e-6:
        widest = 2 * geom.face / math.tan(stop / 2)
        key = ("manufacturing.link_outer_diameter" if geom.r_link_outer > geom.r_outer
               else "joint.half_gap")
        raise DescriptionError(
            source, key, f"links {2 * geom.r_link_outer:g} mm wide touch each other at "
            f"{math.degrees(contact):.1f} deg of bend, before the joint's stop "
            f"({math.degrees(stop):.1f} deg with both axes at "
            f"{math.degrees(geom.realized_bend_limit()):.1f} deg), so the link faces would "
            f"be the stop; links at most {widest:.2f} mm wide, or a larger joint.half_gap")
    return contact


def check_outside_bend(robot: Robot, geom: JointGeometry, source: str
                       ) -> tuple[float, tuple[str, int] | None]:
    """Outside the module, nothing stops a crossing from keeping clear up to the bend limit:
    a crossing that touches the module's outer surface at any pose up to it is an error
    (the bore passage only notes it). Returns ``passage_clear_bend``."""
    clear_to, contact = passage_clear_bend(robot, geom)
    if contact is None:
        return clear_to, None
    name, joint = contact
    lim, man = channel_limits(robot), robot.manufacturing
    least = outside_clear_radius(geom, man.tendon_channel_diameter / 2)
    wide = 2 * (least + man.tendon_channel_diameter / 2 + man.min_wall)
    room = (f"the links allow up to {lim.outer:.2f} mm" if least <= lim.outer else
            f"the links allow only {lim.outer:.2f} mm: manufacturing.link_outer_diameter "
            f"at least {math.ceil(wide * 100) / 100:.2f} mm, or a thinner tube")
    raise DescriptionError(
        source, _tkey(robot, robot.tendon_names.index(name)),
        f"tendon {name}'s crossing of joint {joint} touches the joint module's outer surface "
        f"past {math.degrees(clear_to):.2f} deg of bend (joint.bend_limit "
        f"{robot.joint.bend_limit:g} deg): the straight crossing the model assumes would "
        f"bear on the module; cross at least {least:.2f} mm from the axis ({room})")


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
            side = ("bore (manufacturing.link_inner_diameter)" if inner < outer else
                    "outer surface (manufacturing.link_outer_diameter)"
                    if geom.r_link_outer > geom.r_outer else "outer surface")
            raise DescriptionError(source, _tkey(robot, c.tendon),
                                   f"the channel of tendon {names[c.tendon]} in {spec.name} "
                                   f"leaves {min(inner, outer):.3f} mm to the link's {side}, "
                                   f"below manufacturing.min_wall {min_wall:g} mm; keep the "
                                   f"channel within {lim.inner:.4g}..{lim.outer:.4g} mm of "
                                   "the axis")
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
            if (not ((x > 0) & (reach < geom.neck_half_width)).any() or _in_bore(c, lim.bore)
                    or _beyond_tube(c, lim.seat)):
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


def _beyond_tube(c: Channel, seat: float) -> bool:
    """The channel's cut runs outside the tube (centre line beyond ``seat`` = R_o +
    channel/2), clear of the prongs (which stand in the tube wall only)."""
    p = c.at_z(np.linspace(c.z0, c.z1, 41))
    return bool(np.hypot(p[:, 0], p[:, 1]).min() >= seat - 1e-9)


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
