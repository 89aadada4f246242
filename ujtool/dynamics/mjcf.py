"""The designed robot as a MuJoCo model (MJCF), optionally inside a tube.

One body per link in ujtool's own frames (docs/model.md): link k's body sits at joint k's
centre, its two hinges there in ujtool's axis order (alpha about the proximal link's x, then
beta about y turned by alpha: MuJoCo applies a body's joints in order, each about its axis
turned by the ones before, which is ``R_k = R_{k-1} Rx(alpha_k) Ry(beta_k)``), limited to the
joint's realized bend limit, with the physical bending stiffness and damping of
``physics`` (docs/description.md) and the description's joint effects: per-segment or
graded stiffness, a set bend (``rest_bend``: each hinge's ``springref``) and Coulomb
friction in the joints (``joint_friction``: ``frictionloss``, the reference stiffness times
the friction angle). Masses and inertias are the parts' (``bodies``).

Tendons are spatial tendons through a site at **every** way point of the description, so
helical and way-point routings are exact. Each servo tendon has a position actuator named
after it that only pulls (force range [-F, 0], F the servo's torque limit over its spool
radius); its control is the tendon's length, so a displacement d is the control
``rest_length_<tendon> - d`` (a ``custom`` numeric, metres). The actuator's stiffness is the
tendon's with its servo: ``model.stretch`` (mm^2) is the tendon's compliance over the joint
stiffness, so kp = joint stiffness / stretch, or ``physics.tendon_stiffness`` when stretch is
0; the model's static displacement ``d - T / kp`` is then exactly ujtool's stretched one.
MuJoCo's tendons slide without friction: the Capstan friction of ``model.friction`` is not
in the file (docs/locomote.md says what that leaves out).

SI units throughout (m, kg, s, N). The base frame is ujtool's base frame: fixed to the world
for `export`, free (a free joint) inside a tube.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..io.description import Robot, tendon_way_points
from ..model.kinematics import world_way_points
from .bodies import Bodies, MassProperties
from .contact import SoftConstraint
from .tube import Wall

Array = NDArray[np.float64]

MM = 1e-3
#: A joint's stop (two link faces meeting at the bend limit, about a link radius from the
#: joint axis) is this many times stiffer than the joint's bending: printed faces of
#: 1e5..1e6 N/m at 5..8 mm give 10 to 100 times the backbone's 0.46 N m/rad.
STOP_STIFFNESS = 50.0
#: The contact force (N) at which an exported wall's Hertz stiffness is linearized
#: (``locomote`` then follows each link's own force).
NOMINAL_CONTACT_N = 1.0
#: While the gait's ramp curls the robot, a hand holds its base along the tube's axis with
#: up to this force (N): the tether's line then has this dry friction. It lets go (the
#: line's friction becomes the tether's drag) when the gait reaches full amplitude; the
#: base may roll meanwhile.
HOLD_N = 100.0


@dataclass(frozen=True)
class Numerics:
    """How the scene is integrated (docs/locomote.md, "Numerics"): the time step (s), the
    friction cones' refinement (``impratio``) and the no-slip iterations that remove
    MuJoCo's creep at sticking contacts. Masses, inertias and gravity are the robot's own;
    contacts and joint stops have physical stiffnesses (``contact.soft_constraint``), so
    the step is the one numerical choice the answer may depend on, and
    ``locomote --check-numerics`` halves it."""

    timestep: float = 5e-4
    impratio: float = 10.0
    noslip_iterations: int = 5

    def halved(self) -> Numerics:
        return replace(self, timestep=self.timestep / 2)


#: The default numerics (the module-level instance the signatures' defaults share).
DEFAULT_NUMERICS = Numerics()


@dataclass(frozen=True)
class Placement:
    """Where the robot lies: in the tube's ``wall``, its base at ``start_mm`` (world frame),
    ``pointing`` -1 tip first down the axis; the tube's entrance, where the tether leaves
    it, at ``entrance_mm`` on the axis, the tether's drag ``tether_drag_n`` (the most its
    friction holds; 0 without a tether); ``tethered``: whether there is one."""

    wall: Wall
    pointing: int
    start_mm: Array
    entrance_mm: float = 0.0
    tether_drag_n: float = 0.0
    tethered: bool = False


@dataclass(frozen=True)
class Softness:
    """The physical constraints as MuJoCo's parameters: each hinge's stop (2n) and each
    body's wall contact (base and links, n + 1; None without a tube)."""

    stops: list[SoftConstraint]
    contacts: list[SoftConstraint] | None = None


@dataclass(frozen=True)
class Physical:
    """The physical numbers of one export (SI): per joint axis stiffness (N m/rad) and
    damping, per tendon the actuator stiffness (N/m) and the most a servo pulls (N), and
    every tendon's rest length (m) in the straight pose."""

    stiffness: Array         # (n,) N m/rad per joint (both axes)
    damping: float           # N m s/rad
    tendon_kp: float         # N/m
    max_tension: dict[str, float]
    rest_length: dict[str, float]
    bend_limit_rad: float
    rest_angles: Array | None = None  # (2n,) rad: the unloaded joint angles (rest_bend)
    friction_torque: float = 0.0      # N m: every joint's Coulomb friction (joint_friction)


def physical(robot: Robot, bend_limit_rad: float | None = None) -> Physical:
    """The physical numbers of a description (``bend_limit_rad``: the realized bend limit of
    its parts, default the described one)."""
    chain = robot.to_model()  # the description's effects: stiffness, set bend, friction
    k = robot.joint_stiffness_nmm * MM  # N mm/rad -> N m/rad
    relative = (np.ones(robot.n_joints) if chain.joint_stiffness is None
                else np.asarray(chain.joint_stiffness, dtype=float))
    stretch = robot.model.stretch
    kp = (robot.joint_stiffness_nmm / stretch if stretch > 0
          else robot.physics.tendon_stiffness) * 1e3  # N/mm -> N/m
    straight = world_way_points(np.zeros(2 * robot.n_joints), robot.link_lengths,
                                tendon_way_points(robot))
    rest = {}
    for name, points in zip(robot.tendon_names, straight, strict=True):
        points = points[~np.isnan(points).any(axis=1)]  # none past the tendon's end
        rest[name] = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) * MM
    tension = {}
    if robot.actuators is not None:
        for s in robot.actuators.servos:
            tension[s.tendon] = s.torque_limit_nm / (s.spool_radius * MM)
    limit = math.radians(robot.joint.bend_limit) if bend_limit_rad is None else bend_limit_rad
    # A joint's friction torque is its lag times its stiffness: the reference stiffness
    # times the friction angle, whatever its relative stiffness (docs/model.md).
    return Physical(k * relative, robot.joint_damping_nmms * MM, kp, tension, rest, limit,
                    chain.rest_angles, k * chain.joint_friction)


def numbers(values: Array | list[float] | tuple[float, ...], scale: float = 1.0) -> str:
    """Numbers as an XML attribute: space-separated, each times ``scale``, 10 digits."""
    return " ".join(f"{float(v) * scale:.10g}" for v in values)


def _inertial(parent: ET.Element, p: MassProperties) -> None:
    mass, com, inertia = p.si()
    ET.SubElement(parent, "inertial", pos=numbers(com), mass=f"{mass:.10g}",
                  fullinertia=numbers(inertia))


def _soft(element: ET.Element, c: SoftConstraint, ref: str, imp: str) -> None:
    element.set(ref, numbers(c.solref))
    element.set(imp, numbers(c.solimp))


def build_mjcf(robot: Robot, bodies: Bodies, phys: Physical, *,
               placement: Placement | None = None, gravity: bool = True,
               contact_centres: list[float] | None = None,
               numerics: Numerics = DEFAULT_NUMERICS,
               softness: Softness | None = None) -> str:
    """The MJCF text of the robot (and, with a ``placement``, of the tube it lies in, on a
    free base). ``contact_centres``: per body (base, links) the height (mm, its own frame) of
    its contact sphere, of the links' outer radius. ``softness``: the joint stops' and wall
    contacts' physical parameters (``scene.soft_parameters``); without it MuJoCo's
    defaults stand in (a first pass that only serves to read the bodies' inverse weights)."""
    n = robot.n_joints
    lengths = robot.link_lengths
    radius = robot.outer_diameter / 2 * MM
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    num = numerics
    ET.SubElement(root, "option", timestep=f"{num.timestep:g}", integrator="implicitfast",
                  impratio=f"{num.impratio:g}", noslip_iterations=str(num.noslip_iterations),
                  cone="elliptic", gravity=f"0 0 {-9.81 if gravity else 0.0:g}")
    custom = ET.SubElement(root, "custom")
    for name, value in phys.rest_length.items():
        ET.SubElement(custom, "numeric", name=f"rest_length_{name}", data=f"{value:.12g}")
    ET.SubElement(custom, "numeric", name="joint_stiffness_nm_per_rad",
                  data=numbers(phys.stiffness))
    default = ET.SubElement(root, "default")
    hinge = ET.SubElement(default, "default", {"class": "hinge"})
    joint = ET.SubElement(hinge, "joint", type="hinge", damping=f"{phys.damping:.10g}",
                          limited="true",
                          range=f"{-phys.bend_limit_rad:.12g} {phys.bend_limit_rad:.12g}")
    if phys.friction_torque > 0:  # Coulomb friction in the joints (joint_friction)
        joint.set("frictionloss", f"{phys.friction_torque:.10g}")
    # the robot's geoms touch the tube's, never each other (contype 1, conaffinity 2); their
    # priority makes each contact take the link's parameters (its own Hertz stiffness)
    ET.SubElement(default, "geom", contype="1", conaffinity="2", condim="3", priority="2",
                  rgba="0.85 0.75 0.55 1")
    ET.SubElement(default, "site", size=f"{0.3 * MM:g}", rgba="0.8 0.2 0.2 1")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 1", dir="0 0 -1", directional="true")
    wp = tendon_way_points(robot)
    contacts = softness.contacts if softness is not None else None
    ring = placement is not None and placement.wall.capsules
    if placement is not None:
        wall = placement.wall
        if ring:
            _wall(world, wall)
        else:
            _bore(world, wall, n + 1, placement.start_mm)
        q = along_axis(wall.tube.slope_deg, placement.pointing)
        base = ET.SubElement(world, "body", name="base", pos=numbers(placement.start_mm, MM),
                             quat=numbers(q))
        ET.SubElement(base, "joint", name="base", type="free")
        if not ring:
            ET.SubElement(world, "site", name="tether_entrance",
                          pos=numbers(wall.tube.axis * placement.entrance_mm, MM))
            ET.SubElement(base, "site", name="tether", pos="0 0 0")
    else:
        base = ET.SubElement(world, "body", name="base", pos="0 0 0")
    _inertial(base, bodies.properties[0])
    centres = contact_centres or [-5.0] + [float(v) / 2 for v in lengths]
    friction = placement.wall.tube.friction if ring and placement is not None else None
    _sphere(base, "base", radius, centres[0], friction, contacts[0] if ring and contacts
            else None)
    for i in range(len(wp)):
        ET.SubElement(base, "site", name=f"{robot.tendon_names[i]}_0", pos=numbers(wp[i, 0], MM))
    parent = base
    for k in range(n):
        pos = (0.0, 0.0, 0.0) if k == 0 else (0.0, 0.0, float(lengths[k - 1]))
        body = ET.SubElement(parent, "body", name=f"link{k + 1}", pos=numbers(pos, MM))
        for a, (axis, label) in enumerate((("1 0 0", "alpha"), ("0 1 0", "beta"))):
            ref = 0.0 if phys.rest_angles is None else float(phys.rest_angles[2 * k + a])
            hinge_el = ET.SubElement(body, "joint", {"class": "hinge"}, name=f"{label}{k + 1}",
                                     axis=axis, stiffness=f"{phys.stiffness[k]:.10g}",
                                     springref=f"{ref:.12g}")
            if softness is not None:
                _soft(hinge_el, softness.stops[2 * k + a], "solreflimit", "solimplimit")
        _inertial(body, bodies.properties[k + 1])
        _sphere(body, f"link{k + 1}", radius, centres[k + 1], friction,
                contacts[k + 1] if ring and contacts else None)
        for i in range(len(wp)):
            for j, p in ((2 * k + 1, wp[i, 2 * k + 1]), (2 * k + 2, wp[i, 2 * k + 2])):
                if not np.isnan(p).any():
                    ET.SubElement(body, "site", name=f"{robot.tendon_names[i]}_{j}",
                                  pos=numbers(p, MM))
        if k == n - 1:
            ET.SubElement(body, "site", name="tip", pos=numbers((0.0, 0.0, lengths[k]), MM))
        parent = body
    tendons = ET.SubElement(root, "tendon")
    for i, name in enumerate(robot.tendon_names):
        spatial = ET.SubElement(tendons, "spatial", name=name, width=f"{0.2 * MM:g}")
        for j in range(wp.shape[1]):
            if not np.isnan(wp[i, j]).any():
                ET.SubElement(spatial, "site", site=f"{name}_{j}")
    if placement is not None and not ring:
        # the tether's drag: dry friction on its length, which grows as the base moves away
        # from the entrance (docs/locomote.md, "The tether"). While the gait curls the
        # robot a hand holds this line (``HOLD_N``; ``locomote`` lets go at the ramp's end)
        # its dry friction near hard (impedance 0.9999: no creep while it holds), its
        # reference decaying a slip within 20 steps
        tether = ET.SubElement(tendons, "spatial", name="tether", width=f"{0.5 * MM:g}",
                               frictionloss=f"{HOLD_N:.10g}", rgba="0.3 0.3 0.3 1",
                               solreffriction=f"{20 * num.timestep:g} 1",
                               solimpfriction="0.9999 0.9999 0.001 0.5 2")
        ET.SubElement(tether, "site", site="tether_entrance")
        ET.SubElement(tether, "site", site="tether")
    if placement is not None and not ring:
        _pairs(root, placement.wall.tube.friction, n + 1, contacts)
        ET.SubElement(custom, "numeric", name="tether_drag_n",
                      data=f"{placement.tether_drag_n:.10g}")
    if phys.max_tension:
        actuators = ET.SubElement(root, "actuator")
        for name, force in phys.max_tension.items():
            rest = phys.rest_length[name]
            ET.SubElement(actuators, "position", name=name, tendon=name,
                          kp=f"{phys.tendon_kp:.10g}", kv=f"{0.002 * phys.tendon_kp:.10g}",
                          forcerange=f"{-force:.10g} 0",
                          ctrlrange=f"{0.5 * rest:.12g} {1.5 * rest:.12g}")
    sensors = ET.SubElement(root, "sensor")
    for name in robot.tendon_names:
        ET.SubElement(sensors, "tendonpos", name=f"length_{name}", tendon=name)
    ET.SubElement(sensors, "framepos", name="tip", objtype="site", objname="tip")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def along_axis(slope_deg: float, pointing: int = 1) -> tuple[float, float, float, float]:
    """The quaternion that turns a frame's z along the tube's axis (``pointing`` -1:
    against it), its y level: Ry(theta) takes z to (sin theta, 0, cos theta)."""
    s = math.radians(slope_deg)
    theta = math.pi / 2 - s if pointing > 0 else -(math.pi / 2 + s)
    return (math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0)


def _sphere(body: ET.Element, name: str, radius: float, z_mm: float, friction: float | None,
            contact: SoftConstraint | None) -> None:
    geom = ET.SubElement(body, "geom", name=name, type="sphere", size=f"{radius:.10g}",
                         pos=numbers((0.0, 0.0, z_mm), MM), mass="0")
    if friction is not None:
        geom.set("friction", f"{friction:.6g} 0.005 0.0001")
        if friction == 0:
            geom.set("condim", "1")
    if contact is not None:
        _soft(geom, contact, "solref", "solimp")


def _bore(world: ET.Element, wall: Wall, count: int, start_mm: Array) -> None:
    """The exact bore: one plane per body (``bore0`` under the base, ``bore<k>`` under
    link k), each on a mocap body that ``locomote`` moves before every step so that it is
    tangent to the bore under its body's contact sphere (``scene.Bore``). They start under
    the base's start, at the bottom of the bore."""
    tube = wall.tube
    radial = start_mm - (start_mm @ tube.axis) * tube.axis
    out = radial / np.linalg.norm(radial) if np.linalg.norm(radial) > 1e-9 else \
        np.array([math.sin(math.radians(tube.slope_deg)), 0.0,
                  -math.cos(math.radians(tube.slope_deg))])
    pos, quat = plane_pose(tube, out, float(start_mm @ tube.axis))
    for k in range(count):
        body = ET.SubElement(world, "body", name=f"bore{k}", mocap="true", pos=numbers(pos, MM),
                             quat=numbers(quat))
        ET.SubElement(body, "geom", name=f"bore{k}", type="plane", size="0 0 0.001",
                      contype="0", conaffinity="0", group="1", rgba="0.4 0.5 0.7 0.0")


def plane_pose(tube: object, outward: Array, along_mm: float) -> tuple[Array, Array]:
    """Position (mm) and quaternion of the plane tangent to the bore at the unit radial
    direction ``outward``, ``along_mm`` along the axis: its normal (z) points to the axis,
    its x along the axis."""
    axis = tube.axis  # type: ignore[attr-defined]
    radius = tube.radius  # type: ignore[attr-defined]
    z = -outward
    y = np.cross(z, axis)
    frame = np.column_stack([axis, y, z])
    q = np.zeros(4)
    import mujoco

    mujoco.mju_mat2Quat(q, frame.ravel())
    return axis * along_mm + outward * radius, q


def _pairs(root: ET.Element, friction: float, count: int,
           contacts: list[SoftConstraint] | None) -> None:
    """Each body's sphere against its own bore plane, with the wall's friction and the
    body's contact parameters (``contact.soft_constraint``)."""
    pairs = ET.SubElement(root, "contact")
    names = ["base"] + [f"link{k}" for k in range(1, count)]
    for k, name in enumerate(names):
        # a frictionless wall is frictionless: MuJoCo holds friction coefficients of a
        # frictional contact above 1e-5, which a gram-sized link would feel
        pair = ET.SubElement(pairs, "pair", name=f"wall_{name}", geom1=name, geom2=f"bore{k}",
                             condim="3" if friction > 0 else "1",
                             friction=f"{friction:.6g} {friction:.6g} 0.005 0.0001 0.0001")
        if contacts is not None:
            _soft(pair, contacts[k], "solref", "solimp")


def _wall(world: ET.Element, wall: Wall) -> None:
    """The wall: a ring of ``wall.segments`` overlapping capsules along the axis, each
    tangent to the bore, each a static body of its own. The contacts take the links'
    parameters (their priority is higher)."""
    tube = wall.tube
    q = along_axis(tube.slope_deg)
    rc = wall.capsule_radius_mm
    centre_r = tube.radius + rc
    for j in range(wall.segments):
        body = ET.SubElement(world, "body", name=f"wall{j}", pos="0 0 0", quat=numbers(q))
        phi = 2 * math.pi * j / wall.segments
        x, y = centre_r * math.cos(phi), centre_r * math.sin(phi)
        ET.SubElement(body, "geom", name=f"wall{j}", type="capsule", size=f"{rc * MM:.10g}",
                      fromto=numbers((x, y, 0.0, x, y, wall.length), MM), priority="1",
                      rgba="0.4 0.5 0.7 0.25", group="1", contype="2", conaffinity="1",
                      mass="0")
