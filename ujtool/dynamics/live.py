"""A scene opened in MuJoCo and stepped: the model and its data, the robot's ids, the bore
kept under the links, each link's Hertz contact following its force, and the meter that
measures every physics step. The gait run (``locomote.simulate``) and the grip test
(``pullout.pull_out``) both step one."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .contact import Hertz
from .gait import RATE_HZ
from .mjcf import MM
from .robot import PhysicalRobot
from .scene import PLACE_EVERY, Bore
from .stepping import Periods, StepMeter, divergence
from .tube import Wall

Array = NDArray[np.float64]

#: While the robot is held (the gait's ramp in), the wall's stiffness follows the contact
#: force with this weight per control period (the rest is the force before): a smoothing
#: over about five periods (0.1 s). When it is let go the stiffness is fixed.
HERTZ_SMOOTHING = 0.2


class Live:
    """An opened scene of ``phys`` in ``wall`` (``scene_xml`` with the bore's planes),
    driving the tendons ``names``."""

    def __init__(self, phys: PhysicalRobot, wall: Wall, scene_xml: str,
                 names: tuple[str, ...], tether_drag_n: float = 0.0,
                 before: Callable[[int], None] | None = None) -> None:
        import mujoco

        robot = phys.robot
        self.phys, self.wall = phys, wall
        self.model = model = mujoco.MjModel.from_xml_string(scene_xml)
        self.data = data = mujoco.MjData(model)
        self.rest = np.array([phys.physical.rest_length[t] for t in names])
        self.act = [model.actuator(t).id for t in names]
        data.ctrl[self.act] = self.rest  # the straight robot's tendons, at rest
        mujoco.mj_forward(model, data)
        labels = ["base"] + [f"link{k + 1}" for k in range(robot.n_joints)]
        self.bodies = [model.body(b).id for b in labels]
        self.base = self.bodies[0]
        self.geoms = [model.geom(b).id for b in labels]
        self.pairs = [model.pair(f"wall_{b}").id for b in labels]
        body_of_geom = np.full(model.ngeom, -1)
        body_of_geom[self.geoms] = np.arange(len(self.geoms))
        self.mass = model.body_mass[self.bodies]
        self.invweight = model.body_invweight0[self.bodies, 0]
        self.bore = Bore(model, data, wall.tube, self.geoms)
        self.bore.place()
        mujoco.mj_forward(model, data)
        self.line = model.tendon("tether").id
        self.drag = tether_drag_n
        self.tether_row = _tether_row(model, data)
        extra = before
        self.ref = level(wall.tube.axis)
        self.angle = self.roll_angle(self.ref)
        self.turned = 0.0  # the base's roll since the start (rad), unwrapped
        self.torsion = 0.0  # the tether's return torque per radian of it (N m/rad)

        def before_step(step: int) -> None:
            if step % PLACE_EVERY == 0:
                self.bore.place()
                self.follow_roll()
            if extra is not None:
                extra(step)

        self.meter = StepMeter(model, data, self.act, body_of_geom, len(self.bodies),
                               self.tether_row, before_step)
        tube = wall.tube
        self.hertz = Hertz.of(tube.wall, tube.radius, phys.contact_radius_mm)
        self.weight = self.mass * 9.81
        # the mean force per contact, smoothed: at least the links' mean weight
        self.floor = float(self.weight.mean())
        self.force = self.floor
        self.stiffness = np.zeros(len(self.bodies))  # each contact's, as simulated (N/m)
        self._set_contacts()
        self.per = max(1, int(round(1.0 / RATE_HZ / model.opt.timestep)))
        self.held = True

    def release(self) -> None:
        """Let go of the base (held along the axis while the gait curls the robot): the
        tether's line keeps only the tether's drag. The wall's stiffness is fixed from now
        on."""
        self.model.tendon_frictionloss[self.line] = self.drag
        if self.drag <= 0:  # no friction row any more
            self.meter.tether_row = None
        self.held = False

    def follow_roll(self) -> None:
        """The base's roll since the start, and the tether's twist resisting it (applied
        with the bore's placing: the twist's mode is slow beside it)."""
        angle = self.roll_angle(self.ref)
        self.turned += (angle - self.angle + math.pi) % (2 * math.pi) - math.pi
        self.angle = angle
        if self.torsion:
            twist = -self.torsion * self.turned
            self.data.xfrc_applied[self.base, 3:] = twist * self.wall.tube.axis

    def pull(self, force: Array) -> None:
        """A constant force (N, world frame) on the base: the tether's weight."""
        self.data.xfrc_applied[self.base, :3] = force

    @property
    def com_m(self) -> Array:
        d = self.data
        return (d.xipos[self.bodies] * self.mass[:, None]).sum(axis=0) / self.mass.sum()

    def controls(self, spool_mm: Array) -> Array:
        """The actuators' controls (tendon lengths, m) for spool positions (M, k) mm."""
        return self.rest[None, :] - spool_mm * MM

    def period(self, controls: Array, periods: Periods, j: int) -> str | None:
        """Step control period ``j`` (``controls``: one row per physics step); then each
        link's contact follows its force. Returns why the integration blew up, or None."""
        self.meter.period(controls, periods, j)
        why = divergence(self.data) or (None if np.isfinite(self.data.qpos).all() else
                                        "the state is not finite")
        if why is None and self.held:
            self.follow_hertz()
        else:
            self.meter.take_body_forces()
        return why

    def follow_hertz(self) -> None:
        """The wall's stiffness: Hertz's secant at the mean force per contact over the last
        period (smoothed; at least a link's weight). A stiffness that changed under a moving
        robot would pump energy into its contacts; so it follows the force only while the
        robot is held, and is fixed once it is let go."""
        total, count = self.meter.take_body_forces()
        if count.sum() > 0:
            now = float(total.sum() / count.sum())
            self.force = max(self.force + HERTZ_SMOOTHING * (now - self.force), self.floor)
        self._set_contacts()

    def _set_contacts(self) -> None:
        dt = self.model.opt.timestep
        for i, pair in enumerate(self.pairs):
            c = self.hertz.contact(self.force, float(self.invweight[i]), dt)
            self.model.pair_solref[pair] = c.solref
            self.model.pair_solimp[pair] = c.solimp
            self.stiffness[i] = c.stiffness

    def excess_mm(self) -> float:
        """How far the deepest contact sinks beyond what its spring explains at its force
        (mm): a contact that holds its law shows about 0."""
        d = self.data
        if not d.ncon:
            return 0.0
        con = d.contact
        addr = con.efc_address
        live = addr >= 0
        if not live.any():
            return 0.0
        body = self.meter.body_of_geom[con.geom[live]].max(axis=1)
        force = d.efc_force[addr[live]]
        depth = -con.dist[live]
        spring = force / np.maximum(self.stiffness[body], 1e-9)
        return float((depth - spring).max()) * 1e3

    def sphere_centres_mm(self) -> Array:
        return self.data.geom_xpos[self.geoms] / MM

    def backbone_mm(self) -> Array:
        d = self.data
        return np.vstack([d.xpos[self.base]] + [d.xpos[i] for i in self.bodies[1:]]
                         + [d.site("tip").xpos]) / MM

    def roll_angle(self, ref: Array) -> float:
        """The base's x axis about the tube's axis from ``ref`` (rad)."""
        axis = self.wall.tube.axis
        x = self.data.xmat[self.base].reshape(3, 3)[:, 0]
        v = x - (x @ axis) * axis
        return math.atan2(float(np.cross(ref, v) @ axis), float(ref @ v))


def _tether_row(model: Any, data: Any) -> int | None:
    """The tether's dry-friction row in MuJoCo's constraints, counted from the first
    friction row (after any equality rows)."""
    import mujoco

    tid = model.tendon("tether").id
    kind = mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON
    for i in range(data.nefc):
        if data.efc_type[i] == kind and data.efc_id[i] == tid:
            return i - int(data.ne)
    return None


def level(axis: Array) -> Array:
    """A reference direction across the axis for the roll angle: horizontal when it can be."""
    ref = np.cross(axis, [0.0, 0.0, 1.0])
    if np.linalg.norm(ref) < 1e-9:
        ref = np.array([0.0, 1.0, 0.0])
    return ref / np.linalg.norm(ref)
