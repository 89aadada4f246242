"""Shapes from tendon displacements for a described robot: ``Estimator`` (warm-started
sequences), ``estimate`` (one shape) and the ``Shape`` they return, over the model's
``solve``.

>>> import ujtool
>>> robot = ujtool.load("designs/ujtdcr-170.yaml")
>>> shape = ujtool.estimate(robot, {"h1": 3.0, "h2": 3.0})
>>> shape.tip_mm, shape.tensions
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentError, InputError
from ..io.description import Robot
from ..model import Chain, Equilibrium, solve
from ..model.commands import FREE, MAX_DISPLACEMENT_MM, CommandEffects, motion_direction
from ..model.kinematics import arc_lengths, link_frames, world_way_points
from ..model.solve import SOLVERS, Solver

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Shape:
    """One estimated shape, with tendon names attached.

    ``joint_angles_deg`` [alpha_1, beta_1, ...]; ``tip_mm``; ``tensions`` relative to the
    largest (0 = slack); ``tension_scale`` tension / joint stiffness (rad/mm);
    ``feasible`` False when a commanded pull was beyond the joint limits (the shape is then
    the closest reachable one).
    """

    equilibrium: Equilibrium
    names: tuple[str, ...]
    sample: int | None = None
    stiffness_nmm: float | None = None  # the description's joint stiffness (N mm/rad)

    @property
    def tension_n(self) -> dict[str, float] | None:
        """Each tendon's tension at its base (N): the tension scale times the joint
        stiffness (``physics`` in the description); None for a bare chain."""
        if self.stiffness_nmm is None:
            return None
        return {n: float(v) * self.stiffness_nmm
                for n, v in zip(self.names, self.equilibrium.tension_scale, strict=True)}

    @property
    def joint_angles_deg(self) -> Array:
        return self.equilibrium.joint_angles_deg

    @property
    def tip_mm(self) -> Array:
        return self.equilibrium.tip

    @property
    def backbone_mm(self) -> Array:
        """Backbone vertices (n+1, 3): base origin, joints 2..n, tip."""
        return self.equilibrium.backbone

    @property
    def tendon_paths_mm(self) -> Array:
        """Every tendon's path through its way points at this shape (m, 2n+1, 3), base
        frame; NaN past the link it ends at."""
        eq = self.equilibrium
        return world_way_points(eq.joint_angles, eq.chain.link_lengths, eq.chain.way_points)

    @property
    def link_poses(self) -> tuple[Array, Array]:
        """Each link's frame (n, 3, 3) and the joint origins (n+1, 3) at this shape."""
        return link_frames(self.equilibrium.joint_angles, self.equilibrium.chain.link_lengths)

    @property
    def link_lengths_mm(self) -> Array:
        return self.equilibrium.chain.link_lengths

    @property
    def arc_lengths_mm(self) -> Array:
        return arc_lengths(self.equilibrium.chain.link_lengths)

    @property
    def tensions(self) -> dict[str, float]:
        return dict(zip(self.names, map(float, self.equilibrium.relative_tension), strict=True))

    @property
    def slack(self) -> list[str]:
        return [n for n, s in zip(self.names, self.equilibrium.slack, strict=True) if s]

    @property
    def feasible(self) -> bool:
        return self.equilibrium.feasible

    @property
    def reached_mm(self) -> dict[str, float]:
        """Displacement each tendon's path takes up at this shape (mm)."""
        return dict(zip(self.names, map(float, self.equilibrium.reached), strict=True))

    def to_json(self) -> dict[str, Any]:
        """The SPEC section 6 sample object, plus documented extras."""
        eq = self.equilibrium
        return {
            "sample": self.sample,
            "joint_angles_deg": [round(float(v), 9) for v in self.joint_angles_deg],
            "tip_mm": [round(float(v), 9) for v in self.tip_mm],
            "tensions": {k: round(v, 9) for k, v in self.tensions.items()},
            "slack": self.slack,
            "tension_scale": {n: float(v) for n, v in zip(self.names, eq.tension_scale,
                                                           strict=True)},
            "tension_n": (None if self.tension_n is None else
                          {k: round(v, 6) for k, v in self.tension_n.items()}),
            "feasible": self.feasible,
            "converged": eq.converged,
            "solver": eq.solver,
        }


class Estimator:
    """Estimates shapes for one robot, warm-starting from the previous estimate.

    Parameters
    ----------
    robot : a validated description (``load``) or a ready ``Chain``.
    solver : ``"fast"`` (Newton, default) or ``"paper"`` (SLSQP as published).
    """

    def __init__(self, robot: Robot | Chain, *, solver: Solver = "fast",
                 names: Iterable[str] | None = None) -> None:
        if solver not in SOLVERS:
            raise ArgumentError("solver", f"expected 'fast' or 'paper', got {solver!r}")
        self.stiffness_nmm: float | None = None
        if isinstance(robot, Robot):
            self.chain, self.commands = robot.model_and_commands()
            self.stiffness_nmm = robot.joint_stiffness_nmm
        else:
            self.chain = robot
            self.commands = CommandEffects.none(robot.n_tendons)
        self.names = tuple(names) if names is not None else self.chain.tendon_names
        self.solver: Solver = solver
        self._last: Equilibrium | None = None
        self._sequence = False

    def displacement_vector(self, displacements: Mapping[str, float] | ArrayLike) -> Array:
        """Commanded displacements (m,) from a name -> mm mapping; unnamed tendons are free."""
        if isinstance(displacements, Mapping):
            unknown = [k for k in displacements if k not in self.names]
            if unknown:
                raise ArgumentError("displacements", "unknown tendon; tendons: "
                                    f"{', '.join(self.names)}", unknown[0])
            vec = np.array([float(displacements.get(k, FREE)) for k in self.names])
        else:
            vec = np.asarray(displacements, dtype=float).reshape(-1)
            if vec.shape != (len(self.names),):
                raise InputError(f"expected {len(self.names)} displacements, got {vec.size}")
        for name, value in zip(self.names, vec, strict=True):
            if not (value == FREE or abs(value) <= MAX_DISPLACEMENT_MM):
                raise InputError(f"tendon {name}: displacement {value:g} mm; expected a finite "
                                 f"value within +-{MAX_DISPLACEMENT_MM:g} mm (or loose)")
        return vec

    def gamma_vector(self, releasing: Iterable[str] = ()) -> Array:
        releasing = list(releasing)
        unknown = [k for k in releasing if k not in self.names]
        if unknown:
            raise ArgumentError("releasing", "unknown tendon; tendons: "
                                f"{', '.join(self.names)}", unknown[0])
        return np.array([-1.0 if k in releasing else 1.0 for k in self.names])

    def estimate(self, displacements: Mapping[str, float] | ArrayLike, *,
                 releasing: Iterable[str] = (), gamma: ArrayLike | None = None,
                 warm: bool = True, sample: int | None = None) -> Shape:
        """Shape for commanded displacements (mm, >= 0 pulls)."""
        d = self.displacement_vector(displacements)
        g = self.gamma_vector(releasing) if gamma is None else np.asarray(gamma, dtype=float)
        if not self._sequence:  # a sequence's commands are transformed as a whole
            d = self.commands.single(d, g)
        kwargs: dict[str, Any] = {}
        # Along a sequence, joints with friction stick where the shape before left them.
        history: dict[str, Any] = {}
        if self._sequence and self._last is not None and self.solver == "fast":
            history = {"history": self._last.joint_angles}
        if warm and self._last is not None and self.solver == "fast":
            kwargs = {"previous": self._last}
        elif warm and self._last is not None:
            kwargs = {"q0": self._last.joint_angles}
        eq = solve(self.chain, d, g, solver=self.solver, **kwargs, **history)
        if not eq.converged and kwargs:  # a poor warm start: retry cold
            eq = solve(self.chain, d, g, solver=self.solver, **history)
        self._last = eq
        return Shape(eq, self.names, sample, self.stiffness_nmm)

    def estimate_sequence(self, displacements: ArrayLike, samples: ArrayLike | None = None,
                          progress: Any = None) -> Iterator[Shape]:
        """Shapes along a sequence (N, m) of displacements: friction direction from the
        sequence (see ``motion_direction``), each warm-started from the previous one."""
        table = np.asarray(displacements, dtype=float)
        gammas = motion_direction(table)
        ids = np.arange(len(table)) if samples is None else np.asarray(samples)
        through = self.commands.sequence(table)
        self._last = None
        self._sequence = True
        try:
            for k in range(len(table)):
                shape = self.estimate(through[k], gamma=gammas[k], sample=int(ids[k]))
                if progress is not None:
                    progress()
                yield shape
        finally:
            self._sequence = False


def estimate(robot: Robot, displacements: Mapping[str, float], *,
             releasing: Iterable[str] = (), solver: Solver = "fast") -> Shape:
    """One shape from tendon displacements (mm); see ``Estimator`` for sequences."""
    return Estimator(robot, solver=solver).estimate(displacements, releasing=releasing)
