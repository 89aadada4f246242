"""Tendon paths, Capstan tensions and generalized joint torques, with analytic derivatives.

The structure that makes this fast: a tendon's way points are fixed in their link frames,
so the only segment whose length changes with joint k is the one crossing joint k, and it
depends on joint k's two angles alone. Both Capstan wrap angles next to it (at the previous
link's distal point and at the next link's proximal point) also depend on joint k alone.
Path length therefore has a block-diagonal Hessian and no forward kinematics is needed to
evaluate the equilibrium.

Notation, per tendon i and joint k (0-based), in the frame of the link before the joint
(origin at the joint centre): ``P`` the previous way point (the base point for k = 0),
``Q`` link k's proximal way point in link k's frame, ``s = R(a, b) Q - P`` the crossing
segment, ``R = Rx(a) Ry(b)``. Tension: unit on the first segment, ``T_next = T_prev
exp(-gamma mu theta)`` at each way point. Torque on joint k: ``tau_k = T_k *
d(displacement)/d(q_k)``, which equals the cross product of the crossing segment's tension
vector with its lever arm, projected on the two joint axes (SPEC 3.2): rotating joint k
changes the tendon path only through that segment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .compiled import tendon_derivatives, tendon_values, torque_jacobian_single

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)


@dataclass(frozen=True)
class TendonSet:
    """Per-joint geometry of m tendons on an n-joint chain, prepared once.

    Build with ``from_way_points(way_points (m, 2n+1, 3), link_lengths (n,))``; way points
    past a tendon's end link are NaN.
    """

    P: Array            # (m, n, 3) previous way point relative to joint k, frame k-1
    Q: Array            # (m, n, 3) proximal way point of link k, frame k
    v_prev: Array       # (m, n, 3) unit direction inside link k-1 (frame k-1); 0 for k = 0
    v_next: Array       # (m, n, 3) unit direction inside link k (frame k)
    cross: Array        # (m, n) 1 where the tendon crosses joint k
    psi_mask: Array     # (m, n) 1 where a wrap angle exists at the previous distal point
    rest_length: Array  # (m, n) crossing-segment lengths of the straight robot

    @classmethod
    def from_way_points(cls, way_points: Array, link_lengths: Array) -> TendonSet:
        wp = np.asarray(way_points, dtype=float)
        lengths = np.asarray(link_lengths, dtype=float)
        m, n = wp.shape[0], len(lengths)
        prox, dist = wp[:, 1::2], wp[:, 2::2]  # (m, n, 3)
        valid = ~np.isnan(prox).any(axis=2) & ~np.isnan(dist).any(axis=2)
        prox, dist = np.nan_to_num(prox), np.nan_to_num(dist)
        P = np.empty((m, n, 3))
        P[:, 0] = wp[:, 0]
        P[:, 1:] = dist[:, :-1] - np.array([0.0, 0.0, 1.0]) * lengths[None, :-1, None]
        inner = dist - prox
        norm = np.linalg.norm(inner, axis=2, keepdims=True)
        v = np.divide(inner, norm, out=np.zeros_like(inner), where=norm > 1e-12)
        v_prev = np.zeros_like(v)
        v_prev[:, 1:] = v[:, :-1]
        cross = valid.astype(float)
        psi = cross.copy()
        psi[:, 0] = 0.0
        rest = np.linalg.norm(prox - P, axis=2) * cross
        # A tendon that ends at link e has no wrap angle at its anchor (link e's distal).
        return cls(P, prox, v_prev, v * cross[..., None], cross, psi, rest)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cross.shape


@dataclass
class TendonState:
    """Everything the solvers need at one joint state; arrays per tendon i.

    displacement (m,) mm; grad (m, 2n) d(displacement)/dq (mm/rad); crossing_tension (m, n)
    relative to the base tension; torque (m, 2n) generalized torque per unit base tension
    (mm). With ``jacobian``: the pieces of d(torque)/dq, combined by ``torque_jacobian``.
    """

    displacement: Array
    grad: Array
    crossing_tension: Array
    torque: Array
    wrap: Array | None = None       # (m, n) wrap angle gathered before crossing k (rad)
    hess_t: Array | None = None     # (m, n, 2, 2) -T_k * Hessian of the crossing length
    dlog_phi: Array | None = None   # (m, 2n) coef * d(phi_j)/dq_j
    dlog_psi: Array | None = None   # (m, 2n) coef * d(psi_j)/dq_j
    _derive: Callable[[], None] | None = field(default=None, repr=False)
    frictionless: bool = False

    def derive(self) -> TendonState:
        """Compute the derivative pieces now if they were deferred; returns self."""
        if self.hess_t is None and self._derive is not None:
            self._derive()
        return self

    def torque_jacobian(self, weights: Array) -> Array:
        """``sum_i weights_i d(torque_i)/dq``, (2n, 2n).

        d(torque_k)/dq_j = torque_k (x) dlogT_k/dq_j + delta_kj (-T_k H_k), where
        dlogT_k/dq_j gathers phi_j over j < k and psi_j over j <= k (block lower-triangular).
        """
        self.derive()
        assert self.hess_t is not None and self.dlog_phi is not None
        assert self.dlog_psi is not None
        return torque_jacobian_single(self.hess_t, self.dlog_phi, self.dlog_psi, self.torque,
                                      np.ascontiguousarray(weights, dtype=float),
                                      self.frictionless)

def tendon_state(ts: TendonSet, q: Array, mu: float, gamma: Array,
                 jacobian: bool = True) -> TendonState:
    """Displacements, gradients, tensions and joint torques of every tendon at state q.

    Parameters
    ----------
    q : (2n,) joint angles, rad.
    mu : Capstan friction coefficient.
    gamma : (m,) +1 while the tendon is pulled, -1 while released.
    jacobian : prepare d(torque)/dq now; otherwise it is computed on first use
        (``TendonState.derive``), so a converged Newton step costs only the value pass.

    The arithmetic per (tendon, joint) is compiled (``ujtool.model.compiled``): the
    crossing segment ``s = R Q - P``, its length and slopes ``d(length)/d(a, b)``, and with
    friction the wrap angles phi (between s and the next link's inner direction, turned
    with the joint) and psi (between the previous link's inner direction and s).
    """
    q = np.ascontiguousarray(q, dtype=float)
    g = np.ascontiguousarray(gamma, dtype=float)
    mu = float(mu)
    displacement, grad, tension, torque, wrap = tendon_values(
        ts.P, ts.Q, ts.v_prev, ts.v_next, ts.cross, ts.psi_mask, ts.rest_length, q, mu, g)
    state = TendonState(displacement, grad, tension, torque, wrap, frictionless=mu == 0.0)

    def derive() -> None:
        state.hess_t, state.dlog_phi, state.dlog_psi = tendon_derivatives(
            ts.P, ts.Q, ts.v_prev, ts.v_next, ts.cross, ts.psi_mask, q, mu, g, tension)

    state._derive = derive
    if jacobian:
        derive()
    return state
