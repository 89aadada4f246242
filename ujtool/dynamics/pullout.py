"""The grip test a lab can run in five minutes (`ujtool locomote --pull-out`): the robot
curled in the gait's pose inside the tube, not rolling, dragged slowly out along the axis
by a spring scale hooked to its base.

The servos pull the gait's pose at a fixed phase (``PHASE``: the helix every phase of the
gait forms, turned) over ``CURL_S`` while a hand holds the base; it is let go
``SETTLE_S`` later, and a spring of ``SCALE_N_PER_MM`` hooked to the base is drawn toward
the tube's entrance at ``PULL_MM_S``. The spring's force while the robot slides (mean over
its slide from ``WINDOW_MM[0]`` to ``WINDOW_MM[1]``) is ``pull_out_force_n``: what the
spring scale reads on the real robot in the real tube. Sliding, every contact carries
friction times its normal force along the axis, so the force is the wall friction times
the wall's normal force (the tests check both proportions); measured on the real robot,
it calibrates the wall friction (``fit_wall_friction``) before a climb is trusted.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..actuate.plan import Plan, actuators_of, speed_limit_mm_s
from ..actuate.profile import follow
from ..errors import ArgumentError, InfeasibleError
from .gait import RATE_HZ, check_amplitude
from .live import Live
from .mjcf import MM, Numerics
from .robot import PhysicalRobot
from .rolling import helix_of, spin_sense
from .scene import placement_for, wall_of
from .stepping import Periods, caught_warnings
from .tube import MAX_WALL_FRICTION, Tube

Array = NDArray[np.float64]

#: The gait's phase (rad) whose pose is held.
PHASE = 0.8
#: The pose is pulled in over this time (s, a raised cosine), then held this long before
#: the hand lets go and the scale starts to pull.
CURL_S = 1.0
SETTLE_S = 0.5
#: The scale's spring (N/mm) and how fast its far end is drawn out (mm/s).
SCALE_N_PER_MM = 2.0
PULL_MM_S = 5.0
#: The force is averaged while the base slides from the first to the second distance (mm).
WINDOW_MM = (2.0, 8.0)
#: The scale is drawn for at most this long (s): a robot that has not slid by then holds
#: more than the spring reached.
MAX_PULL_S = 20.0
#: ``fit_wall_friction`` stops within this share of the measured force.
FIT_TOLERANCE = 0.02


@dataclass(frozen=True)
class PullOut:
    """One pull-out test: the scale's force while the robot slides, its peak (the force
    that broke it loose), the wall's normal force meanwhile, and the series behind them."""

    robot: str
    tube: Tube
    amplitude_mm: float
    force_n: float             # mean while it slides (nan: it never slid)
    peak_n: float
    normal_force_n: float      # the wall's, mean over the same window
    slid_mm: float
    time_s: Array = field(repr=False)
    pull_n: Array = field(repr=False)
    slide_mm: Array = field(repr=False)
    timestep: float = 5e-4

    @property
    def slid(self) -> bool:
        return math.isfinite(self.force_n)

    @property
    def friction_share(self) -> float:
        """The force over friction x normal force: 1 when every contact slides."""
        denominator = self.tube.friction * self.normal_force_n
        return self.force_n / denominator if denominator > 0 else math.nan

    def to_json(self) -> dict[str, Any]:
        def r(v: float, n: int = 4) -> float | None:
            return round(float(v), n) if math.isfinite(v) else None

        return {"robot": self.robot, "test": "pull-out", "tube": self.tube.to_json(),
                "amplitude_mm": self.amplitude_mm, "pull_out_force_n": r(self.force_n),
                "pull_out_peak_n": r(self.peak_n), "wall_normal_force_n": r(self.normal_force_n),
                "friction_share": r(self.friction_share, 3), "slid_mm": r(self.slid_mm, 3),
                "scale_n_per_mm": SCALE_N_PER_MM, "pull_speed_mm_s": PULL_MM_S,
                "timestep_s": self.timestep}


def pull_out(phys: PhysicalRobot, tube: Tube, amplitude_mm: float, *,
             numerics: Numerics | None = None,
             progress: Callable[[float, float], None] | None = None) -> PullOut:
    """Curl the robot in ``tube`` at ``amplitude_mm`` and drag it out with the scale."""
    numerics = numerics or Numerics()
    robot = phys.robot
    check_amplitude(robot, amplitude_mm)
    tube.check_fits(robot.outer_diameter)
    act = actuators_of(robot)
    names = tuple(s.tendon for s in act.servos[:3])
    hand, _ = helix_of(robot, amplitude_mm, names)
    pointing = -hand * spin_sense(robot, names)
    wall = wall_of(phys, tube, 2.0)
    placement = placement_for(phys, wall, pointing, None, 1)
    plan = _pose_plan(amplitude_mm, names)
    limits = np.array([speed_limit_mm_s(s, act.profile_velocity) for s in act.servos[:3]])
    spools = follow(plan.time, plan.displacement, limits, numerics.timestep)
    xml = phys.mjcf(placement, numerics=numerics)
    start = CURL_S + SETTLE_S
    pull = -tube.axis  # toward the entrance, behind the gait's forward sense
    state = {"x0": 0.0, "t": 0.0, "force": 0.0}
    live_ref: list[Live] = []

    def spring(step: int) -> None:
        live = live_ref[0]
        t = step * numerics.timestep
        if t < start:
            return
        stretch = PULL_MM_S * (t - start) - (float(live.com_m @ pull) - state["x0"]) / MM
        force = SCALE_N_PER_MM * max(0.0, float(stretch))
        live.data.xfrc_applied[live.base, :3] = force * pull
        state["force"] = force

    live = Live(phys, wall, xml, names, 0.0, before=spring)
    live_ref.append(live)
    per = live.per
    total = int(round((start + MAX_PULL_S) * RATE_HZ)) + 1
    controls = live.controls(spools.spool_mm)  # then the pose, held
    controls = np.vstack([controls, np.repeat(controls[-1:], max(0, (total - 1) * per + 1
                                                                - len(controls)), axis=0)])
    periods = Periods.empty(total, 3)
    times, forces, slides = [], [], []
    with caught_warnings():
        for j in range(1, total):
            why = live.period(controls[(j - 1) * per + 1: j * per + 1], periods, j)
            if why is not None:
                raise InfeasibleError(f"{robot.name}: the pull-out simulation blew up ({why}) "
                                      f"at t = {j / RATE_HZ:.3g} s; see docs/locomote.md, "
                                      "Numerics")
            t = j / RATE_HZ
            if live.held and t >= start - 1e-9:
                live.release()
                state["x0"] = float(live.com_m @ pull)
            slid = (float(live.com_m @ pull) - state["x0"]) / MM if t >= start else 0.0
            times.append(t)
            forces.append(state["force"])
            slides.append(slid)
            if progress is not None and j % 25 == 0:
                progress(t, start + MAX_PULL_S)
            if slid >= WINDOW_MM[1]:
                break
    time_s, pull_n, slide_mm = np.array(times), np.array(forces), np.array(slides)
    normal = periods.normal_sum[1:len(times) + 1] / np.maximum(
        periods.steps[1:len(times) + 1], 1)
    window = (slide_mm >= WINDOW_MM[0]) & (slide_mm <= WINDOW_MM[1])
    if window.sum() >= 3:
        force, fn = float(pull_n[window].mean()), float(normal[window].mean())
    else:
        force, fn = math.nan, float(normal[-25:].mean()) if len(normal) else math.nan
    return PullOut(robot.name, tube, amplitude_mm, force, float(pull_n.max(initial=0.0)), fn,
                   float(slide_mm[-1]) if len(slide_mm) else 0.0, time_s, pull_n, slide_mm,
                   numerics.timestep)


def _pose_plan(amplitude_mm: float, names: tuple[str, ...]) -> Plan:
    """The gait's pose at ``PHASE``, pulled in over ``CURL_S`` and held to the release."""
    t = np.arange(int(round((CURL_S + SETTLE_S) * RATE_HZ)) + 1) / RATE_HZ
    w = 0.5 * (1 - np.cos(np.pi * np.clip(t / CURL_S, 0.0, 1.0)))
    phase = PHASE - 2 * np.pi * np.arange(3) / 3
    return Plan(t, amplitude_mm * w[:, None] * np.cos(phase)[None, :], names,
                "pull-out pose", RATE_HZ)


@dataclass(frozen=True)
class FrictionFit:
    """The wall friction whose pull-out force is the measured one, and the runs tried."""

    measured_n: float
    wall_friction: float
    run: PullOut
    tried: list[tuple[float, float]]  # (friction, force)

    def to_json(self) -> dict[str, Any]:
        return {"measured_n": self.measured_n, "wall_friction": round(self.wall_friction, 4),
                "simulated_n": round(self.run.force_n, 4),
                "tried": [[round(m, 4), round(f, 4)] for m, f in self.tried]}


def fit_wall_friction(phys: PhysicalRobot, tube: Tube, amplitude_mm: float,
                      measured_n: float, *, numerics: Numerics | None = None,
                      say: Callable[[str], None] | None = None) -> FrictionFit:
    """The wall friction that reproduces a measured pull-out force (N), within
    ``FIT_TOLERANCE``: the force is proportional to the friction, so a proportional guess
    and at most four secant steps."""
    if not math.isfinite(measured_n) or not measured_n > 0:
        raise ArgumentError("pull_out_measured", f"must be a force > 0 N, got {measured_n:g}")
    tried: list[tuple[float, float]] = []

    def force(mu: float) -> PullOut:
        run = pull_out(phys, replace(tube, wall_friction=mu), amplitude_mm, numerics=numerics)
        f = run.force_n if run.slid else run.peak_n
        tried.append((mu, f))
        if say is not None:
            say(f"wall friction {mu:.4g}: {f:.4g} N")
        return run

    mu = tube.friction if tube.friction > 0 else 0.8
    run = force(mu)
    for _ in range(5):
        f = tried[-1][1]
        if abs(f - measured_n) <= FIT_TOLERANCE * measured_n:
            break
        if len(tried) >= 2 and tried[-1][1] != tried[-2][1]:
            (m0, f0), (m1, f1) = tried[-2], tried[-1]
            mu = m1 + (measured_n - f1) * (m1 - m0) / (f1 - f0)
        else:
            mu = mu * measured_n / f if f > 0 else mu * 2
        if not 0 < mu <= MAX_WALL_FRICTION:
            raise InfeasibleError(f"no wall friction within 0..{MAX_WALL_FRICTION:g} gives a "
                                  f"pull-out force of {measured_n:g} N for this robot and pull "
                                  f"(friction {tried[-1][0]:.3g} gives {tried[-1][1]:.3g} N)")
        run = force(mu)
    return FrictionFit(measured_n, tried[-1][0], run, tried)
