"""What a locomotion run reports: its measures over every physics step, its honest outcome
and its warnings (``Locomotion``, ``measure``), and the files `locomote --out` writes.

Outcomes, in the order they are decided (docs/locomote.md, "What it reports"):

- ``unstable``: MuJoCo's integration blew up, or a link sank into the wall beyond the
  indentation its force explains;
- ``left_the_tube``: the robot left the simulated tube, or its centre of mass ended more
  than one robot length from where it started, against the gait's sense;
- ``spins_in_place``: the steady advance is below 5 % of the no-slip advance (for the
  straight robot, which forms no helix: below 0.1 mm per cycle);
- ``advances``: the steady cycles and the run as a whole both advance in the gait's sense;
- ``slides_back``: anything else.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .gait import GaitRequest

if TYPE_CHECKING:
    from .tether import TetherLoad
    from .tube import Tube, Wall

Array = NDArray[np.float64]

OUTCOMES = ("advances", "slides_back", "spins_in_place", "left_the_tube", "unstable")
#: A contact sunk further into the wall than its spring explains at its force, by more
#: than this (mm), makes the run unstable.
SINK_TOL_MM = 0.25
#: ``spins_in_place``: |slip ratio| below this.
SPIN_SLIP = 0.05
#: ... or, for the straight robot, a steady advance below this (mm per cycle).
SPIN_MM = 0.1
#: A slip ratio above this is faster than rolling: a numerical warning.
FAST_SLIP = 1.02
#: ``--check-numerics``: converged when halving the step changes the advance by at most
#: this (%).
CONVERGED_PCT = 5.0
#: A steady wall force below this many times the robot's weight across the axis: it
#: barely touches the wall (its weight alone puts it there).
BARELY = 1.5


@dataclass(frozen=True)
class NumericsCheck:
    """The run again at half the time step: its advance per cycle and the change (%)."""

    timestep_s: float
    advance_per_cycle_mm: float
    change_pct: float
    converged: bool

    @classmethod
    def of(cls, run: Locomotion, half: Locomotion) -> NumericsCheck:
        """The change relative to the larger of the run's advance and 5 % of its no-slip
        advance (a robot that barely moves is not judged on noise)."""
        scale = max(abs(run.advance_per_cycle_mm), SPIN_SLIP * run.no_slip_advance_per_cycle_mm,
                    SPIN_MM)
        change = 100.0 * (half.advance_per_cycle_mm - run.advance_per_cycle_mm) / scale
        ok = math.isfinite(change) and abs(change) <= CONVERGED_PCT and half.outcome == run.outcome
        return cls(half.numerics_timestep, half.advance_per_cycle_mm, change, ok)

    def to_json(self) -> dict[str, Any]:
        return {"timestep_s": self.timestep_s,
                "advance_per_cycle_mm": _r(self.advance_per_cycle_mm, 3),
                "change_pct": _r(self.change_pct, 2), "converged": self.converged}


@dataclass(frozen=True)
class Locomotion:
    """One simulated run: what `locomote` reports (``to_json``) and the series behind it."""

    robot: str
    tube: Tube
    wall: Wall
    gait: GaitRequest
    numerics_timestep: float
    numerics: dict[str, Any]
    time_s: Array              # (N,) control samples
    commanded_mm: Array        # (N, 3) the goals sent
    spool_mm: Array            # (N, 3) where the spools were
    tension_n: Array           # (N, 3) tendon tensions at the samples
    axial_mm: Array            # (N,) centre of mass along the axis from its start
    roll_deg: Array            # (N,) the base's turn about the axis from its start
    tip_mm: Array              # (N, 3) world frame
    tendons: tuple[str, ...]
    snapshots: list[tuple[float, Array]]  # (time, backbone (n+1, 3) world mm)
    steady: tuple[float, float]
    outcome: str
    warnings: list[str]
    advance_per_cycle_mm: float
    roll_deg_per_cycle: float
    no_slip_advance_per_cycle_mm: float
    no_slip_roll_deg_per_cycle: float | None
    helix_pitch_deg: float | None
    wall_normal_force_n: float
    wall_normal_force_peak_n: float
    wall_indentation_mm: float
    wall_hertz_indentation_mm: float
    wall_contact_force_n: float
    weight_n: float
    tension_mean_n: dict[str, float]
    max_tendon_tension_n: float
    max_servo_torque_nm: float
    servo_torque_limit_nm: float
    servo_feasible: bool
    servo_speed_mm_s: float
    servo_speed_limit_mm_s: float
    servo_lag_mm: float
    at_bend_limit_fraction: float
    tether: TetherLoad | None
    tether_drag_n: float
    tether_pull_n: float
    tether_twist_turns: float
    max_penetration_mm: float
    divergence: str | None
    left_tube: bool
    joint_stiffness_nmm: float
    joint_stiffness_source: str
    contacts_mean: float
    realtime_factor: float
    mujoco_version: str
    contact_radius_mm: float
    scene_xml: str = field(repr=False)
    frames: list[tuple[float, Array, float]] = field(default_factory=list, repr=False)
    max_slope_deg: float | None = None
    numerics_check: NumericsCheck | None = None

    @property
    def advance_mm(self) -> float:
        return float(self.axial_mm[-1]) if len(self.axial_mm) else math.nan

    @property
    def stable(self) -> bool:
        """Neither diverged, nor sank into the wall, nor left the tube."""
        return self.outcome not in ("unstable", "left_the_tube")

    @property
    def instability(self) -> str | None:
        """Why the run is not ``stable``, or None when it is."""
        if self.divergence is not None:
            return self.divergence
        if self.outcome == "unstable":
            return (f"a link {self.max_penetration_mm:.2f} mm deeper into the wall than its "
                    "contact force explains")
        if self.outcome == "left_the_tube":
            return "the robot left the tube"
        return None

    @property
    def slip_ratio(self) -> float | None:
        ns = self.no_slip_advance_per_cycle_mm
        if ns == 0 or not math.isfinite(self.advance_per_cycle_mm):
            return None
        return self.gait.sense * self.advance_per_cycle_mm / ns

    @property
    def load_n(self) -> float:
        """What the grip must hold along the axis: the weight's pull down the slope and the
        tether's (its weight and the most its drag holds)."""
        s = math.sin(math.radians(abs(self.tube.slope_deg)))
        return self.weight_n * s + self.tether_pull_n

    @property
    def grip_margin(self) -> float | None:
        """Wall friction x normal force over ``load_n``; None when nothing pulls."""
        load = self.load_n
        if load < 1e-12 or not math.isfinite(self.wall_normal_force_n):
            return None
        return self.tube.friction * self.wall_normal_force_n / load

    def to_json(self) -> dict[str, Any]:
        tube = self.tube.to_json() | {"length_mm": round(self.wall.length, 3),
                                      "wall_capsules": self.wall.segments}
        return {
            "robot": self.robot,
            "outcome": self.outcome,
            "warnings": list(self.warnings),
            "tube": tube,
            "gait": {"name": "helical-roll", "frequency_hz": self.gait.frequency_hz,
                     "amplitude_mm": self.gait.amplitude_mm, "cycles": self.gait.cycles,
                     "reverse": self.gait.reverse},
            "advance_mm": _r(self.advance_mm, 3),
            "advance_per_cycle_mm": _r(self.advance_per_cycle_mm, 3),
            "speed_mm_s": _r(self.advance_per_cycle_mm * self.gait.frequency_hz, 3),
            "roll_deg_per_cycle": _r(self.roll_deg_per_cycle, 2),
            "no_slip_advance_per_cycle_mm": _r(self.no_slip_advance_per_cycle_mm, 3),
            "no_slip_roll_deg_per_cycle": _r(self.no_slip_roll_deg_per_cycle, 2),
            "slip_ratio": _r(self.slip_ratio, 3),
            "helix_pitch_deg": _r(self.helix_pitch_deg, 2),
            "wall_normal_force_n": _r(self.wall_normal_force_n),
            "wall_normal_force_peak_n": _r(self.wall_normal_force_peak_n),
            "wall_contact_force_n": _r(self.wall_contact_force_n),
            "wall_indentation_mm": _r(self.wall_indentation_mm, 4),
            "wall_hertz_indentation_mm": _r(self.wall_hertz_indentation_mm, 4),
            "weight_n": _r(self.weight_n),
            "grip_margin": _r(self.grip_margin, 3),
            "tendon_tension_mean_n": {k: _r(v, 3) for k, v in self.tension_mean_n.items()},
            "max_tendon_tension_n": _r(self.max_tendon_tension_n, 3),
            "max_servo_torque_nm": _r(self.max_servo_torque_nm),
            "servo_torque_limit_nm": _r(self.servo_torque_limit_nm),
            "servo_speed_mm_s": _r(self.servo_speed_mm_s, 2),
            "servo_speed_limit_mm_s": _r(self.servo_speed_limit_mm_s, 2),
            "servo_lag_mm": _r(self.servo_lag_mm, 3),
            "servo_feasible": self.servo_feasible,
            "at_bend_limit_fraction": _r(self.at_bend_limit_fraction, 4),
            "tether": None if self.tether is None else self.tether.to_json(),
            "tether_drag_n": _r(self.tether_drag_n),
            "tether_twist_turns": _r(self.tether_twist_turns, 3),
            "joint_stiffness_nmm_per_rad": _r(self.joint_stiffness_nmm, 3),
            "joint_stiffness_source": self.joint_stiffness_source,
            "stable": self.stable,
            "divergence": self.divergence,
            "max_penetration_mm": _r(self.max_penetration_mm),
            "contacts_mean": _r(self.contacts_mean, 2),
            "realtime_factor": _r(self.realtime_factor, 2),
            "mujoco_version": self.mujoco_version,
            "max_slope_deg": self.max_slope_deg,
            "numerics": dict(self.numerics),
            "numerics_check": None if self.numerics_check is None
            else self.numerics_check.to_json(),
        }


def _r(v: float | None, n: int = 4) -> float | None:
    if v is None or not math.isfinite(v):
        return None
    return round(float(v), n)


# -- measuring a run ------------------------------------------------------------------------

def decide(gait: GaitRequest, *, diverged: bool, sunk: bool, left_tube: bool,
           advance_mm: float, per_cycle: float, no_slip: float, robot_length_mm: float) -> str:
    """The run's outcome (the module's docstring gives the rules): ``advance_mm`` the whole
    run's, ``per_cycle`` the steady cycles' (both along the axis)."""
    if diverged or sunk:
        return "unstable"
    net = gait.sense * advance_mm
    if left_tube or net < -robot_length_mm:
        return "left_the_tube"
    if not math.isfinite(per_cycle):
        return "unstable"
    steady = gait.sense * per_cycle
    if (no_slip > 0 and abs(steady) < SPIN_SLIP * no_slip) or (no_slip == 0
                                                              and abs(steady) < SPIN_MM):
        return "spins_in_place"
    if steady > 0 and net > 0:
        return "advances"
    return "slides_back"


def warnings_of(run: Locomotion) -> list[str]:
    """What the figures of a run should be read with."""
    out = []
    slip = run.slip_ratio
    if slip is not None and slip > FAST_SLIP:
        out.append(f"numerics: slip ratio {slip:.2f} is faster than rolling without slip "
                   f"(above {FAST_SLIP:g}); check the run with --check-numerics")
    across = run.weight_n * math.cos(math.radians(run.tube.slope_deg))
    if math.isfinite(run.wall_normal_force_n) and run.wall_normal_force_n < BARELY * across:
        out.append(f"the robot barely touches the wall: the steady wall force "
                   f"{run.wall_normal_force_n:.3g} N is hardly more than its weight across "
                   f"the axis ({across:.3g} N): the helix does not press on the bore")
    if run.at_bend_limit_fraction > 0:
        out.append(f"joints at their bend limit {100 * run.at_bend_limit_fraction:.1f} % of "
                   "the steady cycles: the pull bends the robot to its stops")
    if run.servo_speed_mm_s > run.servo_speed_limit_mm_s * 1.0001:
        out.append(f"the gait asks {run.servo_speed_mm_s:.0f} mm/s of the spools and the "
                   f"servos turn them at {run.servo_speed_limit_mm_s:.0f} mm/s: the run "
                   f"follows the servos, up to {run.servo_lag_mm:.1f} mm behind the command")
    if run.max_servo_torque_nm > run.servo_torque_limit_nm * 1.0001:
        out.append(f"a tendon needs {run.max_servo_torque_nm:.2f} N m of its servo, beyond "
                   f"its {run.servo_torque_limit_nm:.2f} N m: the tension is held at the "
                   "servo's limit")
    if run.numerics_check is not None and not run.numerics_check.converged:
        out.append(f"numerics: half the time step changes the advance by "
                   f"{run.numerics_check.change_pct:+.1f} % (more than {CONVERGED_PCT:g} %)")
    return out


# -- files ----------------------------------------------------------------------------------

def trajectory_table(run: Locomotion) -> Any:
    """trajectory.csv's table (pandas): time, commanded displacements and spool positions
    (mm), tendon tensions (N), the centre of mass along the axis (mm), the base's roll
    (deg), the tip (mm, world)."""
    import pandas as pd

    cols: dict[str, Array] = {"time_s": run.time_s}
    for i, t in enumerate(run.tendons):
        cols[f"{t}_mm"] = run.commanded_mm[:, i]
    for i, t in enumerate(run.tendons):
        cols[f"{t}_tension_n"] = run.tension_n[:, i]
    for i, t in enumerate(run.tendons):
        cols[f"{t}_spool_mm"] = run.spool_mm[:, i]
    cols["axial_mm"] = run.axial_mm
    cols["roll_deg"] = run.roll_deg
    for i, axis in enumerate("xyz"):
        cols[f"tip_{axis}_mm"] = run.tip_mm[:, i]
    return pd.DataFrame(cols)


def write_run(run: Locomotion, folder: Any) -> None:
    """trajectory.csv, scene.xml and locomotion.json into ``folder`` (staged by the
    caller: all of them appear together or none)."""
    folder = Path(folder)
    table = trajectory_table(run) + 0.0  # no "-0" in the file
    table.to_csv(folder / "trajectory.csv", index=False, float_format="%.6g")
    (folder / "scene.xml").write_text(run.scene_xml)
    (folder / "locomotion.json").write_text(json.dumps(run.to_json(), indent=2) + "\n")
