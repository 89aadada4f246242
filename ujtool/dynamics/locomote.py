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

from ..actuate.plan import Plan, actuators_of, check_plan, gait_plan
from ..actuate.profile import Follow, follow
from ..errors import ArgumentError
from ..io.description import Robot, tendon_way_points
from ..model.estimate import solve
from .live import Live
from .mjcf import MM, Numerics, Placement
from .report import Locomotion, NumericsCheck, Steady, measure
from .robot import PhysicalRobot
from .scene import placement_for, wall_of
from .stepping import Periods, caught_warnings
from .tether import TetherLoad, tether_of
from .tube import Tube, Wall

Array = NDArray[np.float64]

#: Control rate of the simulated servos (Hz): `actuate`'s default.
RATE_HZ = 50.0
#: Fewest full-amplitude cycles a run has (the steady window is at least one).
MIN_CYCLES = 1.0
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

    @property
    def sense(self) -> int:
        """+1 up the tube (the unreversed gait's forward sense), -1 down."""
        return -1 if self.reverse else 1


@dataclass(frozen=True)
class Options:
    """How a run is simulated: its numerics, with the tether or without, how many backbones
    it keeps for the picture (``snapshots``) and for an animation (``frames``)."""

    numerics: Numerics = field(default_factory=Numerics)
    tether: bool = True
    snapshots: int = 5
    frames: int = 0


# -- checks ---------------------------------------------------------------------------------

def gait_series(robot: Robot, gait: GaitRequest) -> Plan:
    """The displacements `actuate --gait helical-roll` sends (its refusals included)."""
    plan = gait_plan(robot, "helical-roll", frequency_hz=gait.frequency_hz,
                     amplitude_mm=gait.amplitude_mm, cycles=gait.cycles, rate_hz=RATE_HZ)
    if gait.reverse:  # the phase runs backwards: the 2nd and 3rd tendons swap
        plan = Plan(plan.time, plan.displacement[:, [0, 2, 1]], plan.tendons,
                    plan.source + ", reversed", plan.rate_hz)
    return plan


def check_amplitude(robot: Robot, amplitude_mm: float) -> None:
    """Refuse a pull the servos cannot send: beyond a servo's ``max_displacement``."""
    for j, s in enumerate(actuators_of(robot).servos[:3]):
        if amplitude_mm > s.max_displacement:
            raise ArgumentError("amplitude_mm", f"must be at most {s.max_displacement:g} mm: "
                                f"the gait pulls tendon {s.tendon} by its amplitude, and "
                                f"actuators.servos[{j}].max_displacement allows "
                                f"{s.max_displacement:g} mm (the servos could not send it); "
                                f"got {amplitude_mm:g}")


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


# -- the helix ------------------------------------------------------------------------------

def spin_sense(robot: Robot, tendons: tuple[str, ...]) -> int:
    """+1 when the gait's pull moves from the first tendon toward the second in the
    positive azimuth sense (at the base way points), -1 otherwise."""
    wp = tendon_way_points(robot)
    index = {n: i for i, n in enumerate(robot.tendon_names)}
    az = [math.atan2(wp[index[t], 0, 1], wp[index[t], 0, 0]) for t in tendons[:2]]
    step = (az[1] - az[0] + math.pi) % (2 * math.pi) - math.pi
    return 1 if step >= 0 else -1


def helix_of(robot: Robot, amplitude_mm: float, tendons: tuple[str, ...]
             ) -> tuple[int, float | None]:
    """Handedness (+1 right) and pitch angle (deg) of the free helix the gait forms (the
    model's frictionless estimate at a generic phase); pitch None for the straight robot
    (amplitude 0), which forms none."""
    from ..design.helix import fit_helix

    if amplitude_mm == 0:
        return 1, None
    chain = robot.base_model().replace(friction=0.0)
    index = [robot.tendon_names.index(t) for t in tendons]
    d = np.zeros(len(robot.tendon_names))
    d[index] = amplitude_mm * np.cos(0.8 - 2 * np.pi * np.arange(3) / 3)
    eq = solve(chain, d)
    fit = fit_helix(chain.backbone(eq.joint_angles))
    return int(fit.handedness), float(fit.pitch_deg)


def no_slip_per_cycle(radius_mm: float, pitch_deg: float | None) -> float:
    """``2 pi r cos(phi)`` (mm per cycle), the magnitude of the no-slip advance; 0 without
    a helix."""
    if pitch_deg is None or not math.isfinite(pitch_deg):
        return 0.0
    return 2 * math.pi * radius_mm * math.cos(math.radians(pitch_deg))


def base_roll_per_cycle(radius_mm: float, bore_radius_mm: float, pitch_deg: float) -> float:
    """``360 (1 - (r / R) sin(phi))``: the base's roll per cycle without slip (deg, in the
    sense of the helix's own turning)."""
    return 360.0 * (1.0 - radius_mm / bore_radius_mm * math.sin(math.radians(pitch_deg)))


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
    contact_force_n: float   # the force per contact the wall's stiffness was set at (N)
    wall_stiffness_n_m: Array  # (bodies,) each contact's stiffness as simulated (N/m)
    wall_capped: bool        # the wall is stiffer than the time step resolves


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
                  wall_s, live.force, live.stiffness.copy(), live.capped)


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
