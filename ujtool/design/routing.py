"""Tendon routing for a helix of chosen pitch in a narrow tube (`ujtool design routing`).

A helical tendon with constant twist per link, pulled, bends every joint toward the azimuth
where it crosses that joint, and that azimuth advances by the twist from joint to joint: the
chain curls into a (discrete) helix. Per joint, the bend angle sets the curvature and the
twist the torsion (``helix.discrete_helix``). Pressing on the wall of a tube of inner
diameter D leaves a robot of diameter d a centreline helix of radius (D - d) / 2, so the
requested pitch angle fixes both; the closed form gives the starting point and the fast
estimator is the design truth: the search moves twist, tendon radius and displacement until
the helix fitted to the *estimated* backbone has the requested pitch and its envelope
touches the tube's bore.

Friction makes the tension, and with it the bend, fall along a pulled tendon; the helix
then tightens toward the tip. The search keeps the envelope inside the bore everywhere and
reports how far the shape stays from the wall (``wall_gap_mm``).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from ..errors import ArgumentError, InfeasibleArgumentError
from ..io.description import Robot
from ..model.chain import Chain, Equilibrium
from ..model.commands import FREE
from ..model.estimate import solve
from ..shapes.forward import Shape
from .channels import helical_radius_range, passage_of
from .helix import HelixFit, fit_helix, uniform_chain_for

Array = NDArray[np.float64]

PITCH_TOL_DEG = 0.5        # achieved pitch must be this close to the request
ENVELOPE_CLEARANCE = 0.05  # mm: the design's (smooth) outermost vertex sits this far inside
MAX_TENDONS = 12


@dataclass(frozen=True)
class Request:
    """What `design routing` is asked for (mm, deg)."""

    pitch_deg: float
    tube_inner_diameter: float
    tendons: int = 3
    min_turns: float = 1.0
    wall_tolerance: float = 0.5

    def validate(self, robot: Robot) -> None:
        """One-line InputError / InfeasibleError for requests that cannot make sense."""
        if not 0 < self.pitch_deg < 90 or not math.isfinite(self.pitch_deg):
            raise ArgumentError("pitch_deg", f"must be between 0 and 90 deg (0 flat circle, "
                                f"90 straight), got {self.pitch_deg:g}")
        if not self.tube_inner_diameter > 0 or not math.isfinite(self.tube_inner_diameter):
            raise ArgumentError("tube_inner_diameter", "must be a positive diameter in mm, "
                                f"got {self.tube_inner_diameter:g}")
        if not 1 <= self.tendons <= MAX_TENDONS:
            raise ArgumentError("tendons", f"must be 1..{MAX_TENDONS}, got {self.tendons}")
        if not self.min_turns > 0:
            raise ArgumentError("min_turns", f"must be > 0, got {self.min_turns:g}")
        if not self.wall_tolerance > 0:
            raise ArgumentError("wall_tolerance", f"must be > 0 mm, got {self.wall_tolerance:g}")
        robot_d = robot.outer_diameter
        if self.tube_inner_diameter <= robot_d + 2 * ENVELOPE_CLEARANCE:
            key = ("manufacturing.link_outer_diameter" if robot_d > robot.tube.outer_diameter
                   else "tube.outer_diameter")
            raise InfeasibleArgumentError(
                "tube_inner_diameter",
                f"no helix fits, the robot itself is {robot_d:g} mm wide ({key}); the closest "
                "achievable pitch is 90 deg (straight); give a bore wider than "
                f"{robot_d:g} mm", f"{self.tube_inner_diameter:g} mm")

    def helix_radius(self, robot: Robot) -> float:
        """Centreline helix radius (mm) whose envelope just touches the bore."""
        return (self.tube_inner_diameter - robot.outer_diameter) / 2 - ENVELOPE_CLEARANCE


@dataclass
class Routing:
    """Helical routing of k tendons, 360/k deg apart (deg, mm)."""

    twist_deg: float
    radius_mm: float
    azimuth_deg: float = 0.0  # of the first tendon, at the base

    def tendons(self, names: Sequence[str]) -> list[dict[str, Any]]:
        k = len(names)
        return [{"name": name, "routing": "helical", "radius": round(self.radius_mm, 4),
                 "azimuth": round((self.azimuth_deg + 360.0 * i / k) % 360.0, 4),
                 "twist": round(self.twist_deg, 4)} for i, name in enumerate(names)]


@dataclass
class RoutingDesign:
    """The result of ``design_routing``.

    ``robot``: the new description; ``displacements``: mm per tendon that form the helix
    (the lead tendon pulled, the others at the helical-roll gait's phase-0 values);
    ``fit``: the helix fitted to the estimated backbone; ``wall_gap_mm`` (n+1,): per
    backbone vertex, the bore radius minus (distance from the helix axis + robot radius).
    """

    request: Request
    robot: Robot
    routing: Routing
    displacements: dict[str, float]
    shape: Shape
    fit: HelixFit
    target_radius_mm: float
    wall_gap_mm: Array
    seconds: float
    evaluations: int
    notes: list[str] = field(default_factory=list)
    passage: str = "bore"  # how the tendons cross the joints (channels.passage_of)
    # every passage searched: what it reached, or why not (``to_json``'s "passages")
    passages: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def pitch_deg(self) -> float:
        return self.fit.pitch_deg

    @property
    def envelope_diameter_mm(self) -> float:
        """Outer diameter of the swept robot about the helix axis (robot diameter included)."""
        return 2 * float(self.fit.radial_mm.max()) + self.robot.outer_diameter

    @property
    def gait_amplitude_mm(self) -> float:
        """Amplitude of `actuate --gait helical-roll` that forms this helix at every phase:
        the lead tendon's pull (the gait's cosine peaks there)."""
        return self.displacements[self.robot.tendon_names[0]]

    @property
    def presses_along_length(self) -> bool:
        """Every backbone vertex within ``request.wall_tolerance`` of the bore."""
        return bool(self.wall_gap_mm.max() <= self.request.wall_tolerance)

    @property
    def crossing_clearance(self) -> tuple[float, str, int]:
        """At the helix: the smallest clearance (mm; negative: it touches) of a tendon
        crossing, channel-wide, to its joint module's bore; the tendon and the joint."""
        from .crossings import crossing_clearance  # the CAD side: imported only when asked

        return crossing_clearance(self.robot, np.radians(self.shape.joint_angles_deg))

    @property
    def turns(self) -> float:
        return abs(self.fit.turn_deg) * (len(self.fit.radial_mm) - 1) / 360.0

    def to_json(self) -> dict[str, Any]:
        names = self.robot.tendon_names
        gap = self.wall_gap_mm
        return {
            "pitch_deg": round(self.pitch_deg, 4),
            "requested_pitch_deg": self.request.pitch_deg,
            "displacements": {k: round(v, 4) for k, v in self.displacements.items()},
            "helix_radius_mm": round(self.fit.radius_mm, 4),
            "target_helix_radius_mm": round(self.target_radius_mm + ENVELOPE_CLEARANCE, 4),
            "envelope_diameter_mm": round(self.envelope_diameter_mm, 4),
            "tube_inner_diameter_mm": self.request.tube_inner_diameter,
            "robot_diameter_mm": self.robot.outer_diameter,
            "tendon_passage": self.passage,
            "passages": self.passages,
            "wall_gap_mm": {"min": round(float(gap.min()), 4), "max": round(float(gap.max()), 4),
                            "mean": round(float(gap.mean()), 4)},
            "presses_along_length": self.presses_along_length,
            "wall_tolerance_mm": self.request.wall_tolerance,
            "fit_rms_mm": round(self.fit.rms_mm, 4),
            "turns": round(self.turns, 3),
            "handedness": "right" if self.fit.handedness > 0 else "left",
            "routing": {"twist_deg": round(self.routing.twist_deg, 4),
                        "radius_mm": round(self.routing.radius_mm, 4),
                        "azimuths_deg": {t["name"]: t["azimuth"]
                                         for t in self.routing.tendons(names)}},
            "gait_amplitude_mm": round(self.gait_amplitude_mm, 4),
            "gait": {"name": "helical-roll", "amplitude_mm": round(self.gait_amplitude_mm, 4),
                     "offset_mm": 0.0, "tendons": list(names)},
            "tendon_crossing_clearance_mm": round(self.crossing_clearance[0], 4),
            "joints_at_stop": int(self.shape.equilibrium.at_limit.reshape(-1, 2).any(1).sum()),
            "friction": self.robot.model.friction,
            "seconds": round(self.seconds, 3),
            "estimates": self.evaluations,
        }


# -- the pieces -----------------------------------------------------------------------------

def helix_joint_angles(bend_rad: float, twist_rad: float, n: int,
                       azimuth_rad: float = 0.0) -> Array:
    """Joint state (2n,) of the uniform discrete helix: joint k bends by ``bend_rad`` toward
    azimuth ``azimuth + k twist`` (positive beta toward +x, positive alpha toward -y)."""
    az = azimuth_rad + twist_rad * np.arange(n)
    return np.stack([-bend_rad * np.sin(az), bend_rad * np.cos(az)], axis=1).ravel()


def gait_displacements(lead_mm: float, k: int) -> Array:
    """Displacements (k,) of the helical-roll gait at phase 0: ``lead cos(2 pi i / k)``."""
    return lead_mm * np.cos(2 * np.pi * np.arange(k) / k)


def radius_bounds(robot: Robot, twist_deg: float) -> tuple[float, float]:
    """Tendon radius range (mm) that `design parts` accepts for helical tendons with this
    twist per link: crossings through the joint module's open bore, link channels with
    ``manufacturing.min_wall`` to the links' outer wall and bore (a chord across ``twist``
    dips toward the axis by ``cos(twist / 2)``). The rule is ``channels.helical_radius_range``,
    the one the checks of `design parts` use."""
    return helical_radius_range(robot, twist_deg)


def pitch_window(robot: Robot, radius_mm: float, min_turns: float) -> tuple[float, float]:
    """Closed-form range of pitch angles (deg) a uniform helix of this radius can have:
    low end where the per-joint bend reaches ``joint.bend_limit``, high end where the whole
    length makes ``min_turns`` turns."""
    link = float(robot.link_lengths.mean())
    lam = math.radians(robot.joint.bend_limit)
    # bend = cos(phi)^2 l / r <= limit (each axis meets the full bend as the direction turns)
    low = math.degrees(math.acos(min(1.0, math.sqrt(lam * radius_mm / link))))
    # turns = n twist / 2pi, twist = sin(phi) cos(phi) l / r  ->  sin(2 phi) >= ...
    need = 4 * math.pi * min_turns * radius_mm / robot.length_mm
    high = 90.0 - math.degrees(math.asin(min(1.0, need))) / 2 if need < 1 else 45.0
    return low, high


def soft_max(values: Array, sharpness: float = 100.0) -> float:
    """Smooth upper bound of max(values) (mm), at most log(N)/sharpness above it: keeps the
    outermost-vertex condition differentiable when the outermost vertex changes."""
    top = float(values.max())
    return top + float(np.log(np.exp(sharpness * (values - top)).sum())) / sharpness


def wall_gap(fit: HelixFit, robot_radius: float, tube_radius: float) -> Array:
    return tube_radius - (fit.radial_mm + robot_radius)


class _Evaluator:
    """Estimated shape and fitted helix for a candidate routing; counts estimates."""

    def __init__(self, robot: Robot, names: list[str]) -> None:
        self.robot, self.names, self.count = robot, names, 0
        self._axis: Array | None = None  # last fitted axis: warm start of the next fit

    def chain(self, routing: Routing) -> Chain:
        robot = with_routing(self.robot, routing, self.names)
        return robot.to_model()

    def shape(self, routing: Routing, lead_mm: float,
              chain: Chain | None = None) -> tuple[Equilibrium, HelixFit]:
        self.count += 1
        chain = chain or self.chain(routing)
        eq = solve(chain, gait_displacements(lead_mm, len(self.names)))
        fit = fit_helix(eq.backbone, self._axis)
        if fit.rms_mm > 0.5:  # a poor warm start, or no longer one helix: try every start
            fit = min(fit, fit_helix(eq.backbone), key=lambda f: f.rms_mm)
        self._axis = fit.axis
        return eq, fit


def with_routing(robot: Robot, routing: Routing, names: list[str]) -> Robot:
    """A copy of ``robot`` with its tendons replaced by the routing (servos of tendons that
    no longer exist are dropped)."""
    updates: dict[str, Any] = {"tendons": routing.tendons(names)}
    if robot.actuators is not None:
        servos = [s.model_dump(mode="python") for s in robot.actuators.servos
                  if s.tendon in names]
        updates["actuators.servos"] = servos
    return robot.with_updates(updates)


def tendon_names(robot: Robot, k: int) -> list[str]:
    """Keep the description's names when it has k tendons (its servos stay valid)."""
    if len(robot.tendons) == k:
        return list(robot.tendon_names)
    return [f"t{i}" for i in range(k)]


# -- the search -----------------------------------------------------------------------------

def _solve_twist_and_pull(ev: _Evaluator, pitch: float, target_r: float, radius: float,
                          azimuth: float, start: tuple[float, float]
                          ) -> tuple[Routing, float, Equilibrium, HelixFit, float]:
    """For a fixed tendon radius: twist and lead pull whose estimated helix has the pitch and
    whose outermost vertex sits at ``target_r`` from the axis. Returns the misfit too."""
    cache: dict[tuple[float, float], tuple[Equilibrium, HelixFit]] = {}

    def run(x: Array) -> tuple[Equilibrium, HelixFit]:
        key = (float(x[0]), float(x[1]))
        if key not in cache:
            cache[key] = ev.shape(Routing(x[0], radius, azimuth), x[1])
        return cache[key]

    def residual(x: Array) -> Array:
        eq, fit = run(x)
        # a shape beyond the limits is not a design: push back along the pull
        short = 0.0 if eq.feasible else 10.0 * (x[1] - float(eq.reached[0]))
        return np.array([(fit.pitch_deg - pitch) / 0.1,
                         (soft_max(fit.radial_mm) - target_r) / 0.01, short])

    x0 = np.array(start)
    res = least_squares(residual, x0, x_scale=np.array([5.0, 2.0]), diff_step=1e-4,
                        bounds=([1e-3, 1e-3], [179.0, np.inf]), xtol=1e-10, ftol=1e-10,
                        max_nfev=60)
    eq, fit = run(res.x)
    return Routing(float(res.x[0]), radius, azimuth), float(res.x[1]), eq, fit, float(res.cost)


def _closed_form_start(ev: _Evaluator, pitch: float, target_r: float, radius: float
                       ) -> tuple[float, float]:
    link = float(ev.robot.link_lengths.mean())
    bend, twist = uniform_chain_for(target_r, pitch, link)
    chain = ev.chain(Routing(math.degrees(twist), radius))
    q = helix_joint_angles(bend, twist, ev.robot.n_joints)
    lead = float(chain.displacement(q)[0])
    return math.degrees(twist), max(lead, 1e-2)


def searched_passages(robot: Robot) -> list[str]:
    """The tendon passages `design routing` searches: the description's
    ``manufacturing.tendon_passage`` when it gives one; otherwise through the joint modules'
    bore and, on links wider than the tube, outside the modules too."""
    if robot.manufacturing.tendon_passage is not None:
        return [robot.manufacturing.tendon_passage]
    wide = robot.outer_diameter > robot.tube.outer_diameter
    return ["bore", "outside"] if wide else ["bore"]


def design_routing(robot: Robot, request: Request, *,
                   progress: Callable[[str], None] | None = None) -> RoutingDesign:
    """Search the routing (twist, radius, base azimuth) and the pull that make the estimated
    shape a helix of the requested pitch pressing on the bore, along every passage the
    robot's links allow (``searched_passages``). Of the designs found, the one whose tendon
    crossings stay clear of the joint modules at the helix wins; then the larger moment arm.

    Raises InfeasibleError (naming the closest achievable pitch) when no routing within the
    joint limits and the channel radius range reaches it.
    """
    request.validate(robot)
    started = time.perf_counter()
    say = progress or (lambda _msg: None)
    found: dict[str, RoutingDesign] = {}
    failed: dict[str, InfeasibleArgumentError] = {}
    unfit: dict[str, bool] = {}  # no tendon radius fits that passage's channel rules
    count = 0
    for passage in searched_passages(robot):
        say(f"searching tendons crossing the joints {_THROUGH[passage]}")
        trial = robot.with_updates({"manufacturing.tendon_passage": passage})
        try:
            found[passage] = design = _route(trial, request, say)
            count += design.evaluations
        except InfeasibleArgumentError as exc:
            failed[passage] = exc
            unfit[passage] = _no_radius(trial, request)
    if not found:
        raise failed.get(passage_of(robot), next(iter(failed.values())))
    chosen = min(found, key=lambda p: (found[p].crossing_clearance[0] < 0,
                                       -found[p].routing.radius_mm))
    design = found[chosen]
    design.passage = chosen
    for passage, other in found.items():
        clearance, name, joint = other.crossing_clearance
        design.passages[passage] = {
            "feasible": True, "radius_mm": round(other.routing.radius_mm, 4),
            "twist_deg": round(other.routing.twist_deg, 4),
            "tendon_crossing_clearance_mm": round(clearance, 4),
            "closest_tendon": name, "at_joint": joint}
    for passage, error in failed.items():
        design.passages[passage] = {"feasible": False, "no_radius_fits": unfit[passage],
                                    "reason": str(error)}
    design.seconds = time.perf_counter() - started
    design.evaluations = count
    for note in design.notes:
        warnings.warn(note, stacklevel=2)
    return design


_THROUGH = {"bore": "through the joint modules' bore",
            "outside": "outside the joint modules"}


def passage_summary(design: RoutingDesign) -> str:
    """One sentence: along which passage the tendons cross the joints, over which other,
    and why."""
    chosen = design.passages[design.passage]
    why = []
    for passage, seen in design.passages.items():
        if passage == design.passage:
            continue
        if not seen["feasible"]:
            why.append(f"{passage}: " + ("no tendon radius fits its channels"
                                         if seen["no_radius_fits"] else
                                         "no routing reaches the pitch"))
        elif seen["tendon_crossing_clearance_mm"] < 0:
            why.append(f"{passage}: tendon {seen['closest_tendon']} would touch joint "
                       f"{seen['at_joint']}'s module at the helix")
        else:
            why.append(f"{passage}: radius {seen['radius_mm']:.2f} mm, a shorter moment arm")
    if not why:
        why.append("the only passage searched")
    return (f"tendons cross the joints {_THROUGH[design.passage]} "
            f"(manufacturing.tendon_passage: {design.passage}; radius "
            f"{chosen['radius_mm']:.2f} mm, crossings "
            f"{chosen['tendon_crossing_clearance_mm']:.2f} mm clear of the modules at the "
            f"helix); {'; '.join(why)}")


def _no_radius(robot: Robot, request: Request) -> bool:
    """No tendon radius fits the channel rules at the twist of the closed-form helix."""
    twist = uniform_chain_for(request.helix_radius(robot), request.pitch_deg,
                              float(robot.link_lengths.mean()))[1]
    lo, hi = radius_bounds(robot, math.degrees(twist))
    return lo > hi


def _route(robot: Robot, request: Request, say: Callable[[str], None]) -> RoutingDesign:
    """``design_routing`` along the one passage the description names."""
    names = tendon_names(robot, request.tendons)
    target_r = request.helix_radius(robot)
    low, high = pitch_window(robot, target_r, request.min_turns)
    ev = _Evaluator(robot, names)
    if not low <= request.pitch_deg <= high:
        closest = _closest_achievable(robot, request, ev, low, high)
        raise InfeasibleArgumentError("pitch_deg", _infeasible_message(
            robot, request, target_r, low, high, closest), f"{request.pitch_deg:g}")
    say(f"searching twist, radius and pull for {request.pitch_deg:g} deg")
    design = _search(ev, request, target_r)
    if design is None or not _acceptable(design, request):
        closest = _closest_achievable(robot, request, ev, low, high)
        raise InfeasibleArgumentError("pitch_deg", _infeasible_message(
            robot, request, target_r, low, high, closest, design), f"{request.pitch_deg:g}")
    if design.crossing_clearance[0] < 0:
        # The crossings touch a module's bore at the helix: take the largest radius of the
        # range whose crossings clear it, if there is one, and settle the pull there.
        radius = _clear_radius(design)
        if radius is not None:
            say(f"tendon radius {radius:.3f} mm keeps the crossings clear of the bore")
            redo = _search(ev, request, target_r, radius=radius,
                           start=(design.routing.twist_deg, design.gait_amplitude_mm))
            if redo is not None and _acceptable(redo, request):
                design = redo
    design.evaluations = ev.count
    if not design.presses_along_length:
        gap = design.wall_gap_mm
        where = design.shape.arc_lengths_mm[int(np.argmax(gap))]
        design.notes.append(
            f"friction {robot.model.friction:g} tapers the helix: up to {gap.max():.2f} mm "
            f"off the wall (at {where:.0f} mm of arc; tolerance {request.wall_tolerance:g} "
            f"mm), so it presses on the wall only part of its length")
    clearance, name, joint = design.crossing_clearance
    if clearance < 0:
        design.notes.append(
            f"at the helix, tendon {name} touches joint {joint}'s module bore (its crossing "
            f"reaches {-clearance:.2f} mm into it): the straight crossings the model assumes "
            "do not hold there; a smaller tendon radius or joint.half_gap, or links wider "
            "than the tube (manufacturing.link_outer_diameter) would keep clear")
    return design


def _clear_radius(design: RoutingDesign, margin: float = 0.005) -> float | None:
    """The largest tendon radius (mm) in the channel range, at most the design's, whose
    crossings stay ``margin`` clear of the module bore at the design's joint angles (the
    shape does not depend on the radius without friction); None if even the smallest
    touches."""
    from .crossings import crossing_clearance
    from .joint import JointGeometry

    robot, routing = design.robot, design.routing
    q = np.radians(design.shape.joint_angles_deg)
    geom = JointGeometry.from_robot(robot)
    names = list(robot.tendon_names)

    def spare(radius: float) -> float:
        trial = with_routing(robot, Routing(routing.twist_deg, radius, routing.azimuth_deg),
                             names)
        return crossing_clearance(trial, q, geom)[0] - margin

    lo, hi = radius_bounds(robot, routing.twist_deg)[0], routing.radius_mm
    if spare(lo) < 0:
        return None
    for _ in range(30):  # bisection: lo clears, hi touches
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spare(mid) >= 0 else (lo, mid)
    return lo


def _search(ev: _Evaluator, request: Request, target_r: float, *,
            radius: float | None = None, azimuth: float = 0.0,
            start: tuple[float, float] | None = None) -> RoutingDesign | None:
    robot, pitch = ev.robot, request.pitch_deg
    link = float(robot.link_lengths.mean())
    twist0 = math.degrees(uniform_chain_for(target_r, pitch, link)[1])
    if radius_bounds(robot, twist0)[0] > radius_bounds(robot, twist0)[1]:
        return None
    tube_r, robot_r = request.tube_inner_diameter / 2, robot.outer_diameter / 2
    candidates = []

    def at_radius(where: float) -> None:
        """Solve at the fraction ``where`` of the channel's radius range; that range depends
        on the twist found, so settle the two together (a few fixed-point steps)."""
        twist, guess = twist0, start
        for _ in range(5):
            lo, hi = radius_bounds(robot, twist)
            rho = float(np.clip(radius if radius is not None else lo + where * (hi - lo),
                                lo, hi)) if lo <= hi else lo
            first = guess or _closed_form_start(ev, pitch, target_r, rho)
            routing, lead, eq, fit, misfit = _solve_twist_and_pull(ev, pitch, target_r, rho,
                                                                   azimuth, first)
            lo, _ = radius_bounds(robot, routing.twist_deg)
            outside = max(0.0, lo - rho)
            if outside <= 1e-6 or radius is not None:
                break
            twist, guess = routing.twist_deg, (routing.twist_deg, lead)
        cost = (float(wall_gap(fit, robot_r, tube_r).max()) + misfit
                + (0.0 if eq.feasible else 100.0))
        candidates.append((cost, outside, routing, lead, eq, fit))

    if radius is not None or robot.model.friction == 0:
        at_radius(0.5)  # without friction the radius only scales the pull
    else:
        # friction: a smaller radius wraps less (tension falls less along the tendon), a
        # larger one has more lever arm; compare both ends of the range and its middle
        for where in (0.0, 0.5, 1.0):
            at_radius(where)
    inside = [c for c in candidates if c[1] <= 1e-6]
    if not inside:
        return None
    _, _, routing, lead, eq, fit = min(inside, key=lambda c: c[0])
    fit = min(fit, fit_helix(eq.backbone), key=lambda f: f.rms_mm)  # the report's fit: cold
    new = with_routing(robot, routing, ev.names)
    shape = Shape(eq, tuple(ev.names))
    disp = dict(zip(ev.names, map(float, gait_displacements(lead, len(ev.names))), strict=True))
    return RoutingDesign(request, new, routing, disp, shape, fit, target_r,
                         wall_gap(fit, robot_r, tube_r), 0.0, ev.count)


def _acceptable(design: RoutingDesign, request: Request) -> bool:
    return bool(design.shape.feasible and design.shape.equilibrium.converged
                and abs(design.pitch_deg - request.pitch_deg) <= PITCH_TOL_DEG
                and design.envelope_diameter_mm <= request.tube_inner_diameter
                and design.turns >= request.min_turns - 1e-6)


def _closest_achievable(robot: Robot, request: Request, ev: _Evaluator, low: float,
                        high: float, max_trials: int = 8) -> float | None:
    """The achievable pitch nearest the request, to 0.25 deg: from the closed-form window's
    nearer end (or the request itself) inward in 1 deg steps, confirmed by the estimator,
    then halved twice toward the request."""
    if low > high:
        return None
    target = request.pitch_deg
    inward = 1.0 if target < 0.5 * (low + high) else -1.0
    first = min(max(target, low), high)
    if first == target:
        first += inward  # the request itself failed

    def reached(pitch: float) -> bool:
        trial = Request(pitch, request.tube_inner_diameter, request.tendons,
                        request.min_turns, request.wall_tolerance)
        design = _search(ev, trial, request.helix_radius(robot))
        return design is not None and _acceptable(design, trial)

    pitch, found = first, None
    for _ in range(max_trials):
        if not low - 1e-9 <= pitch <= high + 1e-9:
            break
        if reached(pitch):
            found = pitch
            break
        pitch += inward
    if found is None:
        return None
    outer = found - inward if found != first else min(max(target, low), high)
    for _ in range(2):  # bisect between the last failure (or the bound) and the success
        mid = 0.5 * (outer + found)
        if abs(mid - found) < 1e-9:
            break
        if reached(mid):
            found = mid
        else:
            outer = mid
    return round(found, 2)


def _infeasible_message(robot: Robot, request: Request, target_r: float, low: float,
                        high: float, closest: float | None,
                        design: RoutingDesign | None = None) -> str:
    what = (f"a {request.pitch_deg:g} deg helix of radius {target_r + ENVELOPE_CLEARANCE:.2f} "
            f"mm (pressing on a {request.tube_inner_diameter:g} mm bore)")
    if request.pitch_deg < low:
        why = (f"needs {_bend_needed(robot, request, target_r):.1f} deg of bend per joint, "
               f"beyond joint.bend_limit {robot.joint.bend_limit:g} deg")
    elif request.pitch_deg > high:
        why = f"makes fewer than {request.min_turns:g} turn(s) over the {robot.length_mm:g} mm"
    elif design is not None:
        why = (f"is not reached by any routing the estimator finds (best: "
               f"{design.pitch_deg:.1f} deg, wall gap up to {design.wall_gap_mm.max():.2f} mm, "
               f"friction {robot.model.friction:g})")
    elif passage_of(robot) == "outside":
        why = ("leaves no tendon radius that crosses the joints outside the modules, clear "
               "of them up to joint.bend_limit, within the links (see "
               "manufacturing.link_outer_diameter)")
    else:
        why = ("leaves no tendon radius that crosses the joints through the module's bore "
               "and keeps manufacturing.min_wall around the link channels (see "
               "manufacturing.link_inner_diameter)")
    near = (f"closest achievable pitch: {closest:g} deg" if closest is not None
            else "no pitch is achievable with this robot and tube")
    return f"{what} {why}; {near}"


def _bend_needed(robot: Robot, request: Request, target_r: float) -> float:
    bend, _ = uniform_chain_for(target_r, request.pitch_deg, float(robot.link_lengths.mean()))
    return math.degrees(bend)


def friction_sensitivity(design: RoutingDesign, frictions: Sequence[float] | None = None
                         ) -> list[dict[str, float]]:
    """The designed routing and actuation re-estimated at other friction coefficients:
    achieved pitch, helix radius and envelope per mu."""
    mu = design.robot.model.friction
    if frictions is None:
        frictions = sorted({0.0, 0.5 * mu, mu, 1.5 * mu, 2 * mu} if mu > 0
                           else {0.0, 0.02, 0.05, 0.1})
    names = design.robot.tendon_names
    d = np.array([design.displacements[k] for k in names])
    out = []
    for f in frictions:
        chain = design.robot.to_model().replace(friction=float(f))
        eq = solve(chain, np.where(np.isfinite(d), d, FREE))
        fit = fit_helix(eq.backbone)
        out.append({"friction": float(f), "pitch_deg": fit.pitch_deg,
                    "helix_radius_mm": fit.radius_mm,
                    "envelope_diameter_mm": 2 * float(fit.radial_mm.max())
                    + design.robot.outer_diameter,
                    "fit_rms_mm": fit.rms_mm, "feasible": bool(eq.feasible)})
    return out
