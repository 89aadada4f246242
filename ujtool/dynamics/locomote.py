"""The helical rolling gait in a tube, simulated in MuJoCo (`ujtool locomote`): one run,
checked, set up, stepped and measured, which the CLI, the export and the sweep all call.

The robot lies in the tube, straight, on the wall's bottom, as the gait's first sample
leaves it. It is driven with the displacement series `actuate --gait helical-roll` sends
(``actuate.plan.gait_plan``: the same gait function, servo limits and ramp), one goal every
1/50 s, each followed by its spool as the servo moves it (``actuate.profile.follow``: no
faster than the servo turns, never as a jump), at the physics rate. Everything is measured
along the tube's axis, positive up the slope; the robot is laid so that its gait's forward
sense, the sense of the no-slip advance below, points up.

**The no-slip advance** (docs/locomote.md derives it). In the gait the bend direction turns
once per cycle relative to the links, so in a frame that moves with the helix every link
spins about its own axis at -2 pi f relative to the helix's Frenet frame. A link of radius r
touching the wall (bore radius R) on a helix of pitch angle phi (0 flat, 90 straight) and
handedness h stays put at its contact point only if the helix translates along the axis at
``V = -h s 2 pi f r cos(phi)`` and turns about it at ``2 pi f r sin(phi) / R`` (s = +1 when
the pull moves from the first servo's tendon toward the second's in the positive azimuth
sense, -1 the other way). Per cycle: ``2 pi r cos(phi)`` forward; the links' material turns
once backwards about their own axes while the helix turns forward by ``r sin(phi) / R``
turns, so the base, which a tether follows, rolls ``360 (1 - (r / R) sin(phi))`` degrees
per cycle. The tests check both against the chain's own kinematics and the simulation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..actuate.plan import Plan, actuators_of, check_plan
from ..actuate.profile import Follow, follow
from ..errors import ArgumentError
from ..io.description import Robot
from .contact import Hertz
from .gait import MIN_CYCLES, GaitRequest, Steady, check_amplitude, gait_series
from .live import Live
from .mjcf import MM, Numerics, Placement
from .report import SINK_TOL_MM, Locomotion, NumericsCheck, decide, warnings_of
from .robot import PhysicalRobot
from .rolling import base_roll_per_cycle, helix_of, no_slip_per_cycle, spin_sense
from .scene import placement_for, tube_length, wall_of
from .stepping import Periods, caught_warnings
from .tether import TetherLoad, tether_of
from .tube import Tube, Wall, wall_for

Array = NDArray[np.float64]

#: ``--max-slope``: the slope is found to this resolution (deg).
SLOPE_STEP_DEG = 1.0


@dataclass(frozen=True)
class Options:
    """How a run is simulated: its numerics, with the tether or without, how many backbones
    it keeps for the picture (``snapshots``) and for an animation (``frames``)."""

    numerics: Numerics = field(default_factory=Numerics)
    tether: bool = True
    snapshots: int = 5
    frames: int = 0


# -- checks ---------------------------------------------------------------------------------

def check_request(robot: Robot, tube: Tube, gait: GaitRequest) -> Plan:
    """Everything a run refuses before its parts are built: the tube the robot does not fit
    in, a gait `actuate` refuses, a pull beyond the servos. Returns the gait's series."""
    tube.check_fits(robot.outer_diameter)
    check_amplitude(robot, gait.amplitude_mm)
    if not math.isfinite(gait.cycles) or gait.cycles < MIN_CYCLES:
        raise ArgumentError("cycles", f"must be at least {MIN_CYCLES:g}: the advance is "
                            f"measured over the full-amplitude cycles, got {gait.cycles:g}")
    plan = gait_series(robot, gait)
    check_plan(robot, plan, {s.tendon: s.zero for s in actuators_of(robot).servos},
               model=False, speed=False)
    return plan


# -- set-up ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Setup:
    """A run ready to step: what it simulates and the scene it runs."""

    phys: PhysicalRobot
    tube: Tube
    gait: GaitRequest
    options: Options
    plan: Plan
    wall: Wall
    placement: Placement
    tether: TetherLoad | None
    hand: int
    free_pitch: float | None
    spools: Follow
    speed_limit_mm_s: Array
    scene_xml: str = field(repr=False)

    @property
    def numerics(self) -> Numerics:
        return self.options.numerics


def prepare(phys: PhysicalRobot, tube: Tube, gait: GaitRequest,
            options: Options = Options()) -> Setup:
    """Check the request, lay the robot in its tube (so that the unreversed gait's no-slip
    sense, ``-h s`` along the robot, points up it), size the wall and the tether, follow
    the gait's goals with the servos and write the scene."""
    from ..actuate.plan import speed_limit_mm_s

    robot = phys.robot
    plan = check_request(robot, tube, gait)
    names = plan.tendons
    hand, free_pitch = helix_of(robot, gait.amplitude_mm, names)
    pointing = -hand * spin_sense(robot, names)
    wall = wall_of(phys, tube, gait.cycles)
    middle = (wall.length - pointing * robot.length_mm) / 2
    base_along = middle  # the base's origin along the axis
    behind = base_along if gait.sense > 0 else wall.length - base_along
    tether = tether_of(robot, behind) if options.tether else None
    placement = placement_for(phys, wall, pointing, tether, gait.sense)
    act = actuators_of(robot)
    servos = {s.tendon: s for s in act.servos}
    limits = np.array([speed_limit_mm_s(servos[t], act.profile_velocity) for t in names])
    spools = follow(plan.time, plan.displacement, limits, options.numerics.timestep)
    xml = phys.mjcf(placement, numerics=options.numerics)
    return Setup(phys, tube, gait, options, plan, wall, placement, tether, hand, free_pitch,
                 spools, limits, xml)


def exported_scene(phys: PhysicalRobot, tube: Tube | None = None) -> tuple[str, Wall | None]:
    """What `export mjcf` writes: the robot fixed to the world, or free in ``tube`` (which
    it must fit in), lying on a ring of wall capsules, a scene that stands on its own
    (``locomote``'s exact bore needs its stepping loop). Returns the MJCF and the wall."""
    if tube is None:
        return phys.mjcf(), None
    tube.check_fits(phys.robot.outer_diameter)
    wall = wall_for(tube, phys.contact_radius_mm, tube_length(phys, 3.0), capsules=True)
    return phys.mjcf(placement_for(phys, wall, 1, None, 1)), wall


# -- the run --------------------------------------------------------------------------------

def locomote(phys: PhysicalRobot, tube: Tube, gait: GaitRequest,
             options: Options = Options(), *,
             progress: Callable[[float, float], None] | None = None) -> Locomotion:
    """Simulate the gait in the tube and measure it; ``progress(done_s, total_s)`` of
    simulated time."""
    setup = prepare(phys, tube, gait, options)
    return measure(setup, simulate(setup, progress))


@dataclass
class Series:
    """What a run recorded: per control sample (N) the state, per control period what its
    physics steps measured, and how the run ended."""

    time_s: Array
    goal_mm: Array
    spool_mm: Array
    tension_n: Array
    axial_mm: Array
    roll_deg: Array
    tip_mm: Array
    periods: Periods
    pitch_deg: Array
    snapshots: list[tuple[float, Array]]
    frames: list[tuple[float, Array, float]]
    max_penetration_mm: float
    divergence: str | None
    left_tube: bool
    wall_s: float


def simulate(setup: Setup, progress: Callable[[float, float], None] | None = None
             ) -> Series:
    """Step the scene through the gait, one control period at a time."""
    phys, wall, plan = setup.phys, setup.wall, setup.plan
    tethered = setup.placement.tethered
    live = Live(phys, wall, setup.scene_xml, plan.tendons, setup.placement.tether_drag_n)
    data = live.data
    axis = wall.tube.axis
    if tethered:
        pull, live.torsion = _tether_loads(setup)
        live.pull(pull)
    per = live.per
    controls = live.controls(setup.spools.spool_mm)
    steady = Steady.of(setup.gait)
    # the run ends with the full-amplitude cycles: a robot that stops curling (the ramp
    # out) slides back wherever the slope is steeper than its straight friction angle
    n = int(np.searchsorted(plan.time, steady.end + 1e-9))
    periods = Periods.empty(n, len(plan.tendons))
    axial, roll, tip = np.empty(n), np.empty(n), np.empty((n, 3))
    tension = np.zeros((n, 3))
    pitch = np.full(n, np.nan)
    in_steady = np.flatnonzero((plan.time >= steady.start) & (plan.time <= steady.end))
    fits = set(in_steady[np.linspace(0, len(in_steady) - 1, 8).round().astype(int)].tolist()
               if len(in_steady) else [])
    pick = _picks(n, setup.options.snapshots)
    movie = _picks(n, setup.options.frames)
    film: list[tuple[float, Array, float]] = []
    shots: list[tuple[float, Array]] = []
    com0 = live.com_m
    release = 0.5 / setup.gait.frequency_hz  # the end of the ramp in
    sunk = 0.0
    diverged: str | None = None
    left = False
    started = time.perf_counter()
    with caught_warnings():
        for j in range(n):
            if j:
                why = live.period(controls[(j - 1) * per + 1: j * per + 1], periods, j)
                if why is not None:
                    diverged = f"{why}, by t = {plan.time[j]:.4g} s"
                    n = j  # what follows would be the reset robot: the run stops here
                    break
            axial[j] = (live.com_m - com0) @ axis / MM
            live.follow_roll()
            roll[j] = math.degrees(live.turned)
            tension[j] = -data.actuator_force[live.act]
            tip[j] = data.site("tip").xpos / MM
            centres = live.sphere_centres_mm()
            along = centres @ axis
            if not ((along > 0) & (along < wall.length)).all():
                left = True
                n = j + 1
                break
            sunk = max(sunk, live.excess_mm())
            t = float(plan.time[j])
            if live.held and t >= release - 1e-9:
                live.release()
            if j in fits:  # the helix in the tube, eight times over the steady cycles
                pitch[j] = _pitch(live.backbone_mm()[1:-1])
            if j in pick or j in movie:
                backbone = live.backbone_mm()
                if j in pick:
                    shots.append((t, backbone))
                if j in movie:
                    film.append((t, backbone, float(axial[j])))
            if progress is not None and j % 25 == 0:
                progress(t, float(plan.time[n - 1]))
    wall_s = time.perf_counter() - started
    goal = setup.spools.goal_mm[::per][:n]
    spool = setup.spools.spool_mm[::per][:n]
    return Series(plan.time[:n], goal, spool, tension[:n], axial[:n], roll[:n], tip[:n],
                  periods.cut(n), pitch[:n], shots, film, max(0.0, sunk), diverged, left,
                  wall_s)


def _tether_loads(setup: Setup) -> tuple[Array, float]:
    """The tether's weight on the base (world frame, N) and its torsion (N m/rad)."""
    tether = setup.tether
    assert tether is not None
    return (-tether.along_slope_n(setup.tube.slope_deg) * setup.tube.axis,
            tether.torsion_nm_per_rad)


def _picks(n: int, count: int) -> set[int]:
    return set(np.linspace(0, n - 1, count).round().astype(int).tolist()) if count else set()


def _pitch(points: Array) -> float:
    from ..design.helix import fit_helix

    try:
        return float(fit_helix(points).pitch_deg)
    except (ValueError, np.linalg.LinAlgError):
        return math.nan


# -- measures --------------------------------------------------------------------------

def measure(setup: Setup, series: Series) -> Locomotion:
    """The run's figures: the steady cycles' advance and roll (linear fits), every force and
    tension over every physics step (the steady mean, the run's peak), its outcome and
    warnings."""
    import mujoco

    phys, gait, tube = setup.phys, setup.gait, setup.tube
    robot = phys.robot
    p = series.periods
    t = series.time_s
    window_s = Steady.of(gait)
    period = 1.0 / gait.frequency_hz
    window = (t >= window_s.start) & (t <= window_s.end)
    complete = series.divergence is None and not series.left_tube and window.sum() >= 3
    nan = math.nan
    if complete:
        per_cycle = float(np.polyfit(t[window], series.axial_mm[window], 1)[0]) * period
        roll_cycle = float(np.polyfit(t[window], series.roll_deg[window], 1)[0]) * period
    else:
        per_cycle = roll_cycle = nan
    steps = float(p.steps[window].sum())

    def mean(values: Array) -> float:
        return float(values[window].sum() / steps) if steps else nan

    normal = mean(p.normal_sum)
    contacts = mean(p.contacts_sum)
    per_contact = normal / contacts if contacts and math.isfinite(normal) else nan
    indented = float(p.indented[window].sum())
    indentation = float(p.indentation_sum[window].sum() / indented) if indented else nan
    hertz = Hertz.of(tube.wall, tube.radius, phys.contact_radius_mm)
    hertz_depth = (hertz.indentation_mm(per_contact)
                   if math.isfinite(per_contact) else nan)
    tension_mean = {name: (float(p.tension_sum[window, i].sum() / steps) if steps else nan)
                    for i, name in enumerate(series_names(setup))}
    peak_tension = p.tension_max.max(axis=0) if len(p.steps) else np.zeros(3)
    fits = series.pitch_deg[np.isfinite(series.pitch_deg)]
    pitch = float(fits.mean()) if len(fits) else setup.free_pitch
    if gait.amplitude_mm == 0:
        pitch = None
    no_slip = no_slip_per_cycle(phys.contact_radius_mm, pitch)
    no_slip_roll = (None if pitch is None else
                    base_roll_per_cycle(phys.contact_radius_mm, tube.radius, pitch))
    act = actuators_of(robot)
    servos = {s.tendon: s for s in act.servos}
    torques = [float(peak_tension[i]) * servos[n].spool_radius * 1e-3
               for i, n in enumerate(series_names(setup))]
    limits = [servos[n].torque_limit_nm for n in series_names(setup)]
    demand = (np.abs(np.diff(setup.plan.displacement, axis=0)).max(initial=0.0)
              * setup.plan.rate_hz)
    speed_ok = bool(demand <= setup.speed_limit_mm_s.min() * 1.0001)
    torque_ok = all(tq <= lim * 1.0001 for tq, lim in zip(torques, limits, strict=True))
    weight = float(phys.bodies.total_mass_g) * 1e-3 * 9.81
    tether = setup.tether if setup.placement.tethered else None
    pull = (0.0 if tether is None else
            max(0.0, tether.along_slope_n(tube.slope_deg)) + tether.drag_n(tube.slope_deg))
    drag = mean(p.drag_sum) if tether is not None else 0.0
    twist = float(series.roll_deg[-1]) / 360.0 if len(series.roll_deg) else 0.0
    at_limit = float(p.at_limit[window].sum() / steps) if steps else 0.0
    sunk = series.max_penetration_mm > SINK_TOL_MM
    lag = float(setup.spools.max_lag_mm)
    stiffness_source = "calibrated" if robot.physics.joint_stiffness is not None else "default"
    outcome = decide(gait, diverged=series.divergence is not None, sunk=sunk,
                     left_tube=series.left_tube,
                     advance_mm=float(series.axial_mm[-1]) if len(series.axial_mm) else 0.0,
                     per_cycle=per_cycle, no_slip=no_slip, robot_length_mm=robot.length_mm)
    numerics = {"timestep_s": setup.numerics.timestep, "impratio": setup.numerics.impratio,
                "noslip_iterations": setup.numerics.noslip_iterations,
                "masses": "the robot's own"}
    run = Locomotion(
        robot=robot.name, tube=tube, wall=setup.wall, gait=gait,
        numerics_timestep=setup.numerics.timestep,
        numerics=numerics, time_s=t, commanded_mm=series.goal_mm, spool_mm=series.spool_mm,
        tension_n=series.tension_n, axial_mm=series.axial_mm, roll_deg=series.roll_deg,
        tip_mm=series.tip_mm, tendons=series_names(setup), snapshots=series.snapshots,
        steady=(window_s.start, window_s.end), outcome=outcome, warnings=[],
        advance_per_cycle_mm=per_cycle, roll_deg_per_cycle=roll_cycle,
        no_slip_advance_per_cycle_mm=no_slip, no_slip_roll_deg_per_cycle=no_slip_roll,
        helix_pitch_deg=pitch, wall_normal_force_n=normal,
        wall_normal_force_peak_n=float(p.normal_max[window].max(initial=0.0))
        if window.any() else nan,
        wall_indentation_mm=indentation, wall_hertz_indentation_mm=hertz_depth,
        wall_contact_force_n=per_contact, weight_n=weight, tension_mean_n=tension_mean,
        max_tendon_tension_n=float(peak_tension.max(initial=0.0)),
        max_servo_torque_nm=max(torques), servo_torque_limit_nm=min(limits),
        servo_feasible=speed_ok and torque_ok, servo_speed_mm_s=float(demand),
        servo_speed_limit_mm_s=float(setup.speed_limit_mm_s.min()), servo_lag_mm=lag,
        at_bend_limit_fraction=at_limit, tether=tether, tether_drag_n=drag,
        tether_pull_n=pull, tether_twist_turns=twist,
        max_penetration_mm=series.max_penetration_mm, divergence=series.divergence,
        left_tube=series.left_tube or outcome == "left_the_tube",
        joint_stiffness_nmm=robot.joint_stiffness_nmm,
        joint_stiffness_source=stiffness_source,
        contacts_mean=contacts if math.isfinite(contacts) else 0.0,
        realtime_factor=float(t[-1] / series.wall_s) if len(t) and series.wall_s > 0 else nan,
        mujoco_version=mujoco.__version__, contact_radius_mm=phys.contact_radius_mm,
        scene_xml=setup.scene_xml, frames=series.frames)
    run.warnings.extend(warnings_of(run))
    return run


def series_names(setup: Setup) -> tuple[str, ...]:
    return setup.plan.tendons


# -- studies of a run -----------------------------------------------------------------------

def check_numerics(phys: PhysicalRobot, tube: Tube, gait: GaitRequest, run: Locomotion,
                   options: Options = Options()) -> Locomotion:
    """The run again at half the time step: ``run`` with its ``numerics_check``."""
    half = locomote(phys, tube, gait, replace(options, numerics=options.numerics.halved(),
                                              snapshots=0, frames=0))
    return replace(run, numerics_check=NumericsCheck.of(run, half))


def max_slope(phys: PhysicalRobot, tube: Tube, gait: GaitRequest,
              options: Options = Options(),
              say: Callable[[str], None] | None = None) -> float:
    """The steepest slope (deg, to ``SLOPE_STEP_DEG``) at which the outcome is ``advances``:
    the steady cycles and the run as a whole both advance up the tube. Bisection between a
    slope where it climbs and one where it does not; 90 deg (vertical) when it climbs even
    there, 0 when it does not advance level."""
    quiet = replace(options, snapshots=0, frames=0)

    def climbs(slope: float) -> bool:
        run = locomote(phys, replace(tube, slope_deg=slope), gait, quiet)
        if say is not None:
            say(f"slope {slope:g} deg: {run.advance_per_cycle_mm:+.2f} mm per cycle, "
                f"{run.outcome}")
        return run.outcome == "advances"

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
