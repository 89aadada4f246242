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
        return self.cross.shape  # type: ignore[return-value]

    # Components as separate (m, n) arrays, for the kernel's component arithmetic.
    @cached_property
    def Pc(self) -> tuple[Array, Array, Array]:
        return _components(self.P)

    @cached_property
    def Qc(self) -> tuple[Array, Array, Array]:
        return _components(self.Q)

    @cached_property
    def Vnc(self) -> tuple[Array, Array, Array]:
        return _components(self.v_next)

    @cached_property
    def Vpc(self) -> tuple[Array, Array, Array]:
        return _components(self.v_prev)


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
        if self.frictionless:  # uniform tension: only the block diagonal
            jac = np.zeros((n2, n2))
        else:
            a = w[:, None] * self.torque
            jac = strict * (a.T @ self.dlog_phi) + incl * (a.T @ self.dlog_psi)
        jac[rows, cols] += (w @ self.hess_t.reshape(len(w), -1))
        return jac

    def torque_jacobians(self) -> Array:
        """d(torque_i)/dq for every tendon, (m, 2n, 2n) (for tests and inspection)."""
        return np.stack([self.torque_jacobian(w) for w in np.eye(self.torque.shape[0])])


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
    qa = np.asarray(q, dtype=float)
    ca, sa = np.cos(qa[0::2]), np.sin(qa[0::2])
    cb, sb = np.cos(qa[1::2]), np.sin(qa[1::2])
    m, n = ts.shape
    cross = ts.cross
    Qx, Qy, Qz = ts.Qc
    rx = cb * Qx + sb * Qz                                      # RQ = Rx(a) Ry(b) Q
    rz0 = cb * Qz - sb * Qx
    ry = ca * Qy - sa * rz0
    rz = sa * Qy + ca * rz0
    Px, Py, Pz = ts.Pc
    sx, sy, sz = rx - Px, ry - Py, rz - Pz                      # crossing segment
    # d(RQ)/da = e_x x RQ ;  d(RQ)/db = (0, ca, sa) x RQ
    aay, aaz = -rz, ry
    abx, aby, abz = ca * rz - sa * ry, sa * rx, -ca * rx
    length = np.sqrt(sx * sx + sy * sy + sz * sz)
    inv = cross / length
    ga = (sy * aay + sz * aaz) * inv                            # d(length)/da
    gb = (sx * abx + sy * aby + sz * abz) * inv                 # d(length)/db
    displacement = ((ts.rest_length - length) * cross).sum(axis=1)
    grad = np.empty((m, 2 * n))
    grad[:, 0::2], grad[:, 1::2] = -ga, -gb

    coef = -np.asarray(gamma, dtype=float)[:, None] * mu
    frictionless = mu == 0.0
    if frictionless:  # uniform tension: no wrap angle matters
        wx = wy = wz = C1 = S1 = X1x = X1y = X1z = C2 = S2 = X2x = X2y = X2z = None
        Ux = Uy = Uz = None
        wrap = np.zeros((m, n))
        tension = cross
    else:
        # Capstan wrap angles: phi between s and w = R v_next, psi between v_prev and s.
        Vx, Vy, Vz = ts.Vnc
        wx = cb * Vx + sb * Vz
        wz0 = cb * Vz - sb * Vx
        wy = ca * Vy - sa * wz0
        wz = sa * Vy + ca * wz0
        C1 = sx * wx + sy * wy + sz * wz
        X1x, X1y, X1z = sy * wz - sz * wy, sz * wx - sx * wz, sx * wy - sy * wx
        S1 = np.sqrt(X1x * X1x + X1y * X1y + X1z * X1z)
        phi = np.arctan2(S1, C1) * cross
        Ux, Uy, Uz = ts.Vpc
        C2 = Ux * sx + Uy * sy + Uz * sz
        X2x, X2y, X2z = Uy * sz - Uz * sy, Uz * sx - Ux * sz, Ux * sy - Uy * sx
        S2 = np.sqrt(X2x * X2x + X2y * X2y + X2z * X2z)
        psi = np.arctan2(S2, C2) * ts.psi_mask
        wrap = np.cumsum(phi, axis=1) - phi + np.cumsum(psi, axis=1)
        tension = np.exp(coef * wrap) * cross
    torque = tension.repeat(2, axis=1) * grad
    state = TendonState(displacement, grad, tension, torque, wrap * cross,
                        frictionless=frictionless)

    def derive() -> None:
        _derivatives(state, locals_)

    locals_ = dict(ca=ca, sa=sa, cross=cross, rx=rx, ry=ry, rz=rz, sx=sx, sy=sy, sz=sz,
                   abx=abx, aby=aby, abz=abz, inv=inv, ga=ga, gb=gb, tension=tension,
                   wx=wx, wy=wy, wz=wz, C1=C1, S1=S1, X1x=X1x, X1y=X1y, X1z=X1z,
                   C2=C2, S2=S2, X2x=X2x, X2y=X2y, X2z=X2z, coef=coef, psi_mask=ts.psi_mask,
                   Ux=Ux, Uy=Uy, Uz=Uz, m=m, n=n, frictionless=frictionless)
    state._derive = derive
    if jacobian:
        derive()
    return state


def _derivatives(state: TendonState, v: dict[str, Any]) -> None:
    """Second pass of ``tendon_state``: Hessian of crossing lengths and wrap-angle slopes."""
    ca, sa, cross, rx, ry, rz = v["ca"], v["sa"], v["cross"], v["rx"], v["ry"], v["rz"]
    sx, sy, sz, abx, aby, abz = v["sx"], v["sy"], v["sz"], v["abx"], v["aby"], v["abz"]
    inv, ga, gb, tension, m, n = v["inv"], v["ga"], v["gb"], v["tension"], v["m"], v["n"]
    wx, wy, wz, C1, S1, C2, S2 = v["wx"], v["wy"], v["wz"], v["C1"], v["S1"], v["C2"], v["S2"]
    X1x, X1y, X1z, X2x, X2y, X2z = v["X1x"], v["X1y"], v["X1z"], v["X2x"], v["X2y"], v["X2z"]
    Ux, Uy, Uz, coef = v["Ux"], v["Uy"], v["Uz"], v["coef"]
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

    if v["frictionless"]:
        zero = np.zeros((m, 2 * n))
        state.hess_t, state.dlog_phi, state.dlog_psi = hess_t, zero, zero
        return
    # Angle derivatives: theta = atan2(|X|, C), dtheta = (C dS - S dC) / (S^2 + C^2),
    # dS = X.dX / S. At S = 0 (segments aligned) the angle has a kink; take dS = 0 there.
    safe1 = np.where(S1 > 1e-15, S1, np.inf)
    den1 = np.maximum(S1 * S1 + C1 * C1, 1e-300)
    safe2 = np.where(S2 > 1e-15, S2, np.inf)
    den2 = np.maximum(S2 * S2 + C2 * C2, 1e-300)

    def dphi(dsx: Array | float, dsy: Array, dsz: Array,
             dwx: Array | float, dwy: Array, dwz: Array) -> Array:
        dC = dsx * wx + dsy * wy + dsz * wz + sx * dwx + sy * dwy + sz * dwz
        dXx = dsy * wz - dsz * wy + sy * dwz - sz * dwy
        dXy = dsz * wx - dsx * wz + sz * dwx - sx * dwz
        dXz = dsx * wy - dsy * wx + sx * dwy - sy * dwx
        dS = (X1x * dXx + X1y * dXy + X1z * dXz) / safe1
        return (C1 * dS - S1 * dC) / den1

    def dpsi(dsx: Array | float, dsy: Array, dsz: Array) -> Array:
        dC = Ux * dsx + Uy * dsy + Uz * dsz
        dXx, dXy, dXz = Uy * dsz - Uz * dsy, Uz * dsx - Ux * dsz, Ux * dsy - Uy * dsx
        dS = (X2x * dXx + X2y * dXy + X2z * dXz) / safe2
        return (C2 * dS - S2 * dC) / den2

    # w_a = e_x x w, w_b = (0, ca, sa) x w
    kphi, kpsi = coef * cross, coef * v["psi_mask"]
    dlog_phi = np.empty((m, 2 * n))
    dlog_phi[:, 0::2] = kphi * dphi(0.0, aay, aaz, 0.0, -wz, wy)
    dlog_phi[:, 1::2] = kphi * dphi(abx, aby, abz, ca * wz - sa * wy, sa * wx, -ca * wx)
    dlog_psi = np.empty((m, 2 * n))
    dlog_psi[:, 0::2] = kpsi * dpsi(0.0, aay, aaz)
    dlog_psi[:, 1::2] = kpsi * dpsi(abx, aby, abz)
    state.hess_t, state.dlog_phi, state.dlog_psi = hess_t, dlog_phi, dlog_psi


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


def path_lengths(world_points: Array) -> Array:
    """Length of every tendon's path through its way points in the base frame, (m,), mm.

    An independent check of ``tendon_state``'s displacement: uses world coordinates.
    """
    seg = np.diff(world_points, axis=1)
    lens = np.linalg.norm(seg, axis=2)
    return np.nansum(lens, axis=1)
