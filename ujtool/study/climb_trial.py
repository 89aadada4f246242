"""One trial of `design for-tube`: a design made from the search's values, routed for the
tube, checked, and its climb simulated; its two objectives, its checks and why it fails.

The checks, in the order they are made (a trial stops at the first that fails, and the
later ones are not made; the simulation runs only for a design that passes the first five):

- ``robot_length``: the links' count times length within the search's bounds;
- ``fits_tube``: `design routing` finds the helix of the trial's pitch pressing on the bore
  (the robot fits in the tube, and the pitch is one its joints and length can form);
- ``buildable``: the routed design passes `design parts`' checks;
- ``servo_range``: the gait's amplitude within every servo's ``max_displacement``;
- ``servo_speed``: the spools can follow the gait (the fastest the gait asks of a spool,
  within what the servo turns it at);
- ``servo_torque``: the largest tendon tension of the run times the spool radius within the
  servo's torque limit (its stall torque, or its current limit's);
- ``advances``: `locomote`'s outcome at the slope is ``advances``, with the tether;
- ``grip``: a grip margin (wall friction x normal force over the load along the axis, the
  tether's included) of at least ``MIN_GRIP``;
- ``numerics``: the run at half the time step advances within 5 % of it (`locomote
  --check-numerics`), made last because it costs two runs.

Each check's violation is a number, positive when it fails (the amount for the continuous
ones, 1 for a yes/no one), for the optimizer's constraints. A trial that fails in a way no
check names (a description whose keys clash is ``buildable``'s) has the reason ``error``.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import UjtoolError
from ..io.description import Robot
from .climb_space import OWN_KEYS

CHECKS = ("robot_length", "fits_tube", "buildable", "servo_range", "servo_speed",
          "servo_torque", "advances", "grip", "numerics")
#: The grip margin a design needs at the slope.
MIN_GRIP = 1.5
#: Full-amplitude cycles of each trial's run (a sweep's locomotion default).
CYCLES = 2.0

#: The measured columns of a trial (after its values), with their types.
COLUMNS: dict[str, str] = {
    "robot_length_mm": "float", "helix_pitch_deg": "float", "pitch_window_low_deg": "float",
    "pitch_window_high_deg": "float", "tendon_twist_deg": "float",
    "tendon_radius_mm": "float", "tendon_passage": "str", "lead_mm": "float",
    "amplitude_mm": "float", "frequency_hz": "float", "outcome": "str",
    "speed_mm_s": "float", "advance_per_cycle_mm": "float", "slip_ratio": "float",
    "grip_margin": "float", "wall_normal_force_n": "float", "max_tendon_tension_n": "float",
    "max_servo_torque_nm": "float", "servo_torque_limit_nm": "float",
    "torque_fraction": "float", "servo_speed_mm_s": "float",
    "servo_speed_limit_mm_s": "float", "numerics_change_pct": "float",
    "feasible": "bool", "reason": "str", "detail": "str", "seconds": "float",
}


@dataclass
class TrialResult:
    """What a trial measured (``measures``: the ``COLUMNS`` it reached), each check's
    violation (``violations``: positive fails; a check not reached is absent), the first
    failing check and its message."""

    measures: dict[str, Any] = field(default_factory=dict)
    violations: dict[str, float] = field(default_factory=dict)
    reason: str | None = None
    detail: str | None = None

    @property
    def feasible(self) -> bool:
        return self.reason is None and len(self.violations) == len(CHECKS)

    @property
    def speed_mm_s(self) -> float:
        return float(self.measures.get("speed_mm_s", math.nan))

    @property
    def torque_fraction(self) -> float:
        return float(self.measures.get("torque_fraction", math.nan))

    def check(self, name: str, violation: float, detail: str | None = None) -> bool:
        """Record check ``name``; False (and the reason) when it fails."""
        self.violations[name] = float(violation)
        if violation > 0 and self.reason is None:
            self.reason, self.detail = name, detail
        return violation <= 0

    def fail(self, name: str, detail: str) -> TrialResult:
        self.check(name, 1.0, detail)
        return self

    def row(self) -> dict[str, Any]:
        return {**{k: self.measures.get(k) for k in COLUMNS}, "feasible": self.feasible,
                "reason": self.reason, "detail": self.detail}


@dataclass(frozen=True)
class Built:
    """A trial's design: the routed robot, its routing result, and its gait."""

    robot: Robot
    routing: Any  # design.routing.RoutingDesign
    amplitude_mm: float
    frequency_hz: float


@dataclass(frozen=True)
class ClimbTrial:
    """The trial function of `design for-tube` (picklable, sent to the Dask workers once):
    the base design, the tube and the search's length bounds."""

    base: Robot
    tube: Any  # dynamics.tube.Tube
    length_mm: tuple[float, float] | None = None
    cycles: float = CYCLES
    check_numerics: bool = True

    def __call__(self, values: Mapping[str, Any]) -> TrialResult:
        started = time.perf_counter()
        result = TrialResult()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # routing's notes: its reasons are the rows'
                self._run(values, result)
        except UjtoolError as exc:  # what no check names: the row says what it was
            result.fail("error", str(exc))
        except Exception as exc:  # noqa: BLE001 - a trial's failure is its row, not the search's
            result.fail("error", f"{type(exc).__name__}: {exc}")
        result.measures["seconds"] = time.perf_counter() - started
        return result

    # -- the steps ----------------------------------------------------------------------------

    def robot_of(self, values: Mapping[str, Any]) -> Robot:
        """The base with the trial's description keys."""
        updates = {k: v for k, v in values.items() if k not in OWN_KEYS}
        return self.base.with_updates(updates) if updates else self.base

    def build(self, values: Mapping[str, Any], result: TrialResult | None = None,
              robot: Robot | None = None) -> Built:
        """Route the trial's robot (``robot``, default ``robot_of(values)``) for the tube at
        its pitch (``design_routing``) and size its gait. Raises the routing's
        InfeasibleError when no helix of that pitch fits."""
        from ..design.routing import Request, design_routing, pitch_window

        result = result if result is not None else TrialResult()
        robot = robot if robot is not None else self.robot_of(values)
        k = len(robot.tendons)
        request = Request(45.0, self.tube.inner_diameter, k)
        low, high = pitch_window(robot, request.helix_radius(robot), request.min_turns)
        if "helix_pitch" in values:
            pitch = float(values["helix_pitch"])
        else:
            pitch = low + float(values.get("pitch_in_window", 0.5)) * (high - low)
        result.measures.update(pitch_window_low_deg=low, pitch_window_high_deg=high,
                               helix_pitch_deg=pitch)
        routed = design_routing(robot, Request(pitch, self.tube.inner_diameter, k))
        amplitude = float(values.get("amplitude_factor", 1.28)) * routed.gait_amplitude_mm
        return Built(routed.robot, routed, amplitude, float(values.get("frequency", 0.33)))

    def _run(self, values: Mapping[str, Any], result: TrialResult) -> None:
        from ..errors import DescriptionError

        try:
            robot = self.robot_of(values)
        except DescriptionError as exc:  # keys that clash (links shorter than the joints)
            result.fail("buildable", f"{exc.key}: {exc.message}")
            return
        m = result.measures
        m["robot_length_mm"] = robot.length_mm
        m["frequency_hz"] = float(values.get("frequency", 0.33))
        if self.length_mm is not None:
            lo, hi = self.length_mm
            over = max(lo - robot.length_mm, robot.length_mm - hi, 0.0) / robot.length_mm
            if not result.check("robot_length", over or -1.0,
                                f"{robot.length_mm:g} mm long, outside {lo:g}..{hi:g} mm"):
                return
        else:
            result.check("robot_length", -1.0)
        try:
            built = self.build(values, result, robot)
        except UjtoolError as exc:  # the routing's InfeasibleError, or a refused request
            result.fail("fits_tube", str(exc))
            return
        result.check("fits_tube", -1.0)
        routed = built.routing
        m.update(tendon_twist_deg=routed.routing.twist_deg,
                 tendon_radius_mm=routed.routing.radius_mm, tendon_passage=routed.passage,
                 lead_mm=routed.gait_amplitude_mm, amplitude_mm=built.amplitude_mm)
        failure = buildable(built.robot)
        if not result.check("buildable", 1.0 if failure else -1.0, failure):
            return
        if not self._servos(built, result):
            return
        self._climb(built, result)

    def _servos(self, built: Built, result: TrialResult) -> bool:
        """The servos' range and speed, before anything is simulated."""
        from ..actuate.plan import actuators_of, check_plan
        from ..dynamics.gait import GaitRequest, gait_series

        act = actuators_of(built.robot)
        reach = min(s.max_displacement for s in act.servos[:3])
        if not result.check("servo_range", built.amplitude_mm / reach - 1.0,
                            f"amplitude {built.amplitude_mm:.1f} mm beyond the servos' "
                            f"{reach:g} mm (max_displacement)"):
            return False
        plan = gait_series(built.robot, GaitRequest(built.frequency_hz, built.amplitude_mm,
                                                    self.cycles))
        # what `locomote` itself checks before it runs (speeds recorded, not refused)
        report = check_plan(built.robot, plan, {s.tendon: s.zero for s in act.servos},
                            model=False, speed=False)
        demand = max(report.max_speed_mm_s[t] for t in plan.tendons)
        limit = min(report.speed_limit_mm_s[t] for t in plan.tendons)
        result.measures.update(servo_speed_mm_s=demand, servo_speed_limit_mm_s=limit)
        return result.check("servo_speed", demand / limit - 1.0,
                            f"the gait asks {demand:.0f} mm/s of a spool, the servo turns it "
                            f"at {limit:.0f} mm/s")

    def _climb(self, built: Built, result: TrialResult) -> None:
        """The run at the slope (with the tether), then, for a design that passes every
        other check, the same run at half the time step."""
        from ..dynamics.locomote import GaitRequest, Options, check_numerics, locomote
        from ..dynamics.robot import physical_robot

        phys = physical_robot(built.robot, "<design>")
        gait = GaitRequest(built.frequency_hz, built.amplitude_mm, self.cycles)
        options = Options(tether=True, snapshots=0)
        run = locomote(phys, self.tube, gait, options)
        m = result.measures
        fraction = run.max_servo_torque_nm / run.servo_torque_limit_nm
        grip = run.grip_margin
        m.update(outcome=run.outcome, speed_mm_s=run.advance_per_cycle_mm * gait.frequency_hz,
                 advance_per_cycle_mm=run.advance_per_cycle_mm, slip_ratio=run.slip_ratio,
                 grip_margin=grip, wall_normal_force_n=run.wall_normal_force_n,
                 max_tendon_tension_n=run.max_tendon_tension_n,
                 max_servo_torque_nm=run.max_servo_torque_nm,
                 servo_torque_limit_nm=run.servo_torque_limit_nm, torque_fraction=fraction)
        ok = result.check("servo_torque", fraction - 1.0,
                          f"a tendon needs {run.max_servo_torque_nm:.2f} N m of its servo, "
                          f"beyond its {run.servo_torque_limit_nm:.2f} N m")
        ok &= result.check("advances", -1.0 if run.outcome == "advances" else 1.0,
                           f"outcome {run.outcome}")
        margin = math.inf if grip is None else grip
        ok &= result.check("grip", MIN_GRIP - margin if math.isfinite(margin) else -1.0,
                           f"grip margin {margin:.2f}, below {MIN_GRIP:g}")
        if not ok:
            return
        if not self.check_numerics:
            result.check("numerics", -1.0)
            return
        checked = check_numerics(phys, self.tube, gait, run, options).numerics_check
        assert checked is not None
        m["numerics_change_pct"] = checked.change_pct
        result.check("numerics", -1.0 if checked.converged else 1.0,
                     f"half the time step changes the advance by {checked.change_pct:+.1f} %")


def buildable(robot: Robot) -> str | None:
    """The first of `design parts`' checks that fails (``key: message``), or None: the
    sweep's ``buildable`` measure's check."""
    from .measures import design_failure

    exc = design_failure(robot)
    return None if exc is None else f"{exc.key}: {exc.message}"
