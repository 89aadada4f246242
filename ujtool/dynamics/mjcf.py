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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..io.description import Robot, tendon_way_points
from ..model.kinematics import world_way_points
from .bodies import Bodies, MassProperties

Array = NDArray[np.float64]

MM = 1e-3
#: Armature (kg m^2) on every joint axis, the base's free joint included: a numerical
#: inertia that keeps the stiff tendon modes of gram-sized links resolvable at the time step
#: (docs/locomote.md: it changes a 0.33 Hz gait's joint torques by about 1e-4 of the
#: stiffness torques).
ARMATURE = 1e-6


@dataclass(frozen=True)
class Numerics:
    """How the scene is integrated (docs/locomote.md, "Numerics"): the time step (s); the
    contacts' and joint limits' time constant (s; MuJoCo's soft constraints, critically
    damped); ``inertia_scale`` multiplies every mass and inertia while gravity is divided by
    it, so weights, tendon forces and contact forces are the robot's own and only the
    inertial forces of a slow gait grow (1: the robot as built); friction cone refinement
    (``impratio``) and no-slip iterations that remove MuJoCo's creep at sticking contacts."""

    timestep: float = 5e-4
    contact_timeconst: float = 2e-3
    inertia_scale: float = 100.0
    impratio: float = 10.0
    noslip_iterations: int = 5


#: The robot as built, for `export`: the real masses; a time step its contacts resolve.
EXACT = Numerics(timestep=2.5e-4, contact_timeconst=1e-3, inertia_scale=1.0)


@dataclass(frozen=True)
class Tube:
    """A straight tube's inner wall (mm, deg): its axis rises from the world origin along
    ``(cos slope, 0, sin slope)``; the wall is a ring of ``segments`` capsules along the
    axis, each touching its neighbours and tangent to the bore. A link's contact sphere of
    radius r then reaches at most ``radius_error_mm(r)`` beyond the bore (between two
    capsules) and exactly to it on a capsule."""

    inner_diameter: float
    length: float
    slope_deg: float = 0.0
    wall_friction: float = 0.8
    segments: int = 24
    capsule_radius_mm: float = 2.0


    def radius_error_mm(self, contact_radius_mm: float) -> float:
        """How much further from the axis than on a true bore (``R - r``) a sphere of radius
        r gets, sitting in the groove between two capsules."""
        return wall_error(self.inner_diameter / 2, self.segments, contact_radius_mm,
                          self.capsule_radius_mm)

    @property
    def axis(self) -> Array:
        s = math.radians(self.slope_deg)
        return np.array([math.cos(s), 0.0, math.sin(s)])


def wall_error(bore_radius: float, segments: int, sphere_radius: float,
               capsule_radius: float) -> float:
    """The groove error of a capsule ring (mm): with capsule centres at C = R + rc, a sphere
    touching two neighbours sits on their bisector at x = C cos(pi/N) - sqrt((r + rc)^2 -
    C^2 sin(pi/N)^2) from the axis, instead of R - r on a true bore."""
    half = math.pi / segments
    rc = capsule_radius
    c = bore_radius + rc
    x = c * math.cos(half) - math.sqrt((sphere_radius + rc) ** 2 - (c * math.sin(half)) ** 2)
    return x - (bore_radius - sphere_radius)


def segments_for(bore_radius: float, sphere_radius: float, tolerance_mm: float,
                 capsule_radius: float) -> int:
    """Fewest capsules (a multiple of 4, at least 12, each overlapping its neighbours) whose
    groove error is within tolerance for a contact sphere of ``sphere_radius``."""
    n = 12
    while n < 4096 and (wall_error(bore_radius, n, sphere_radius, capsule_radius) > tolerance_mm
                        or (bore_radius + capsule_radius) * math.sin(math.pi / n)
                        >= capsule_radius):
        n += 4
    return n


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


def _inertial(parent: ET.Element, p: MassProperties, scale: float) -> None:
    mass, com, inertia = p.si(scale)
    ET.SubElement(parent, "inertial", pos=numbers(com), mass=f"{mass:.10g}",
                  fullinertia=numbers(inertia))


def build_mjcf(robot: Robot, bodies: Bodies, phys: Physical, *, tube: Tube | None = None,
               gravity: bool = True, contact_centres: list[float] | None = None,
               numerics: Numerics = EXACT, pointing: int = 1) -> str:
    """The MJCF text of the robot (and tube; ``pointing`` -1 lays the robot in it tip
    first down the axis). ``contact_centres``: per body (base, links)
    the height (mm, its own frame) of its contact sphere, of the links' outer radius."""
    n = robot.n_joints
    lengths = robot.link_lengths
    radius = robot.outer_diameter / 2 * MM
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    num = numerics
    g = -9.81 / num.inertia_scale if gravity else 0.0
    ET.SubElement(root, "option", timestep=f"{num.timestep:g}", integrator="implicitfast",
                  impratio=f"{num.impratio:g}", noslip_iterations=str(num.noslip_iterations),
                  cone="elliptic", gravity=f"0 0 {g:.10g}")
    custom = ET.SubElement(root, "custom")
    for name, value in phys.rest_length.items():
        ET.SubElement(custom, "numeric", name=f"rest_length_{name}", data=f"{value:.12g}")
    ET.SubElement(custom, "numeric", name="joint_stiffness_nm_per_rad",
                  data=numbers(phys.stiffness))
    ET.SubElement(custom, "numeric", name="inertia_scale", data=f"{num.inertia_scale:g}")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature=f"{ARMATURE:g}")
    hinge = ET.SubElement(default, "default", {"class": "hinge"})
    joint = ET.SubElement(hinge, "joint", type="hinge", damping=f"{phys.damping:.10g}",
                          limited="true",
                          range=f"{-phys.bend_limit_rad:.12g} {phys.bend_limit_rad:.12g}",
                          solreflimit=f"{num.contact_timeconst:g} 1")
    if phys.friction_torque > 0:  # Coulomb friction in the joints (joint_friction)
        joint.set("frictionloss", f"{phys.friction_torque:.10g}")
    # the robot's geoms touch the tube's, never each other (contype 1, conaffinity 2)
    ET.SubElement(default, "geom", contype="1", conaffinity="2", condim="3",
                  rgba="0.85 0.75 0.55 1")
    ET.SubElement(default, "site", size=f"{0.3 * MM:g}", rgba="0.8 0.2 0.2 1")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 0 1", dir="0 0 -1", directional="true")
    wp = tendon_way_points(robot)
    if tube is not None:
        _tube(world, tube, num.contact_timeconst)
        q = along_axis(tube.slope_deg, pointing)
        # the robot in the middle of the tube
        middle = (tube.length - pointing * robot.length_mm) / 2
        start = tube.axis * middle * MM
        base = ET.SubElement(world, "body", name="base", pos=numbers(start), quat=numbers(q))
        ET.SubElement(base, "joint", name="base", type="free")
    else:
        base = ET.SubElement(world, "body", name="base", pos="0 0 0")
    _inertial(base, bodies.properties[0], num.inertia_scale)
    centres = contact_centres or [-5.0] + [float(v) / 2 for v in lengths]
    _sphere(base, "base", radius, centres[0])
    for i in range(len(wp)):
        ET.SubElement(base, "site", name=f"{robot.tendon_names[i]}_0", pos=numbers(wp[i, 0], MM))
    parent = base
    for k in range(n):
        pos = (0.0, 0.0, 0.0) if k == 0 else (0.0, 0.0, float(lengths[k - 1]))
        body = ET.SubElement(parent, "body", name=f"link{k + 1}", pos=numbers(pos, MM))
        for a, (axis, label) in enumerate((("1 0 0", "alpha"), ("0 1 0", "beta"))):
            ref = 0.0 if phys.rest_angles is None else float(phys.rest_angles[2 * k + a])
            ET.SubElement(body, "joint", {"class": "hinge"}, name=f"{label}{k + 1}", axis=axis,
                          stiffness=f"{phys.stiffness[k]:.10g}", springref=f"{ref:.12g}")
        _inertial(body, bodies.properties[k + 1], num.inertia_scale)
        _sphere(body, f"link{k + 1}", radius, centres[k + 1])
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


def _sphere(body: ET.Element, name: str, radius: float, z_mm: float) -> None:
    ET.SubElement(body, "geom", name=name, type="sphere", size=f"{radius:.10g}",
                  pos=numbers((0.0, 0.0, z_mm), MM), mass="0")


def _tube(world: ET.Element, tube: Tube, timeconst: float) -> None:
    """The wall: a ring of ``tube.segments`` overlapping capsules along the axis, each
    tangent to the bore. Its contacts' time constant is ``Numerics.contact_timeconst``:
    MuJoCo's soft contacts scale with the bodies' mass, and with the default (20 ms) links
    of a gram would sink into the wall."""
    q = along_axis(tube.slope_deg)
    rc = tube.capsule_radius_mm
    centre_r = tube.inner_diameter / 2 + rc
    for j in range(tube.segments):
        # each capsule a static body of its own: the broad phase then tests a link only
        # against the few capsules beside it
        body = ET.SubElement(world, "body", name=f"wall{j}", pos="0 0 0", quat=numbers(q))
        phi = 2 * math.pi * j / tube.segments
        x, y = centre_r * math.cos(phi), centre_r * math.sin(phi)
        ET.SubElement(body, "geom", name=f"wall{j}", type="capsule", size=f"{rc * MM:.10g}",
                      fromto=numbers((x, y, 0.0, x, y, tube.length), MM),
                      friction=f"{tube.wall_friction:.6g} 0.005 0.0001",
                      solref=f"{timeconst:g} 1", solimp="0.95 0.99 0.0001", priority="1",
                      rgba="0.4 0.5 0.7 0.25", group="1",
                      contype="2", conaffinity="1", mass="0")
