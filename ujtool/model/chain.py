"""The model's two data types: a ``Chain`` (the robot as plain arrays) and an
``Equilibrium`` (one shape estimate of it), shared by the solvers and the inverse.

Tension scale. ``tension_scale[i]`` is tendon i's tension at its base way point divided by
the joint stiffness (N / (N mm / rad) = rad/mm): the joint angle it produces per mm of lever
arm. ``model.stretch`` (mm^2) multiplies it to give the tendon's elongation in mm; a
per-tendon addition (``Chain.extra_stretch``, the ``segment_stretch`` effect) lets distal
tendons stretch more than proximal ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import get_lapack_funcs

from . import kinematics
from .tendons import TendonSet, TendonState, tendon_state

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)
Factors = tuple[Array, Array]  # LU factorization (lu, pivots) from LAPACK getrf/gesv

# The fast solver's systems are small (2n + m unknowns): LAPACK directly, without
# np.linalg.solve's per-call checks and error-state handling.
gesv, getrs = get_lapack_funcs(("gesv", "getrs"), (np.zeros(1),))


@dataclass(frozen=True, eq=False)
class Chain:
    """A universal-joint chain with its tendons, as plain arrays (radians, mm).

    ``joint_stiffness`` (n,) is relative (1 = uniform, the paper's assumption);
    ``link_weight`` and ``tip_force`` are external loads in the base frame divided by the
    joint stiffness (the paper neglects them; the discrepancy library adds them);
    ``rest_angles`` are the joint angles the unloaded robot rests at (the paper's, and
    the default, straight: zero), so that each joint balances ``q = rest + C load``;
    ``joint_friction`` is each joint's Coulomb friction torque over its stiffness (rad, the
    angle a joint lags its load by; relative stiffness scales it like the load): along a
    sequence a joint sticks where it was until its load moves further than that.
    """

    link_lengths: Array
    way_points: Array
    end_links: Array
    bend_limit: float
    friction: float = 0.0
    stretch: float = 0.0
    tendon_names: tuple[str, ...] = ()
    joint_stiffness: Array | None = None
    link_weight: Array | None = None   # (3,) weight of each link / joint stiffness, rad/mm
    tip_force: Array | None = None     # (3,) tip load / joint stiffness, rad/mm
    extra_stretch: Array | None = None  # (m,) mm^2 added to ``stretch`` per tendon
    marker: Array | None = None        # (3,) tracked marker, mm in the last link's frame
    rest_angles: Array | None = None   # (2n,) joint angles with no load (a set backbone), rad
    joint_friction: float = 0.0        # Coulomb friction torque / joint stiffness, rad

    @cached_property
    def tendon_stretch(self) -> Array:
        """Each tendon's compliance (m,), mm^2: ``stretch`` plus its extra, never below 0."""
        c = np.full(self.n_tendons, float(self.stretch))
        if self.extra_stretch is not None:
            c = np.maximum(c + np.asarray(self.extra_stretch, dtype=float), 0.0)
        return c

    @property
    def loaded(self) -> bool:
        return self.link_weight is not None or self.tip_force is not None

    @cached_property
    def tendons(self) -> TendonSet:
        return TendonSet.from_way_points(self.way_points, self.link_lengths)

    @property
    def n_joints(self) -> int:
        return len(self.link_lengths)

    @property
    def n_tendons(self) -> int:
        return int(self.way_points.shape[0])

    @cached_property
    def compliance(self) -> Array:
        """Per joint axis (2n,): 1 / relative stiffness."""
        if self.joint_stiffness is None:
            return np.ones(2 * self.n_joints)
        return np.repeat(1.0 / np.asarray(self.joint_stiffness, dtype=float), 2)

    @cached_property
    def scales(self) -> tuple[Array, Array, Array]:
        """Per tendon: sigma (mm^2, displacement per unit tension scale at q = 0), lever
        scale rho (mm) and the largest tension scale t_max considered before a pull is
        declared unreachable."""
        st = tendon_state(self.tendons, np.zeros(2 * self.n_joints), 0.0,
                          np.ones(self.n_tendons), jacobian=False)
        sigma = np.maximum((st.grad ** 2).sum(axis=1), 1e-9)
        counts = np.maximum(self.tendons.cross.sum(axis=1), 1.0)
        rho = np.sqrt(sigma / counts)
        t_max = 1e3 * self.bend_limit / rho
        return sigma, rho, t_max

    @cached_property
    def residual_weights(self) -> Array:
        """Residual weights of the fast system: rad for joints, mm / lever scale for tendons."""
        return np.concatenate([np.ones(2 * self.n_joints), 1.0 / self.scales[1]])

    def state(self, q: ArrayLike, gamma: ArrayLike, jacobian: bool = True) -> TendonState:
        return tendon_state(self.tendons, np.asarray(q, dtype=float), self.friction,
                            np.asarray(gamma, dtype=float), jacobian)

    def displacement(self, q: ArrayLike) -> Array:
        """Tendon displacements (m,) mm at joint state q."""
        return self.state(q, np.ones(self.n_tendons), jacobian=False).displacement

    def backbone(self, q: ArrayLike) -> Array:
        return kinematics.backbone(q, self.link_lengths)

    def tip(self, q: ArrayLike) -> Array:
        return kinematics.tip_position(q, self.link_lengths)

    def replace(self, **changes: object) -> Chain:
        from dataclasses import replace
        return replace(self, **changes)  # type: ignore[arg-type]


@dataclass
class Equilibrium:
    """A shape estimate.

    joint_angles (2n,) rad; tension_scale (m,) rad/mm (see module doc); slack (m,) bool;
    reached (m,) displacement that reaches the robot, mm; feasible is False when a commanded
    displacement lies beyond the joint limits (the shape is then the closest feasible one).
    """

    joint_angles: Array
    tension_scale: Array
    slack: Array
    reached: Array
    commanded: Array
    gamma: Array
    converged: bool
    feasible: bool
    solver: str
    iterations: int
    chain: Chain = field(repr=False)
    residual: float = 0.0
    jacobian: Array | None = field(default=None, repr=False)  # last Newton matrix (fast)
    lu: Factors | None = field(default=None, repr=False)  # its LU factors, when regular
    # The displacements this shape solves when they differ from ``commanded`` (the closest
    # feasible shape of an unreachable command); sensitivities are taken there.
    solved_for: Array | None = field(default=None, repr=False)
    # The joint angles of the shape before, where joints with friction stuck (None: none).
    history: Array | None = field(default=None, repr=False)

    @property
    def joint_angles_deg(self) -> Array:
        return np.degrees(self.joint_angles)

    @property
    def relative_tension(self) -> Array:
        """Tensions normalised to the largest (0 for slack tendons)."""
        top = self.tension_scale.max(initial=0.0)
        return self.tension_scale / top if top > 0 else np.zeros_like(self.tension_scale)

    @property
    def tip(self) -> Array:
        return self.backbone[-1]

    @cached_property
    def backbone(self) -> Array:
        """Backbone vertices (n+1, 3), mm; computed once (joint_angles never change)."""
        return self.chain.backbone(self.joint_angles)

    @property
    def total_bend_deg(self) -> float:
        """How far the robot curls, deg: the sum over the joints of each joint's bend angle
        hypot(alpha, beta), whatever the direction."""
        return float(np.degrees(np.hypot(self.joint_angles[0::2], self.joint_angles[1::2]).sum()))

    @property
    def at_limit(self) -> Array:
        """(2n,) bool: joint axes resting on their mechanical stop."""
        return np.abs(self.joint_angles) >= self.chain.bend_limit - 1e-6


def as_vector(values: ArrayLike | None, m: int, default: float) -> Array:
    if values is None:
        return np.full(m, default)
    out = np.asarray(values, dtype=float).reshape(-1)
    if out.shape != (m,):
        raise ValueError(f"expected {m} values, got {out.shape[0]}")
    return out
