"""The tips the tendons can reach (``workspace``), sampled in tension space, and random
holdable displacement sets for round-trip checks (``reachable_displacements``)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError, check_seed
from ..io.description import Robot
from ..model.inverse import equilibrium_at_tensions, random_shapes, tension_scale_for_stop
from ..work import check_minutes, project, refuse_beyond
from .inverse import InverseSolver

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
#: Most shapes one workspace samples.
MAX_SAMPLES = 10_000_000
#: Shapes timed (after the straight robot) to project a workspace's time.
PROBE = 5


@dataclass(frozen=True)
class Workspace:
    """Tips the tendons reach (``ujtool workspace``).

    ``tips`` (N, 3) mm; ``displacements`` (N, k) mm of the driven ``tendons``; ``on_stop``
    (N,) a joint axis on its stop; ``rejected``: samples whose displacements fell outside
    the servos' range (not in ``tips``).
    """

    tips: Array
    displacements: Array
    on_stop: Mask
    tendons: tuple[str, ...]
    rejected: int
    length_mm: float

    @property
    def samples(self) -> int:
        return len(self.tips)

    @property
    def reach_mm(self) -> float:
        """Farthest tip from the base origin (mm)."""
        return float(np.linalg.norm(self.tips, axis=1).max(initial=0.0))

    @property
    def lateral_reach_mm(self) -> float:
        """Farthest tip from the straight robot's axis (mm)."""
        return float(np.hypot(self.tips[:, 0], self.tips[:, 1]).max(initial=0.0))

    @property
    def volume_mm3(self) -> float:
        """Volume of the convex hull of the reachable tips (mm^3); 0 when they span no
        volume. For a single segment the tips lie on a curved surface (two bending degrees
        of freedom), and this is the volume of the dome it spans."""
        if len(self.tips) < 5:
            return 0.0
        from scipy.spatial import ConvexHull, QhullError

        try:
            return float(ConvexHull(self.tips).volume)
        except (QhullError, ValueError):
            return 0.0

    @property
    def on_stop_fraction(self) -> float:
        return float(self.on_stop.mean()) if len(self.on_stop) else 0.0

    def to_json(self) -> dict[str, Any]:
        return {"samples": self.samples, "rejected": self.rejected,
                "reach_mm": round(self.reach_mm, 4),
                "lateral_reach_mm": round(self.lateral_reach_mm, 4),
                "volume_mm3": round(self.volume_mm3, 2),
                "volume_method": "convex hull",
                "on_stop_fraction": round(self.on_stop_fraction, 4)}


def workspace(robot: Robot, samples: int = 10_000, *, seed: int = 0,
              tendons: Iterable[str] | None = None, max_minutes: float = 30.0,
              progress: Callable[[int], None] | None = None) -> Workspace:
    """Sample the shapes the driven tendons can hold and their tips.

    Sampled in tension space: every displacement set the robot can hold is the image of a
    tension set, and a uniform sample of displacements is mostly combinations no shape
    meets (two antagonists pulled at once), whose estimate is only the closest feasible
    shape. Each sample pulls a random subset of the driven tendons (each with probability
    1/2, at least one; the first sample is the straight robot) with tensions uniform up to
    twice what brings the most-loaded joint to its stop alone, without friction's loss (a
    tendon pulled from rest). Samples whose displacements leave a servo's range are
    rejected; the rest are the workspace. ``progress(k)`` is called about a hundred times
    along the way. A sample whose first shapes project it beyond ``max_minutes`` is
    refused then (``ujtool.work.refuse_beyond``).
    """
    if not 1 <= samples <= MAX_SAMPLES:
        raise ArgumentError("samples", f"must be 1..{MAX_SAMPLES}, got {samples}")
    check_seed(seed)
    check_minutes(max_minutes)
    solver = InverseSolver(robot, tendons=tendons)
    solver.prepare()
    chain, driven = solver.chain_, solver.driven_
    gamma = np.ones(chain.n_tendons)
    lo, hi = solver.chain_limits(gamma)
    tips, disps, stops = [], [], []
    rejected = 0
    rng = np.random.default_rng(seed)
    every = max(1, samples // 100)
    began = time.perf_counter()
    for k, (_, q, tip, d, ok) in enumerate(random_shapes(chain, driven, samples, rng)):
        if k == 0:  # the straight robot: the others are timed from here
            began = time.perf_counter()
        elif k == PROBE:
            took = time.perf_counter() - began
            refuse_beyond(project(PROBE, took, samples), max_minutes,
                          f"sampling {samples} shapes of a {chain.n_joints}-joint robot "
                          f"({PROBE} took {took:.2g} s)")
        if not ok or np.any(driven & ((d > hi + 1e-9) | (d < lo - 1e-9))):
            rejected += 1
        else:
            tips.append(tip)
            disps.append(solver.command_for(d, gamma)[driven])
            stops.append(bool(np.any(np.abs(q) >= chain.bend_limit - 1e-6)))
        if progress is not None and (k + 1) % every == 0:
            progress(k + 1)
    names = tuple(np.asarray(solver.names_)[driven])
    return Workspace(np.array(tips).reshape(-1, 3), np.array(disps).reshape(-1, len(names)),
                     np.array(stops, dtype=bool), names, rejected, robot.length_mm)


def reachable_displacements(robot: Robot, count: int, *, seed: int = 0) -> Array:
    """Displacements (count, m) of random shapes the tendons hold within the servos' range,
    for round-trip checks: random tensions on a random half of the tendons (each up to what
    alone brings a joint to its stop), the equilibrium at them from the straight robot, and
    what each tendon then takes up (path plus stretch); a set leaving a servo's range, or
    whose equilibrium is not found, is drawn again."""
    chain = robot.to_model()
    rng = np.random.default_rng(seed)
    gamma = np.ones(chain.n_tendons)
    scale = tension_scale_for_stop(chain, gamma)
    servos = {s.tendon: s.max_displacement for s in (robot.actuators.servos
                                                     if robot.actuators else [])}
    limit = np.array([servos.get(k, np.inf) for k in robot.tendon_names])
    out: list[Array] = []
    while len(out) < count:
        t = (rng.random(chain.n_tendons) < 0.5) * rng.random(chain.n_tendons) * scale
        if not t.any():
            continue
        q, ok, _, st = equilibrium_at_tensions(chain, t, gamma, np.zeros(2 * chain.n_joints))
        d = st.displacement + chain.tendon_stretch * t
        if ok and np.all(np.abs(d) <= limit):
            out.append(d)
    return np.array(out).reshape(-1, chain.n_tendons)
