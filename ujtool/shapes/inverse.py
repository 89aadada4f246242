"""The displacements that put the tip at a target (``inverse``, ``InverseSolver``): thin
objects over the array kernels of ``ujtool.model.inverse``.

>>> import ujtool
>>> robot = ujtool.load("designs/ujtdcr-170.yaml")
>>> sol = ujtool.inverse(robot, [20.0, 5.0, 165.0])
>>> sol.displacements, sol.tip_error_mm, sol.reachable
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentError, InputError
from ..io.description import Robot
from ..model.chain import Equilibrium
from ..model.commands import FREE, MAX_DISPLACEMENT_MM
from ..model.estimate import solve
from ..model.inverse import (
    sample_shapes,
    solve_target,
    tension_scale_for_stop,
)
from ..model.solve import equilibrium_from
from .forward import Shape

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

#: A target counts as reached when the model's tip is this close to it (mm).
TOLERANCE_MM = 0.01
#: Shapes sampled once per solver to start far targets from (``InverseSolver._seed``).
SEEDS = 150       # per driven tendon
MAX_SEEDS = 600
RESTARTS = 4      # nearest seeds tried, one after the other, for a target far from here
UNLIMITED = np.inf
CONTINUATION = 8   # steps of the walk to a target no start reaches directly
KERNEL_SHARE = 1e-2  # the iteration stops at this share of the tolerance
#: Why an unreachable target is out of reach, in the order they are named.
BINDINGS = ("max_displacement", "joint_stop", "tension", "workspace")


@dataclass(frozen=True)
class TipSolution:
    """The displacements found for one target, and the model's shape at them.

    ``displacements`` {tendon: mm} of the driven tendons (servo tendons, or all); ``shape``
    the estimate at those displacements; ``tip_error_mm`` its tip's distance to the
    target; ``reachable`` whether that is within the solver's tolerance; ``binding`` for
    an unreachable target, what stops it (``BINDINGS``): a tendon at its displacement limit,
    joints on their stops, a tendon that would have to push, or none of these (the target
    is off the shapes the tendons make).
    """

    target_mm: Array
    displacements: dict[str, float]
    shape: Shape
    reachable: bool
    binding: str | None
    iterations: int
    sample: int | None = None
    gamma: Array = field(default_factory=lambda: np.ones(0), repr=False)

    @property
    def tip_mm(self) -> Array:
        return self.shape.tip_mm

    @property
    def tip_error_mm(self) -> float:
        return float(np.linalg.norm(self.shape.tip_mm - self.target_mm))

    def to_json(self) -> dict[str, Any]:
        return {
            "sample": self.sample,
            "target_mm": [round(float(v), 6) for v in self.target_mm],
            "tip_mm": [round(float(v), 6) for v in self.tip_mm],
            "tip_error_mm": round(self.tip_error_mm, 6),
            "displacements_mm": {k: round(v, 6) for k, v in self.displacements.items()},
            "tensions": {k: round(v, 6) for k, v in self.shape.tensions.items()},
            "tension_n": (None if self.shape.tension_n is None else
                          {k: round(v, 6) for k, v in self.shape.tension_n.items()}),
            "slack": self.shape.slack,
            "reachable": self.reachable,
            "binding": self.binding,
            "joint_angles_deg": [round(float(v), 6) for v in self.shape.joint_angles_deg],
            "max_joint_angle_deg": round(float(np.abs(self.shape.joint_angles_deg).max()), 4),
        }


class InverseSolver:
    """Finds displacements for tip targets, warm-starting from the previous solution.

    Parameters
    ----------
    robot : a validated description (``ujtool.load``).
    tendons : the tendons to drive; default those with a servo (``actuators.servos``), or
        every tendon when there are none. The others stay loose.
    tolerance_mm : a target is reachable when the model's tip comes this close to it.
    """

    def __init__(self, robot: Robot, *, tendons: Iterable[str] | None = None,
                 tolerance_mm: float = TOLERANCE_MM) -> None:
        self.robot = robot
        self.tendons = None if tendons is None else tuple(tendons)
        self.tolerance_mm = tolerance_mm

    # -- set-up (on first use: no work in __init__) -------------------------------------------
    def prepare(self) -> None:
        """Set up the chain, the driven tendons and their limits (once; every solve calls
        it)."""
        if getattr(self, "chain_", None) is not None:
            return
        robot = self.robot
        if not 0 < self.tolerance_mm <= robot.length_mm:
            raise ArgumentError("tolerance", f"must be a positive distance in mm, at most the "
                                f"robot's length ({robot.length_mm:g} mm), got "
                                f"{self.tolerance_mm:g}")
        self.chain_, self.commands_ = robot.model_and_commands()
        self.names_ = tuple(robot.tendon_names)
        servos = {s.tendon: s for s in (robot.actuators.servos if robot.actuators else [])}
        if self.tendons is not None:
            unknown = [k for k in self.tendons if k not in self.names_]
            if unknown:
                raise ArgumentError("tendons", f"unknown tendon; tendons: "
                                    f"{', '.join(self.names_)}", unknown[0])
            driven = set(self.tendons)
        else:
            driven = set(servos) or set(self.names_)
        self.driven_ = np.array([k in driven for k in self.names_])
        self.limit_ = np.array([servos[k].max_displacement if k in servos
                                else MAX_DISPLACEMENT_MM for k in self.names_])
        self._scales: dict[Any, Any] = {}  # tension scales and limits per friction
        self.reset()

    def _seeds_near(self, target: Array, count: int, nearer_than: float = np.inf
                    ) -> list[tuple[Array, Array, float]]:
        """The sampled shapes (``SEEDS`` per driven tendon, made once) whose tips are
        nearest ``target``, nearest first: (tensions, joint angles, distance); none unless
        the nearest is closer than ``nearer_than`` (mm). A far target is started from
        there, not from the straight robot: the tip is far from linear in the tensions once
        joints reach their stops."""
        if getattr(self, "_seeds", None) is None:
            # frictionless shapes: near enough to start from, and several times faster
            size = min(SEEDS * max(int(self.driven_.sum()), 1), MAX_SEEDS)
            self._seeds = sample_shapes(self.chain_.replace(friction=0.0), self.driven_,
                                        size, np.random.default_rng(0))
        t, q, tips = self._seeds
        gap = tips - target
        dist2 = np.einsum("ij,ij->i", gap, gap)
        if not dist2.min() < nearer_than * nearer_than:
            return []
        dist = np.sqrt(dist2)
        # the nearest of each set of taut tendons among the nearest few: shapes with the
        # same tip but other tendons pulled lie in other basins of the search
        picked, seen = [], set()
        for k in np.argsort(dist)[:8 * count]:
            pattern = tuple(t[k] > 0)
            if pattern in seen:
                continue
            seen.add(pattern)
            picked.append((t[k], q[k], float(dist[k])))
            if len(picked) == count:
                break
        return picked

    def reset(self) -> None:
        """Forget the previous solution: the next target starts from the straight robot."""
        m, n2 = len(self.robot.tendons), 2 * self.robot.n_joints
        self._t, self._q = np.zeros(m), np.zeros(n2)
        self._d = np.zeros(m)
        self._gamma = np.ones(m)
        self._last = None

    @property
    def driven(self) -> tuple[str, ...]:
        self.prepare()
        return tuple(k for k, on in zip(self.names_, self.driven_, strict=True) if on)

    def start_from(self, displacements: Mapping[str, float] | None) -> None:
        """Take the present displacements (mm; unnamed tendons at 0) as the point the next
        motion starts from: friction then acts against the motion from there."""
        self.prepare()
        self.reset()
        if not displacements:
            return
        unknown = [k for k in displacements if k not in self.names_]
        if unknown:
            raise ArgumentError("from", f"unknown tendon; tendons: {', '.join(self.names_)}",
                                unknown[0])
        self._d = np.array([float(displacements.get(k, 0.0)) for k in self.names_])
        if not np.isfinite(self._d).all() or np.abs(self._d).max() > MAX_DISPLACEMENT_MM:
            raise ArgumentError("from", f"displacements must be finite mm within "
                                f"+-{MAX_DISPLACEMENT_MM:g}")
        # the shape the robot has there, for the warm start
        chain_d = self.commands_.single(np.where(self.driven_, self._d, FREE), self._gamma)
        eq = solve(self.chain_, chain_d, self._gamma)
        self._q, self._t = eq.joint_angles.copy(), eq.tension_scale.copy()

    # -- solving ------------------------------------------------------------------------------
    def solve(self, tip: ArrayLike, *, sample: int | None = None) -> TipSolution:
        """Displacements that put the tip at ``tip`` (mm, base frame), from the previous
        solution (or the straight robot, or ``start_from``)."""
        self.prepare()
        target = _target(tip)
        chain = self.chain_
        gamma = self._gamma.copy()
        last = self._last
        tip_now = chain.tip(self._q) if last is None else last.tip
        here = float(np.linalg.norm(tip_now - target))
        starts = [(self._t, self._q, here)]
        # from sampled shapes when one is much nearer the target than where we are
        starts = self._seeds_near(target, RESTARTS, nearer_than=0.5 * here) or starts
        # Friction acts against each tendon's motion, which the solution decides. First
        # with the friction of the last motion; should the solution move a taut tendon the
        # other way, again with the friction of that motion, the tendons then kept from
        # turning back (a displacement bound at where they are): consistent by
        # construction wherever the target allows it.
        # If none is, the best is kept with the friction of its own motion (the estimate
        # there then says how far from the target it really is).
        best: tuple[Any, Array, bool, Array] | None = None
        bounds = None
        for _ in range(3):
            state = self._solve_from(target, gamma, starts, bounds)
            command = self.command_for(state.displacement, gamma)
            moved = command - self._d
            new = np.where(moved > 1e-9, 1.0, np.where(moved < -1e-9, -1.0, gamma))
            taut = state.t > 0
            consistent = chain.friction == 0 or bool(np.array_equal(new[taut], gamma[taut]))
            # (a slack tendon's friction: either)
            pick = (state, gamma, consistent, np.where(taut, gamma, new) if consistent else new)
            if best is None or _better(pick, best, self.tolerance_mm):
                best = pick
            if consistent:
                break
            gamma = new
            here_now = self.commands_.single(self._d, gamma)  # where each tendon is now
            bounds = (np.where(gamma > 0, here_now, -np.inf), np.where(gamma < 0, here_now,
                                                                       np.inf))
            starts = [(state.t, state.q, state.error_mm), *self._seeds_near(target, RESTARTS)]
        assert best is not None
        state, solved, consistent, gamma = best
        command = self.command_for(state.displacement, solved)
        # a tendon held at its servo's limit is commanded exactly there (the iteration holds
        # it within a fraction of a micrometre): never a command beyond the range
        command = np.where(self.driven_, np.clip(command, -self.limit_, self.limit_), command)
        # the shape at the displacements found: the iteration's own equilibrium when it
        # converged and the commands reach it (a tendon at zero tension is commanded to be
        # just taut, a switch where a fresh Newton start may find a co-contracted twin);
        # else the estimate, from there
        chain_d = np.where(self.driven_, self.commands_.single(command, gamma), FREE)
        taut = self.driven_ & (state.t > 0)
        if consistent and state.converged and float(np.abs(
                chain_d[taut] - state.displacement[taut]).max(initial=0.0)) <= 1e-7:
            eq = equilibrium_from(chain, state.q, state.t, chain_d, gamma, state.iterations,
                                  state.last.st, state.last.backbone)
        else:
            eq = solve(chain, chain_d, gamma, q0=state.q, t0=state.t)
            if not eq.converged:
                eq = solve(chain, chain_d, gamma)
        shape = Shape(eq, self.names_, sample, self.robot.joint_stiffness_nmm)
        error = float(np.linalg.norm(shape.tip_mm - target))
        reachable = error <= self.tolerance_mm and eq.feasible
        binding = None if reachable else self._binding(state, eq)
        self._t, self._q, self._d, self._gamma = state.t, eq.joint_angles.copy(), command, gamma
        self._last = state
        displacements = {k: float(v) for k, v, on in zip(self.names_, command, self.driven_,
                                                          strict=True) if on}
        return TipSolution(target, displacements, shape, reachable, binding, state.iterations,
                           sample, gamma)

    def _solve_from(self, target: Array, gamma: Array,
                    starts: list[tuple[Array, Array, float]],
                    bounds: tuple[Array, Array] | None = None) -> Any:
        """The kernel from each start in turn until one gets within a tenth of the
        tolerance: the tip first, free of the servos' range (a way to a target within the
        range may cross its edge), then, if the solution leaves the range, within it."""
        state = None
        last = self._last
        for t0, q0, _ in starts:
            warm = last if (last is not None and t0 is last.t
                            and np.array_equal(gamma, self._gamma)) else None
            trial = self._kernel(target, gamma, t0, q0, bounds, warm)
            if state is None or trial.error_mm < state.error_mm:
                state = trial
            if state.error_mm < 0.1 * self.tolerance_mm:
                return state
        # Still off: from the straight robot (a start no sampled shape biases), then walk
        # to the target from the first (nearest) start's tip in CONTINUATION steps, each
        # from the last. Joints on their stops make the tip piecewise smooth in the
        # tensions; a short step stays within reach of the next piece.
        assert state is not None
        m, n2 = len(self.names_), 2 * self.chain_.n_joints
        straight = self._kernel(target, gamma, np.zeros(m), np.zeros(n2), bounds)
        if straight.error_mm < state.error_mm:
            state = straight
            if state.error_mm < 0.1 * self.tolerance_mm:
                return state
        t, q = starts[0][0], starts[0][1]
        origin = self.chain_.tip(q)
        walked = None
        for k in range(1, CONTINUATION + 1):
            walked = self._kernel(origin + (target - origin) * k / CONTINUATION, gamma, t, q,
                                  bounds)
            t, q = walked.t, walked.q
        if walked is not None and walked.error_mm < state.error_mm:
            state = walked
        return state

    def _kernel(self, target: Array, gamma: Array, t0: Array, q0: Array,
                bounds: tuple[Array, Array] | None = None, warm: Any = None) -> Any:
        """``solve_target`` free of the servos' range first (a way to a target within the
        range may cross its edge), then within it (and ``bounds``, chain-side displacements
        (lo, hi), if given) if the solution leaves it."""
        lo, hi = self.chain_limits(gamma)
        if bounds is not None:
            lo, hi = np.maximum(lo, bounds[0]), np.minimum(hi, bounds[1])
        tol = KERNEL_SHARE * self.tolerance_mm
        free = np.full(len(self.names_), UNLIMITED)
        key = ("scale", gamma.tobytes())
        if key not in self._scales:
            self._scales[key] = tension_scale_for_stop(self.chain_, gamma)
        scale = self._scales[key]
        trial = solve_target(self.chain_, target, gamma, t0, q0, self.driven_, free, -free,
                             tol, warm, scale)
        if np.any(self.driven_ & ((trial.displacement > hi + 1e-9)
                                  | (trial.displacement < lo - 1e-9))):
            trial = solve_target(self.chain_, target, gamma, trial.t, trial.q,
                                 self.driven_, hi, lo, tol, scale=scale)
        return trial

    def solve_path(self, targets: ArrayLike, *, samples: ArrayLike | None = None,
                   progress: Callable[[], None] | None = None) -> list[TipSolution]:
        """Targets (N, 3) in order, each from the previous solution."""
        table = np.asarray(targets, dtype=float)
        if table.ndim != 2 or table.shape[1] != 3:
            raise InputError(f"targets: expected rows of x, y, z (mm), got shape {table.shape}")
        ids = np.arange(len(table)) if samples is None else np.asarray(samples)
        out = []
        for k in range(len(table)):
            out.append(self.solve(table[k], sample=int(ids[k])))
            if progress is not None:
                progress()
        return out

    # -- pieces -------------------------------------------------------------------------------
    def command_for(self, reached: Array, gamma: Array) -> Array:
        """Commanded displacement whose part reaching the robot is ``reached``: the inverse
        of the actuator-side effects (``CommandEffects.single``: dead band, pretension,
        backlash taken up in the direction of motion), which are a shift."""
        return reached - (self.commands_.single(np.zeros_like(reached), gamma))

    def chain_limits(self, gamma: Array) -> tuple[Array, Array]:
        """The servos' range, as the displacement reaching the robot (per friction)."""
        key = ("limits", gamma.tobytes())
        if key not in self._scales:
            single = self.commands_.single
            self._scales[key] = (single(-self.limit_, gamma), single(self.limit_, gamma))
        return self._scales[key]

    def _binding(self, state: Any, eq: Equilibrium) -> str:
        if state.at_limit.any():
            return "max_displacement"
        if eq.at_limit.any():
            return "joint_stop"
        if state.clamped.any():
            return "tension"
        return "workspace"


def inverse(robot: Robot, tip: ArrayLike, start: Mapping[str, float] | None = None, *,
            tendons: Iterable[str] | None = None,
            tolerance_mm: float = TOLERANCE_MM) -> TipSolution:
    """The displacements that put the tip at ``tip`` (mm, base frame), moving from ``start``
    (the present displacements; default all zero); see ``InverseSolver`` for paths."""
    solver = InverseSolver(robot, tendons=tendons, tolerance_mm=tolerance_mm)
    solver.start_from(start)
    return solver.solve(tip)


def _better(a: tuple[Any, ...], b: tuple[Any, ...], tol: float) -> bool:
    """Whether solution ``a`` (state, friction directions, consistent, ...) beats ``b``: on
    the target with friction consistent with the motion first, then the smaller tip
    error."""
    def rank(x: tuple[Any, ...]) -> tuple[bool, float]:
        return (not (x[2] and x[0].error_mm <= tol), x[0].error_mm)
    return rank(a) < rank(b)


def _target(tip: ArrayLike) -> Array:
    try:
        target = np.asarray(tip, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ArgumentError("tip", "expected three numbers x, y, z (mm)") from None
    if target.shape != (3,) or not np.isfinite(target).all():
        raise ArgumentError("tip", "expected three finite numbers x, y, z (mm)")
    return target
