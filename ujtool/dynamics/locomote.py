"""The helical rolling gait in a tube, simulated in MuJoCo (`ujtool locomote`).

The exported robot lies in the tube, straight, as the gait's first sample leaves it, and is
driven with exactly the displacement series `actuate` sends (``actuate.plan.gait_plan``:
the same gait function, servo limits and ramp), one control sample every 1/50 s. Measured
along the tube's axis (positive up the slope; the robot is laid in the tube so that its
gait's forward sense, the sense of the no-slip advance below, points up):

No-slip advance (docs/locomote.md derives it). In the gait the bend direction turns once
per cycle relative to the links, so in a frame that moves with the helix every link spins
about its own axis at -2 pi f relative to the helix's Frenet frame. A link of radius r
touching the wall (bore radius R) on a helix of pitch angle phi (0 flat, 90 straight) and
handedness h stays put at its contact point only if the helix translates along the axis at
``V = -h s 2 pi f r cos(phi)`` and turns about it at ``2 pi f r sin(phi) / R`` (s = +1 when
the pull moves from the first servo's tendon toward the second's in the positive azimuth
sense, -1 the other way). Per cycle: ``2 pi r cos(phi)`` forward; the base, whose own spin is
nearly about the axis, turns by ``360 (r sin(phi) / R - sin(phi))`` degrees. The tests check
the formula against the chain's own kinematics and against the simulation at high friction.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..actuate.plan import Plan, actuators_of, check_plan, gait_plan
from ..errors import ArgumentError, InfeasibleArgumentError, UjtoolError
from ..io.description import Robot, tendon_way_points
from ..model.estimate import solve
from .mjcf import MM, Numerics, Tube
from .robot import PhysicalRobot
from .stepping import caught_warnings, divergence

Array = NDArray[np.float64]

#: Control rate of the simulated servos (Hz): `actuate`'s default.
RATE_HZ = 50.0
#: A run is ``stable`` while no contact sphere sinks further than this into the wall (mm).
PENETRATION_TOL_MM = 0.25
#: Room in the tube beyond the robot at each end (mm), plus what the gait could travel.
TUBE_MARGIN_MM = 40.0
#: ``--max-slope``: the slope is found to this resolution (deg).
SLOPE_STEP_DEG = 1.0


@dataclass(frozen=True)
class GaitRequest:
    """The helical-roll gait to simulate: Hz, mm, full-amplitude cycles (plus half a cycle
    of ramp in and out), reversed (the phase runs backwards)."""

    frequency_hz: float
    amplitude_mm: float
    cycles: float = 3.0
    reverse: bool = False


@dataclass(frozen=True)
class Locomotion:
    """One simulated run: what `locomote` reports (``to_json``) and the series behind it."""

    robot: str
    tube: Tube
    gait: GaitRequest
    numerics: Numerics
    time_s: Array              # (N,) control samples
    commanded_mm: Array        # (N, 3)
    tension_n: Array           # (N, 3) tendon tensions
    axial_mm: Array            # (N,) centre of mass along the axis from its start
    roll_deg: Array            # (N,) the base's turn about the axis from its start
    tip_mm: Array              # (N, 3) world frame
    tendons: tuple[str, ...]
    snapshots: list[tuple[float, Array]]  # (time, backbone (n+1, 3) world mm)
    steady: tuple[float, float]            # steady window (s)
    advance_per_cycle_mm: float
    roll_deg_per_cycle: float
    no_slip_advance_per_cycle_mm: float
    helix_pitch_deg: float
    wall_normal_force_n: float
    weight_n: float
    max_tendon_tension_n: float
    max_servo_torque_nm: float
    servo_torque_limit_nm: float
    servo_feasible: bool
    max_penetration_mm: float
    divergence: str | None     # why MuJoCo reset the run (it stopped there), or None
    servo_note: str
    contacts_mean: float
    realtime_factor: float
    mujoco_version: str
    contact_radius_mm: float
    scene_xml: str = field(repr=False)
    frames: list[tuple[float, Array, float]] = field(default_factory=list, repr=False)
    max_slope_deg: float | None = None

    @property
    def advance_mm(self) -> float:
        return float(self.axial_mm[-1])

    @property
    def stable(self) -> bool:
        return self.instability is None

    @property
    def instability(self) -> str | None:
        """Why the run is not ``stable`` (MuJoCo's divergence, or a link sunk into the
        wall), or None when it is."""
        if self.divergence is not None:
            return self.divergence
        if self.max_penetration_mm > PENETRATION_TOL_MM:
            return f"a link {self.max_penetration_mm:.2f} mm into the wall"
        return None

    @property
    def slip_ratio(self) -> float | None:
        ns = self.no_slip_advance_per_cycle_mm
        return None if ns == 0 else self.advance_per_cycle_mm / ns

    @property
    def grip_margin(self) -> float | None:
        s = math.sin(math.radians(abs(self.tube.slope_deg)))
        if s < 1e-12:
            return None
        return self.tube.wall_friction * self.wall_normal_force_n / (self.weight_n * s)

    def to_json(self) -> dict[str, Any]:
        def r(v: float | None, n: int = 4) -> float | None:
            return None if v is None else round(float(v), n)

        return {
            "robot": self.robot,
            "tube": {"inner_diameter_mm": self.tube.inner_diameter,
                     "length_mm": round(self.tube.length, 3), "slope_deg": self.tube.slope_deg,
                     "wall_friction": self.tube.wall_friction,
                     "wall_capsules": self.tube.segments},
            "gait": {"name": "helical-roll", "frequency_hz": self.gait.frequency_hz,
                     "amplitude_mm": self.gait.amplitude_mm, "cycles": self.gait.cycles,
                     "reverse": self.gait.reverse},
            "advance_mm": r(self.advance_mm, 3),
            "advance_per_cycle_mm": r(self.advance_per_cycle_mm, 3),
            "speed_mm_s": r(self.advance_per_cycle_mm * self.gait.frequency_hz, 3),
            "roll_deg_per_cycle": r(self.roll_deg_per_cycle, 2),
            "no_slip_advance_per_cycle_mm": r(self.no_slip_advance_per_cycle_mm, 3),
            "slip_ratio": r(self.slip_ratio, 3),
            "helix_pitch_deg": r(self.helix_pitch_deg, 2),
            "wall_normal_force_n": r(self.wall_normal_force_n),
            "weight_n": r(self.weight_n),
            "grip_margin": r(self.grip_margin, 3),
            "max_tendon_tension_n": r(self.max_tendon_tension_n, 3),
            "max_servo_torque_nm": r(self.max_servo_torque_nm),
            "servo_torque_limit_nm": r(self.servo_torque_limit_nm),
            "servo_feasible": self.servo_feasible,
            "servo_note": self.servo_note or None,
            "stable": self.stable,
            "divergence": self.divergence,
            "max_penetration_mm": r(self.max_penetration_mm),
            "contacts_mean": r(self.contacts_mean, 2),
            "realtime_factor": r(self.realtime_factor, 2),
            "mujoco_version": self.mujoco_version,
            "max_slope_deg": self.max_slope_deg,
            "numerics": {"timestep_s": self.numerics.timestep,
                         "contact_timeconst_s": self.numerics.contact_timeconst,
                         "inertia_scale": self.numerics.inertia_scale},
        }


# -- checks and set-up ----------------------------------------------------------------------

def check_tube(robot: Robot, inner_diameter: float, slope_deg: float,
               wall_friction: float) -> None:
    """One-line errors for a tube the robot cannot be put in or that is not a tube."""
    if not math.isfinite(inner_diameter) or inner_diameter <= robot.outer_diameter:
        raise InfeasibleArgumentError(
            "tube_inner_diameter", f"must be wider than the robot ({robot.outer_diameter:g} mm "
            "across its links)", f"{inner_diameter:g} mm")
    if not math.isfinite(slope_deg) or not -90.0 <= slope_deg <= 90.0:
        raise ArgumentError("slope_deg", f"must be within -90..90 deg (0 horizontal, 90 "
                            f"vertical up), got {slope_deg:g}")
    if not math.isfinite(wall_friction) or not 0.0 <= wall_friction <= 100.0:
        raise ArgumentError("wall_friction", f"must be within 0..100 (0: frictionless), got "
                            f"{wall_friction:g}")


def gait_series(robot: Robot, gait: GaitRequest) -> Plan:
    """The displacements `actuate --gait helical-roll` sends, checked against the servos."""
    plan = gait_plan(robot, "helical-roll", frequency_hz=gait.frequency_hz,
                     amplitude_mm=gait.amplitude_mm, cycles=gait.cycles, rate_hz=RATE_HZ)
    if gait.reverse:  # the phase runs backwards: the 2nd and 3rd tendons swap
        plan = Plan(plan.time, plan.displacement[:, [0, 2, 1]], plan.tendons,
                    plan.source + ", reversed", plan.rate_hz)
    return plan


def spin_sense(robot: Robot, tendons: tuple[str, ...]) -> int:
    """+1 when the gait's pull moves from the first tendon toward the second in the
    positive azimuth sense (at the base way points), -1 otherwise."""
    wp = tendon_way_points(robot)
    index = {n: i for i, n in enumerate(robot.tendon_names)}
    az = [math.atan2(wp[index[t], 0, 1], wp[index[t], 0, 0]) for t in tendons[:2]]
    step = (az[1] - az[0] + math.pi) % (2 * math.pi) - math.pi
    return 1 if step >= 0 else -1


def helix_of(robot: Robot, amplitude_mm: float, tendons: tuple[str, ...]) -> tuple[int, float]:
    """Handedness (+1 right) and pitch angle (deg) of the free helix the gait forms (the
    model's frictionless estimate at a generic phase)."""
    from ..design.helix import fit_helix

    chain = robot.base_model().replace(friction=0.0)
    index = [robot.tendon_names.index(t) for t in tendons]
    d = np.zeros(len(robot.tendon_names))
    d[index] = amplitude_mm * np.cos(0.8 - 2 * np.pi * np.arange(3) / 3)
    eq = solve(chain, d)
    fit = fit_helix(chain.backbone(eq.joint_angles))
    return int(fit.handedness), float(fit.pitch_deg)


def no_slip_per_cycle(radius_mm: float, pitch_deg: float) -> float:
    """``2 pi r cos(phi)`` (mm per cycle), the magnitude of the no-slip advance."""
    return 2 * math.pi * radius_mm * math.cos(math.radians(pitch_deg))


def tube_for(robot: Robot, inner_diameter: float, slope_deg: float, wall_friction: float,
             gait: GaitRequest, tolerance_mm: float = 0.05) -> Tube:
    """A tube long enough for the robot and what the gait could carry it at twice the
    no-slip advance, its capsules fine enough for ``tolerance_mm`` of wall error."""
    from .mjcf import segments_for

    travel = 2 * 2 * math.pi * robot.outer_diameter / 2 * (gait.cycles + 1)
    length = robot.length_mm + 2 * (travel + TUBE_MARGIN_MM)
    n = segments_for(inner_diameter / 2, robot.outer_diameter / 2, tolerance_mm, 2.0)
    return Tube(inner_diameter, length, slope_deg, wall_friction, segments=n)


# -- the run --------------------------------------------------------------------------------

def locomote(phys: PhysicalRobot, tube: Tube, gait: GaitRequest,
             numerics: Numerics | None = None, *, snapshots: int = 5, frames: int = 0,
             progress: Callable[[float, float], None] | None = None) -> Locomotion:
    """Simulate the gait in the tube; ``snapshots`` backbones for the picture, ``frames``
    more for an animation; ``progress(done_s, total_s)`` of simulated time."""
    import mujoco

    numerics = numerics or Numerics()
    robot = phys.robot
    plan = gait_series(robot, gait)
    servo_note = ""
    try:
        check_plan(robot, plan, {s.tendon: s.zero for s in actuators_of(robot).servos},
                   model=False)
    except UjtoolError as exc:  # the servos cannot send it: simulated still, said so
        servo_note = str(exc)
    names = plan.tendons
    hand, free_pitch = helix_of(robot, gait.amplitude_mm, names)
    # laid so that the unreversed gait's forward sense (its no-slip advance, -h s along
    # the robot) points up the tube; the reversed gait then runs down it
    pointing = -hand * spin_sense(robot, names)
    xml = phys.mjcf(tube=tube, numerics=numerics, pointing=pointing)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    axis = tube.axis
    rest = np.array([phys.physical.rest_length[t] for t in names])
    act = [model.actuator(t).id for t in names]
    link_ids = [model.body(f"link{k + 1}").id for k in range(robot.n_joints)]
    sphere_ids = [model.geom("base").id] + [model.geom(f"link{k + 1}").id
                                            for k in range(robot.n_joints)]
    robot_bodies = [model.body("base").id] + link_ids
    mass = model.body_mass[robot_bodies]
    steps = max(1, int(round(1.0 / RATE_HZ / model.opt.timestep)))
    n = len(plan.time)
    axial = np.empty(n)
    roll = np.empty(n)
    tension = np.empty((n, 3))
    tip = np.empty((n, 3))
    normal = np.zeros(n)
    contacts = np.zeros(n)
    penetration = np.zeros(n)
    pitch = np.full(n, np.nan)
    allowed = tube.inner_diameter / 2 - phys.contact_radius_mm
    period = 1.0 / gait.frequency_hz
    ramp = 0.5 * period
    steady = (ramp + (0.5 * period if gait.cycles >= 2 else 0.0), ramp + gait.cycles * period)
    in_steady = np.flatnonzero((plan.time >= steady[0]) & (plan.time <= steady[1]))
    fits = set(in_steady[np.linspace(0, len(in_steady) - 1, 8).round().astype(int)].tolist()
               if len(in_steady) else [])
    pick = set(np.linspace(0, n - 1, snapshots).round().astype(int).tolist() if snapshots else [])
    movie = set(np.linspace(0, n - 1, frames).round().astype(int).tolist() if frames else [])
    film: list[tuple[float, Array, float]] = []
    shots: list[tuple[float, Array]] = []
    force6 = np.zeros(6)
    com0 = None
    base_id = model.body("base").id
    ref = _level(axis)
    prev_angle = 0.0
    turned = 0.0
    diverged: str | None = None
    started = time.perf_counter()
    with caught_warnings():
        for j in range(n):
            data.ctrl[act] = rest - plan.displacement[j] * MM
            mujoco.mj_step(model, data, nstep=steps)
            why = divergence(data) or (None if np.isfinite(data.qpos).all() else
                                       "the state is not finite")
            if why is not None:
                diverged = f"{why}, by t = {plan.time[j]:.4g} s"
                n = j  # what follows would be the reset robot: the run stops here
                break
            com = (data.xipos[robot_bodies] * mass[:, None]).sum(axis=0) / mass.sum()
            if com0 is None:
                com0 = com.copy()
            axial[j] = (com - com0) @ axis / MM
            x = data.xmat[base_id].reshape(3, 3)[:, 0]
            v = x - (x @ axis) * axis
            angle = math.atan2(float(np.cross(ref, v) @ axis), float(ref @ v))
            if j:
                turned += (angle - prev_angle + math.pi) % (2 * math.pi) - math.pi
            prev_angle = angle
            roll[j] = math.degrees(turned)
            tension[j] = -data.actuator_force[act]
            tip[j] = data.site("tip").xpos / MM
            centres = data.geom_xpos[sphere_ids] / MM
            along = centres @ axis
            inside = (along > 0) & (along < tube.length)
            radial = np.linalg.norm(centres - np.outer(along, axis), axis=1)
            if inside.any():
                penetration[j] = max(0.0, float(radial[inside].max()) - allowed)
            total = 0.0
            for c in range(data.ncon):
                mujoco.mj_contactForce(model, data, c, force6)
                total += force6[0]
            normal[j] = total
            contacts[j] = data.ncon
            t = plan.time[j]
            if j in fits:  # the helix in the tube, eight times over the steady cycles
                pitch[j] = _pitch(data, link_ids)
            if j in pick or j in movie:
                backbone = np.vstack([data.xpos[base_id]] + [data.xpos[i] for i in link_ids]
                                     + [data.site("tip").xpos]) / MM
                if j in pick:
                    shots.append((float(t), backbone))
                if j in movie:
                    film.append((float(t), backbone, float(axial[j])))
            if progress is not None and j % 25 == 0:
                progress(float(t), float(plan.time[-1]))
    wall = time.perf_counter() - started
    t_all = plan.time[:n]
    axial, roll, tension, tip = axial[:n], roll[:n], tension[:n], tip[:n]
    window = (t_all >= steady[0]) & (t_all <= steady[1])
    if window.sum() >= 3 and diverged is None:
        per_cycle = float(np.polyfit(t_all[window], axial[window], 1)[0]) * period
        roll_cycle = float(np.polyfit(t_all[window], roll[window], 1)[0]) * period
        force = float(normal[:n][window].mean())
    else:
        per_cycle = roll_cycle = force = math.nan
    sim_pitch = float(np.nanmean(pitch[:n])) if np.isfinite(pitch[:n]).any() else free_pitch
    no_slip = no_slip_per_cycle(phys.contact_radius_mm, sim_pitch)
    limits, torques = [], []
    servos = {s.tendon: s for s in actuators_of(robot).servos}
    for i, name in enumerate(names):
        s = servos[name]
        limits.append(s.torque_limit_nm)
        torques.append(float(np.abs(tension[:, i]).max(initial=0.0)) * s.spool_radius * MM)
    feasible = not servo_note and all(tq <= lim for tq, lim in zip(torques, limits, strict=True))
    weight = float(phys.bodies.total_mass_g) * 1e-3 * 9.81
    return Locomotion(
        robot=robot.name, tube=tube, gait=gait, numerics=numerics, time_s=t_all,
        commanded_mm=plan.displacement[:n], tension_n=tension, axial_mm=axial,
        roll_deg=roll, tip_mm=tip, tendons=names, snapshots=shots, steady=steady,
        advance_per_cycle_mm=per_cycle, roll_deg_per_cycle=roll_cycle,
        no_slip_advance_per_cycle_mm=no_slip, helix_pitch_deg=sim_pitch,
        wall_normal_force_n=force, weight_n=weight,
        max_tendon_tension_n=float(np.abs(tension).max(initial=0.0)),
        max_servo_torque_nm=max(torques), servo_torque_limit_nm=min(limits),
        servo_feasible=feasible, servo_note=servo_note,
        max_penetration_mm=float(penetration[:n].max(initial=0.0)),
        divergence=diverged, contacts_mean=float(contacts[:n].mean()) if n else 0.0,
        realtime_factor=float(t_all[-1] / wall) if n and wall > 0 else math.nan,
        mujoco_version=mujoco.__version__, contact_radius_mm=phys.contact_radius_mm,
        scene_xml=xml, frames=film)


def trajectory_table(run: Locomotion) -> Any:
    """trajectory.csv's table (pandas): time, commanded displacements (mm), tendon tensions
    (N), the centre of mass along the axis (mm), the base's roll (deg), the tip (mm, world)."""
    import pandas as pd

    cols: dict[str, Array] = {"time_s": run.time_s}
    for i, t in enumerate(run.tendons):
        cols[f"{t}_mm"] = run.commanded_mm[:, i]
    for i, t in enumerate(run.tendons):
        cols[f"{t}_tension_n"] = run.tension_n[:, i]
    cols["axial_mm"] = run.axial_mm
    cols["roll_deg"] = run.roll_deg
    for i, axis in enumerate("xyz"):
        cols[f"tip_{axis}_mm"] = run.tip_mm[:, i]
    return pd.DataFrame(cols)


def write_run(run: Locomotion, folder: Any) -> None:
    """trajectory.csv, scene.xml and locomotion.json into ``folder`` (staged by the
    caller: all of them appear together or none)."""
    import json
    from pathlib import Path

    folder = Path(folder)
    trajectory_table(run).to_csv(folder / "trajectory.csv", index=False, float_format="%.6g")
    (folder / "scene.xml").write_text(run.scene_xml)
    (folder / "locomotion.json").write_text(json.dumps(run.to_json(), indent=2) + "\n")


def max_slope(phys: PhysicalRobot, inner_diameter: float, wall_friction: float,
              gait: GaitRequest, numerics: Numerics | None = None,
              say: Callable[[str], None] | None = None) -> float:
    """The steepest slope (deg, to ``SLOPE_STEP_DEG``) at which the gait still advances up
    the tube over its steady cycles (while the ramp curls it, a straight robot on a steep
    slope first slides: ``advance_mm`` counts that, this does not). Bisection between a
    slope where it climbs and one where it does not; 90 deg (vertical) when it climbs even
    there, 0 when it does not advance level."""

    def climbs(slope: float) -> bool:
        tube = tube_for(phys.robot, inner_diameter, slope, wall_friction, gait)
        run = locomote(phys, tube, gait, numerics, snapshots=0)
        ok = run.stable and run.advance_per_cycle_mm > 0
        if say is not None:
            say(f"slope {slope:g} deg: {run.advance_per_cycle_mm:+.2f} mm per cycle"
                + ("" if run.stable else " (unstable)"))
        return ok

    if climbs(90.0):
        return 90.0
    if not climbs(0.0):
        return 0.0
    low, high = 0.0, 90.0
    while high - low > SLOPE_STEP_DEG:
        mid = math.floor((low + high) / 2)
        if mid <= low:
            break
        if climbs(float(mid)):
            low = float(mid)
        else:
            high = float(mid)
    return low


def _level(axis: Array) -> Array:
    """A reference direction across the axis for the roll angle: horizontal when it can be."""
    ref = np.cross(axis, [0.0, 0.0, 1.0])
    if np.linalg.norm(ref) < 1e-9:
        ref = np.array([0.0, 1.0, 0.0])
    return ref / np.linalg.norm(ref)


def _pitch(data: Any, link_ids: list[int]) -> float:
    from ..design.helix import fit_helix

    pts = np.vstack([data.xpos[i] for i in link_ids]) / MM
    try:
        return float(fit_helix(pts).pitch_deg)
    except (ValueError, np.linalg.LinAlgError):
        return math.nan
