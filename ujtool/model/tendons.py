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
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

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

    # Components as separate (m, n) arrays, for the kernel's component arithmetic.
    @cached_property
    def Pc(self) -> tuple[Array, Array, Array]:
        return _components(self.P)

    @cached_property
    def Qc(self) -> tuple[Array, Array, Array]:
        return _components(self.Q)

    @cached_property
    def QVc(self) -> tuple[Array, Array, Array]:
        """Q and v_next stacked, (2, m, n) per component: both rotate with joint k."""
        return _components(np.stack([self.Q, self.v_next]))

    @cached_property
    def Vpc(self) -> Array:
        """v_prev as (3, m, n) (fixed in frame k-1)."""
        return np.stack(_components(self.v_prev))

    @cached_property
    def joint_index(self) -> tuple[Array, Array]:
        """Indices into q of every (tendon, joint) entry's [alpha, beta]: (2, m, n), and
        (2, 2, m, n) for the stacked Q / v_next arithmetic. The kernel's trigonometry is
        taken on full-shape arrays: numpy's broadcasting of (n,) against (m, n) costs
        more per call than the arithmetic itself at these sizes."""
        m, n = self.shape
        k = np.broadcast_to(2 * np.arange(n), (m, n))
        single = np.stack([k, k + 1])
        return single, np.ascontiguousarray(np.stack([single, single], axis=1))

    @cached_property
    def angle_mask(self) -> Array:
        """(2, m, n): where the wrap angles phi (at link k's proximal point) and psi (at
        the previous distal point) exist."""
        return np.stack([self.cross, self.psi_mask])


def _components(v: Array) -> tuple[Array, Array, Array]:
    return (np.ascontiguousarray(v[..., 0]), np.ascontiguousarray(v[..., 1]),
            np.ascontiguousarray(v[..., 2]))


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
        n2 = self.torque.shape[1]
        strict, incl, rows, cols = _masks(n2 // 2)
        w = np.asarray(weights, dtype=float)
        diagonal = w @ self.hess_t.reshape(len(w), -1)
        if self.frictionless:  # uniform tension: only the block diagonal
            jac = np.zeros((n2, n2))
            jac[rows, cols] = diagonal
        else:
            a = w[:, None] * self.torque
            jac = strict * (a.T @ self.dlog_phi) + incl * (a.T @ self.dlog_psi)
            jac[rows, cols] += diagonal
        return jac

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
    """
    # Component arithmetic on (m, n) arrays: far fewer numpy calls than (..., 3) helpers.
    # Quantities that follow the same formula share the calls on a leading axis of 2.
    m, n = ts.shape
    cross = ts.cross
    frictionless = mu == 0.0
    angles = np.asarray(q, dtype=float)[ts.joint_index[0 if frictionless else 1]]
    cos, sin = np.cos(angles), np.sin(angles)
    ca, cb, sa, sb = cos[0], cos[1], sin[0], sin[1]  # (indexing beats unpacking arrays)
    # Rotate Rx(a) Ry(b) Q and, for the wrap angles, w = Rx(a) Ry(b) v_next alongside.
    Qx, Qy, Qz = ts.Qc if frictionless else ts.QVc
    Rx = cb * Qx + sb * Qz
    Rz0 = cb * Qz - sb * Qx
    Ry = ca * Qy - sa * Rz0
    Rz = sa * Qy + ca * Rz0
    if frictionless:
        rx, ry, rz = Rx, Ry, Rz  # RQ
    else:
        rx, ry, rz = Rx[0], Ry[0], Rz[0]
        ca, sa = ca[0], sa[0]
    Px, Py, Pz = ts.Pc
    sx, sy, sz = rx - Px, ry - Py, rz - Pz                      # crossing segment
    # d(RQ)/da = e_x x RQ ;  d(RQ)/db = (0, ca, sa) x RQ
    aay, aaz = -rz, ry
    abx, aby, abz = ca * rz - sa * ry, sa * rx, -ca * rx
    length = np.sqrt(sx * sx + sy * sy + sz * sz)
    inv = cross / length
    ga = (sy * aay + sz * aaz) * inv                            # d(length)/da
    gb = (sx * abx + sy * aby + sz * abz) * inv                 # d(length)/db
    displacement = np.add.reduce((ts.rest_length - length) * cross, axis=1)
    grad = np.empty((m, 2 * n))
    grad[:, 0::2], grad[:, 1::2] = -ga, -gb

    if frictionless:  # uniform tension: no wrap angle matters
        coef = V = C = S = Xx = Xy = Xz = None
        wrap = np.zeros((m, n))
        tension = cross
    else:
        coef = -np.asarray(gamma, dtype=float)[:, None] * mu
        # Capstan wrap angles: phi between s and w, psi between v_prev and s; with
        # V = [w, v_prev] (3, 2, m, n): C = s . V, X = s x V, angle = atan2(|X|, C).
        V = np.empty((3, 2, m, n))
        V[0, 0], V[1, 0], V[2, 0] = Rx[1], Ry[1], Rz[1]
        V[:, 1] = ts.Vpc
        Vx, Vy, Vz = V[0], V[1], V[2]
        C = sx * Vx + sy * Vy + sz * Vz
        Xx, Xy, Xz = sy * Vz - sz * Vy, sz * Vx - sx * Vz, sx * Vy - sy * Vx
        S = np.sqrt(Xx * Xx + Xy * Xy + Xz * Xz)
        angle = np.arctan2(S, C) * ts.angle_mask
        phi, psi = angle[0], angle[1]
        wrap = (np.add.accumulate(phi, axis=1) - phi + np.add.accumulate(psi, axis=1)) * cross
        tension = np.exp(coef * wrap) * cross
    torque = tension.repeat(2, axis=1) * grad
    state = TendonState(displacement, grad, tension, torque, wrap, frictionless=frictionless)
    # What the derivative pass reuses (a tuple: cheaper to build than a dict).
    pieces = (ca, sa, rx, ry, rz, sx, sy, sz, abx, aby, abz, inv, ga, gb, tension,
              V, C, S, Xx, Xy, Xz, coef, ts.angle_mask)

    def derive() -> None:
        _derivatives(state, pieces)

    state._derive = derive
    if jacobian:
        derive()
    return state


def _derivatives(state: TendonState, pieces: tuple[Any, ...]) -> None:
    """Second pass of ``tendon_state``: Hessian of crossing lengths and wrap-angle slopes."""
    (ca, sa, rx, ry, rz, sx, sy, sz, abx, aby, abz, inv, ga, gb, tension,
     V, C, S, Xx, Xy, Xz, coef, angle_mask) = pieces
    m, n = tension.shape
    aay, aaz = -rz, ry

    # Hessian of the crossing length (2x2 per joint), times -T.
    # s_aa = (0, -ry, -rz); s_ab = (0, ca rx, sa rx); s_bb = (0, ca, sa) x s_b.
    bbx, bby, bbz = ca * abz - sa * aby, sa * abx, -ca * abx
    h_aa = (aay * aay + aaz * aaz - sy * ry - sz * rz - ga * ga) * inv
    h_ab = (aay * aby + aaz * abz + (sy * ca + sz * sa) * rx - ga * gb) * inv
    h_bb = (abx * abx + aby * aby + abz * abz + sx * bbx + sy * bby + sz * bbz - gb * gb) * inv
    hess_t = np.empty((m, n, 2, 2))
    hess_t[..., 0, 0] = -tension * h_aa
    hess_t[..., 0, 1] = hess_t[..., 1, 0] = -tension * h_ab
    hess_t[..., 1, 1] = -tension * h_bb

    if state.frictionless:
        zero = np.zeros((m, 2 * n))
        state.hess_t, state.dlog_phi, state.dlog_psi = hess_t, zero, zero
        return
    # Angle derivatives: theta = atan2(|X|, C), dtheta = (C dS - S dC) / (S^2 + C^2),
    # dS = X.dX / S. At S = 0 (segments aligned) the angle has a kink; take dS = 0 there.
    # Both angles (phi, psi: axis 1) along both joint angles (a, b: axis 0) at once:
    # ds = d(RQ)/dq, dV = [dw, 0] (v_prev is fixed), w_a = e_x x w, w_b = (0, ca, sa) x w.
    Vx, Vy, Vz = V[0], V[1], V[2]
    wx, wy, wz = Vx[0], Vy[0], Vz[0]
    ds = np.empty((3, 2, 1, m, n))
    ds[0, 0], ds[1, 0], ds[2, 0] = 0.0, aay, aaz
    ds[0, 1], ds[1, 1], ds[2, 1] = abx, aby, abz
    dV = np.zeros((3, 2, 2, m, n))
    dV[1, 0, 0], dV[2, 0, 0] = -wz, wy
    dV[0, 1, 0], dV[1, 1, 0], dV[2, 1, 0] = ca * wz - sa * wy, sa * wx, -ca * wx
    dsx, dsy, dsz = ds[0], ds[1], ds[2]
    dVx, dVy, dVz = dV[0], dV[1], dV[2]
    dC = dsx * Vx + dsy * Vy + dsz * Vz + sx * dVx + sy * dVy + sz * dVz
    dXx = dsy * Vz - dsz * Vy + sy * dVz - sz * dVy
    dXy = dsz * Vx - dsx * Vz + sz * dVx - sx * dVz
    dXz = dsx * Vy - dsy * Vx + sx * dVy - sy * dVx
    dS = (Xx * dXx + Xy * dXy + Xz * dXz) / np.where(S > 1e-15, S, np.inf)
    dtheta = (C * dS - S * dC) / np.maximum(S * S + C * C, 1e-300)
    dlog = (coef * angle_mask) * dtheta  # (a/b, phi/psi, m, n)
    # Interleave a and b as [a_1, b_1, a_2, ...] (the layout of q).
    state.hess_t = hess_t
    state.dlog_phi = dlog[:, 0].transpose(1, 2, 0).reshape(m, 2 * n)
    state.dlog_psi = dlog[:, 1].transpose(1, 2, 0).reshape(m, 2 * n)


_MASKS: dict[int, tuple[Array, Array, Array, Array]] = {}


def _masks(n: int) -> tuple[Array, Array, Array, Array]:
    """Block lower-triangular masks (2n, 2n) and the flat indices of the 2x2 diagonal blocks."""
    if n not in _MASKS:
        block = np.ones((2, 2))
        strict = np.kron(np.tril(np.ones((n, n)), -1), block)
        incl = np.kron(np.tril(np.ones((n, n))), block)
        k = np.arange(n)[:, None]
        rows = (2 * k + np.array([0, 0, 1, 1])).reshape(-1)
        cols = (2 * k + np.array([0, 1, 0, 1])).reshape(-1)
        _MASKS[n] = (strict, incl, rows, cols)
    return _MASKS[n]
