"""The tendon kernel compiled (numba): per tendon and joint, the crossing segment, its
length and slopes, the Capstan wrap angles and tensions (``tendon_values``), and the second
pass of their derivatives (``tendon_derivatives``). ``ujtool.model.tendons`` documents the
mathematics and calls these; they work on the plain arrays of a ``TendonSet``.

Written as loops over (tendon, joint) because the arrays are small (a few tendons, tens of
joints): numpy's cost per call, not its arithmetic, bounded the vectorized kernel. The
functions are compiled on first use and cached beside this module (or in the user's cache
folder when that is read-only), so later processes load them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

Array = NDArray[Any]


@njit(cache=True)
def _rotate(ca: float, sa: float, cb: float, sb: float, x: float, y: float, z: float
            ) -> tuple[float, float, float]:
    """Rx(a) Ry(b) (x, y, z)."""
    rx = cb * x + sb * z
    rz0 = cb * z - sb * x
    return rx, ca * y - sa * rz0, sa * y + ca * rz0


@njit(cache=True)
def _angle(sx: float, sy: float, sz: float, vx: float, vy: float, vz: float
           ) -> tuple[float, float, float, float, float, float]:
    """The angle between s and v (atan2(|s x v|, s . v)), with C = s . v, X = s x v and
    S = |X|."""
    c = sx * vx + sy * vy + sz * vz
    xx, xy, xz = sy * vz - sz * vy, sz * vx - sx * vz, sx * vy - sy * vx
    s = math.sqrt(xx * xx + xy * xy + xz * xz)
    return math.atan2(s, c), c, s, xx, xy, xz


@njit(cache=True)
def _crossing(ca: float, sa: float, cb: float, sb: float, Q: Array, P: Array
              ) -> tuple[float, float, float, float, float, float, float, float, float,
                         float]:
    """A crossing at its joint's angles: its distal point turned (r), the segment s = r - P,
    the slope axis of s in beta (ab) and the length |s|."""
    rx, ry, rz = _rotate(ca, sa, cb, sb, Q[0], Q[1], Q[2])
    sx, sy, sz = rx - P[0], ry - P[1], rz - P[2]
    abx, aby, abz = ca * rz - sa * ry, sa * rx, -ca * rx
    return rx, ry, rz, sx, sy, sz, abx, aby, abz, math.sqrt(sx * sx + sy * sy + sz * sz)


@njit(cache=True)
def tendon_values(P: Array, Q: Array, v_prev: Array, v_next: Array, cross: Array,
                  psi_mask: Array, rest: Array, q: Array, mu: float, gamma: Array
                  ) -> tuple[Array, Array, Array, Array, Array]:
    """displacement (m,), grad (m, 2n), tension (m, n), torque (m, 2n) and wrap (m, n) at
    joint angles q (2n,), friction mu and directions gamma (m,)."""
    m, n = cross.shape
    displacement = np.zeros(m)
    grad = np.zeros((m, 2 * n))
    tension = np.zeros((m, n))
    torque = np.zeros((m, 2 * n))
    wrap = np.zeros((m, n))
    cosines = np.cos(q)
    sines = np.sin(q)
    for i in range(m):
        coef = -gamma[i] * mu
        gathered = 0.0  # wrap angle along the tendon before this crossing
        for k in range(n):
            if cross[i, k] == 0.0:
                continue
            ca, sa = cosines[2 * k], sines[2 * k]
            cb, sb = cosines[2 * k + 1], sines[2 * k + 1]
            rx, ry, rz, sx, sy, sz, abx, aby, abz, length = _crossing(
                ca, sa, cb, sb, Q[i, k], P[i, k])
            ga = (sy * -rz + sz * ry) / length
            gb = (sx * abx + sy * aby + sz * abz) / length
            displacement[i] += rest[i, k] - length
            grad[i, 2 * k], grad[i, 2 * k + 1] = -ga, -gb
            t = 1.0
            if mu != 0.0:
                wx, wy, wz = _rotate(ca, sa, cb, sb, v_next[i, k, 0], v_next[i, k, 1],
                                     v_next[i, k, 2])
                phi = _angle(sx, sy, sz, wx, wy, wz)[0]
                psi = 0.0
                if psi_mask[i, k] != 0.0:
                    psi = _angle(sx, sy, sz, v_prev[i, k, 0], v_prev[i, k, 1],
                                 v_prev[i, k, 2])[0]
                gathered += psi
                wrap[i, k] = gathered
                t = math.exp(coef * gathered)
                gathered += phi
            tension[i, k] = t
            torque[i, 2 * k], torque[i, 2 * k + 1] = -t * ga, -t * gb
    return displacement, grad, tension, torque, wrap


@njit(cache=True)
def tendon_derivatives(P: Array, Q: Array, v_prev: Array, v_next: Array, cross: Array,
                       psi_mask: Array, q: Array, mu: float, gamma: Array, tension: Array
                       ) -> tuple[Array, Array, Array]:
    """The second pass: hess_t (m, n, 2, 2), -T times the Hessian of each crossing length
    in the joint's two angles, and dlog_phi, dlog_psi (m, 2n), coef times the slopes of
    the wrap angles phi (at link k's proximal point) and psi (at the previous distal point)
    in q_j, interleaved like q."""
    m, n = cross.shape
    hess_t = np.zeros((m, n, 2, 2))
    dlog_phi = np.zeros((m, 2 * n))
    dlog_psi = np.zeros((m, 2 * n))
    cosines = np.cos(q)
    sines = np.sin(q)
    ds = np.zeros((2, 3))
    dv = np.zeros((2, 3))
    for i in range(m):
        coef = -gamma[i] * mu
        for k in range(n):
            if cross[i, k] == 0.0:
                continue
            ca, sa = cosines[2 * k], sines[2 * k]
            cb, sb = cosines[2 * k + 1], sines[2 * k + 1]
            rx, ry, rz, sx, sy, sz, abx, aby, abz, length = _crossing(
                ca, sa, cb, sb, Q[i, k], P[i, k])
            aay, aaz = -rz, ry
            inv = 1.0 / length
            ga = (sy * aay + sz * aaz) * inv
            gb = (sx * abx + sy * aby + sz * abz) * inv
            # s_aa = (0, -ry, -rz); s_ab = (0, ca rx, sa rx); s_bb = (0, ca, sa) x s_b
            bbx, bby, bbz = ca * abz - sa * aby, sa * abx, -ca * abx
            h_aa = (aay * aay + aaz * aaz - sy * ry - sz * rz - ga * ga) * inv
            h_ab = (aay * aby + aaz * abz + (sy * ca + sz * sa) * rx - ga * gb) * inv
            h_bb = (abx * abx + aby * aby + abz * abz + sx * bbx + sy * bby + sz * bbz
                    - gb * gb) * inv
            t = tension[i, k]
            hess_t[i, k, 0, 0] = -t * h_aa
            hess_t[i, k, 0, 1] = hess_t[i, k, 1, 0] = -t * h_ab
            hess_t[i, k, 1, 1] = -t * h_bb
            if mu == 0.0:
                continue
            # d(angle) = (C dS - S dC) / (S^2 + C^2), dS = X . dX / S (0 where S = 0: the
            # segments aligned, a kink); ds = d(RQ)/dq, dw = d(R v_next)/dq, v_prev fixed
            wx, wy, wz = _rotate(ca, sa, cb, sb, v_next[i, k, 0], v_next[i, k, 1],
                                 v_next[i, k, 2])
            ds[0, 0], ds[0, 1], ds[0, 2] = 0.0, aay, aaz
            ds[1, 0], ds[1, 1], ds[1, 2] = abx, aby, abz
            dv[0, 0], dv[0, 1], dv[0, 2] = 0.0, -wz, wy
            dv[1, 0], dv[1, 1], dv[1, 2] = ca * wz - sa * wy, sa * wx, -ca * wx
            for which in range(2):  # 0: phi against w (which turns), 1: psi against v_prev
                if which == 0:
                    vx, vy, vz = wx, wy, wz
                elif psi_mask[i, k] != 0.0:
                    vx, vy, vz = v_prev[i, k, 0], v_prev[i, k, 1], v_prev[i, k, 2]
                else:
                    continue
                _, c, s, xx, xy, xz = _angle(sx, sy, sz, vx, vy, vz)
                for d in range(2):  # along a, then b
                    dsx, dsy, dsz = ds[d, 0], ds[d, 1], ds[d, 2]
                    if which == 0:
                        dvx, dvy, dvz = dv[d, 0], dv[d, 1], dv[d, 2]
                    else:
                        dvx = dvy = dvz = 0.0
                    dc = dsx * vx + dsy * vy + dsz * vz + sx * dvx + sy * dvy + sz * dvz
                    dxx = dsy * vz - dsz * vy + sy * dvz - sz * dvy
                    dxy = dsz * vx - dsx * vz + sz * dvx - sx * dvz
                    dxz = dsx * vy - dsy * vx + sx * dvy - sy * dvx
                    dsn = (xx * dxx + xy * dxy + xz * dxz) / s if s > 1e-15 else 0.0
                    dtheta = (c * dsn - s * dc) / max(s * s + c * c, 1e-300)
                    if which == 0:
                        dlog_phi[i, 2 * k + d] = coef * dtheta
                    else:
                        dlog_psi[i, 2 * k + d] = coef * dtheta
    return hess_t, dlog_phi, dlog_psi


@njit(cache=True)
def frames_single(q: Array, lengths: Array) -> tuple[Array, Array]:
    """Link frames (n, 3, 3) and origins (n+1, 3) of one state: R_k = R_{k-1} Rx(a) Ry(b),
    each link's origin at the previous one plus its length along the previous z."""
    n = lengths.shape[0]
    frames = np.empty((n, 3, 3))
    origins = np.zeros((n + 1, 3))
    cur = np.eye(3)
    rel = np.empty((3, 3))
    for k in range(n):
        ca, sa = math.cos(q[2 * k]), math.sin(q[2 * k])
        cb, sb = math.cos(q[2 * k + 1]), math.sin(q[2 * k + 1])
        rel[0, 0], rel[0, 1], rel[0, 2] = cb, 0.0, sb
        rel[1, 0], rel[1, 1], rel[1, 2] = sa * sb, ca, -sa * cb
        rel[2, 0], rel[2, 1], rel[2, 2] = -ca * sb, sa, ca * cb
        for r in range(3):
            for c in range(3):
                frames[k, r, c] = (cur[r, 0] * rel[0, c] + cur[r, 1] * rel[1, c]
                                   + cur[r, 2] * rel[2, c])
        for r in range(3):
            for c in range(3):
                cur[r, c] = frames[k, r, c]
            origins[k + 1, r] = origins[k, r] + frames[k, r, 2] * lengths[k]
    return frames, origins


@njit(cache=True)
def load_torques_single(q: Array, lengths: Array, weight: Array, tip: Array) -> Array:
    """Generalized torques (2n,) of a weight (3,) at every link's centre and a force (3,)
    at the tip (zeros for none), one state: the moment about each joint of the loads
    distal to it, projected on its two axes (x of the link before it, y after alpha)."""
    n = lengths.shape[0]
    frames, origins = frames_single(q, lengths)
    out = np.zeros(2 * n)
    # moment about joint k of every load on links k..n: walk from the tip down
    mx = my = mz = 0.0     # sum of c x f over the distal loads
    fx, fy, fz = tip[0], tip[1], tip[2]
    px, py, pz = origins[n, 0], origins[n, 1], origins[n, 2]
    mx, my, mz = py * fz - pz * fy, pz * fx - px * fz, px * fy - py * fx
    for k in range(n - 1, -1, -1):
        cx = origins[k, 0] + 0.5 * frames[k, 0, 2] * lengths[k]
        cy = origins[k, 1] + 0.5 * frames[k, 1, 2] * lengths[k]
        cz = origins[k, 2] + 0.5 * frames[k, 2, 2] * lengths[k]
        mx += cy * weight[2] - cz * weight[1]
        my += cz * weight[0] - cx * weight[2]
        mz += cx * weight[1] - cy * weight[0]
        fx, fy, fz = fx + weight[0], fy + weight[1], fz + weight[2]
        ox, oy, oz = origins[k, 0], origins[k, 1], origins[k, 2]
        # about the joint centre: sum (c - o) x f = sum c x f - o x sum f
        tx = mx - (oy * fz - oz * fy)
        ty = my - (oz * fx - ox * fz)
        tz = mz - (ox * fy - oy * fx)
        if k == 0:
            ax, ay, az = 1.0, 0.0, 0.0
            bx, by, bz = 0.0, 1.0, 0.0
            cbx, cby, cbz = 0.0, 0.0, 1.0
        else:
            ax, ay, az = frames[k - 1, 0, 0], frames[k - 1, 1, 0], frames[k - 1, 2, 0]
            bx, by, bz = frames[k - 1, 0, 1], frames[k - 1, 1, 1], frames[k - 1, 2, 1]
            cbx, cby, cbz = frames[k - 1, 0, 2], frames[k - 1, 1, 2], frames[k - 1, 2, 2]
        ca, sa = math.cos(q[2 * k]), math.sin(q[2 * k])
        out[2 * k] = tx * ax + ty * ay + tz * az
        out[2 * k + 1] = (tx * (bx * ca + cbx * sa) + ty * (by * ca + cby * sa)
                          + tz * (bz * ca + cbz * sa))
    return out


@njit(cache=True)
def _axes_single(q: Array, frames: Array) -> Array:
    """Both axes of every joint (2n, 3), interleaved like q: the proximal link's x, and its
    y turned by alpha about that x (``kinematics.joint_axes``)."""
    n = frames.shape[0]
    axes = np.empty((2 * n, 3))
    for k in range(n):
        ca, sa = math.cos(q[2 * k]), math.sin(q[2 * k])
        for r in range(3):
            if k == 0:
                x, y, z = (1.0 if r == 0 else 0.0), (1.0 if r == 1 else 0.0), \
                    (1.0 if r == 2 else 0.0)
            else:
                x, y, z = frames[k - 1, r, 0], frames[k - 1, r, 1], frames[k - 1, r, 2]
            axes[2 * k, r] = x
            axes[2 * k + 1, r] = y * ca + z * sa
    return axes


@njit(cache=True)
def torque_jacobian_single(hess_t: Array, dlog_phi: Array, dlog_psi: Array, torque: Array,
                           weights: Array, frictionless: bool) -> Array:
    """``sum_i weights_i d(torque_i)/dq`` (2n, 2n) (``TendonState.torque_jacobian``): the
    Capstan part ``torque_i (x) dlogT_i/dq`` block lower-triangular (phi of the joints
    before, psi of the joint itself and those before), plus the 2x2 diagonal blocks of
    ``-T H``."""
    m, n2 = torque.shape
    jac = np.zeros((n2, n2))
    if not frictionless:
        both = dlog_phi + dlog_psi
        for i in range(m):
            for r in range(n2):
                a = weights[i] * torque[i, r]
                if a == 0.0:
                    continue
                own = 2 * (r // 2)  # the row's own joint: psi only; the joints before: both
                for c in range(own):
                    jac[r, c] += a * both[i, c]
                jac[r, own] += a * dlog_psi[i, own]
                jac[r, own + 1] += a * dlog_psi[i, own + 1]
    for k in range(n2 // 2):
        for a in range(2):
            for b in range(2):
                s = 0.0
                for i in range(m):
                    s += weights[i] * hess_t[i, k, a, b]
                jac[2 * k + a, 2 * k + b] += s
    return jac


@njit(cache=True)
def load_jacobian_single(q: Array, lengths: Array, weight: Array, tip: Array) -> Array:
    """d(generalized load torques)/dq (2n, 2n) of a weight (3,) at every link's centre and
    a force (3,) at the tip, one state: ``ujtool.model.loads.load_jacobian``'s closed form
    (suffix sums of f, f c' and f . c over the links distal to each axis), in loops."""
    n = lengths.shape[0]
    frames, origins = frames_single(q, lengths)
    axes = _axes_single(q, frames)
    # suffix sums from the tip down: S_f (3,), S_fc (3, 3) = sum f c', S_fdc = sum f . c
    S_f = np.zeros((n, 3))
    S_fc = np.zeros((n, 3, 3))
    S_fdc = np.zeros(n)
    f = np.zeros(3)
    fc = np.zeros((3, 3))
    fdc = 0.0
    for a in range(3):
        f[a] = tip[a]
        for b in range(3):
            fc[a, b] = tip[a] * origins[n, b]
        fdc += tip[a] * origins[n, a]
    for k in range(n - 1, -1, -1):
        c = np.empty(3)
        for a in range(3):
            c[a] = origins[k, a] + 0.5 * frames[k, a, 2] * lengths[k]
        for a in range(3):
            f[a] += weight[a]
            for b in range(3):
                fc[a, b] += weight[a] * c[b]
            fdc += weight[a] * c[a]
        for a in range(3):
            S_f[k, a] = f[a]
            for b in range(3):
                S_fc[k, a, b] = fc[a, b]
        S_fdc[k] = fdc
    n2 = 2 * n
    X = np.zeros((n2, 3))
    along = np.zeros(n2)
    rest = np.zeros(n2)
    for v in range(n2):
        k = v // 2
        for i in range(3):
            s = 0.0
            for j in range(3):
                s += S_fc[k, j, i] * axes[v, j]
            X[v, i] = s
            along[v] += S_f[k, i] * axes[v, i]
            rest[v] -= S_f[k, i] * origins[k, i]
        rest[v] += S_fdc[k]
    out = np.empty((n2, n2))
    for u in range(n2):
        for v in range(u, n2):
            p = origins[v // 2]
            ax = axes[u, 0] * X[v, 0] + axes[u, 1] * X[v, 1] + axes[u, 2] * X[v, 2]
            ap = axes[u, 0] * p[0] + axes[u, 1] * p[1] + axes[u, 2] * p[2]
            aa = axes[u, 0] * axes[v, 0] + axes[u, 1] * axes[v, 1] + axes[u, 2] * axes[v, 2]
            out[u, v] = ax - ap * along[v] - aa * rest[v]
            out[v, u] = out[u, v]
    return out


@njit(cache=True)
def vertex_jacobian_single(q: Array, frames: Array, origins: Array) -> Array:
    """d(backbone vertex)/dq (n+1, 3, 2n) of one state (``kinematics.vertex_jacobian``):
    a turn about either axis of joint k moves every vertex after it by axis x lever."""
    n = frames.shape[0]
    axes = _axes_single(q, frames)
    out = np.zeros((n + 1, 3, 2 * n))
    for v in range(2 * n):
        k = v // 2
        ax, ay, az = axes[v, 0], axes[v, 1], axes[v, 2]
        for j in range(k + 1, n + 1):
            lx = origins[j, 0] - origins[k, 0]
            ly = origins[j, 1] - origins[k, 1]
            lz = origins[j, 2] - origins[k, 2]
            out[j, 0, v] = ay * lz - az * ly
            out[j, 1, v] = az * lx - ax * lz
            out[j, 2, v] = ax * ly - ay * lx
    return out
