"""Inverse kinematics through the model: the tensions, and so the displacements, that put
the tip at a target (array kernels; ``ujtool.reach`` wraps them).

Why tensions are the unknowns. The shape depends on the tendons only through their
tensions: ``q = clip(C sum_i t_i tau_i(q))`` (SPEC section 3, ``t`` the base tensions per
unit joint stiffness). Every displacement set the robot can hold is therefore ``d_i(q(t)) +
c_i t_i`` for some ``t >= 0`` (``c`` the stretch); a displacement-space search would have
to stay on that set. In tension space the constraints are simple bounds, ``t >= 0`` (a
tendon cannot push), and slack is ``t_i = 0``.

The redundancy. A robot may have more tendons than tip coordinates (nine tendons for a
three-segment robot's 3-D tip). Once the tip is on the target the solver drifts toward
less tension, ``min |t|^2``: no co-contraction, which only loads the joints and the
tendons. The drift is local: it takes only steps that keep the tip on the target, and is
not a guaranteed least-tension solution.

The iteration: at ``t`` solve the equilibrium ``q(t)`` (Newton on the joint rows of the
fast solver's system) and take the tip Jacobian ``G = d tip / d t = V (dq/dt)`` by the
implicit function theorem on those rows. Away from the target, a Levenberg-Marquardt step
on the tip error (plus heavily weighted rows holding tendons at their displacement limit)
in tensions scaled to their natural size, projected on ``t >= 0``, with a trust region in
joint space (``damped_step``). On the target, the least-norm step of ``least_tension_step``
drifts along the solutions. ``solve_displacements`` runs the same Levenberg-Marquardt
iteration on the displacement equations: the forward solver's fallback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .solve import Chain, newton_system
from .tendons import TendonState

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

TIP_TOL_MM = 1e-7        # tip error at which a target counts as met by the iteration
MAX_OUTER = 60           # Gauss-Newton steps per target
MAX_INNER = 25           # Newton steps of one equilibrium at given tensions
LIMIT_WEIGHT = 1e3       # weight of a displacement-limit row against the tip rows (mm/mm)
TRUST_RAD = 0.5          # largest predicted joint turn of one step, share of the bend limit


@dataclass
class InverseState:
    """The solution of one target: tensions ``t`` (m,) (tension scale, rad/mm), joint
    angles ``q`` (2n,) rad, what each tendon takes up ``displacement`` (m,) mm (path plus
    stretch), the tip (3,) mm, and how the iteration ended."""

    t: Array
    q: Array
    displacement: Array
    tip: Array
    error_mm: float
    iterations: int
    clamped: Mask        # (m,) held at zero tension by the active set (would push)
    at_limit: Mask       # (m,) held at its displacement limit
    converged: bool      # the equilibrium at the final tensions solved


def equilibrium_at_tensions(chain: Chain, t: Array, gamma: Array, q0: Array
                            ) -> tuple[Array, bool, Array, TendonState]:
    """Joint angles ``q`` with ``q = clip(C (t . tau(q) + loads))`` by semismooth Newton
    from ``q0`` (and, should that not converge, once more from the straight robot's linear
    response); also whether it converged, dq/dt (2n, m) by the implicit function theorem on
    those rows, and the tendon state at ``q`` (displacements, their gradients)."""
    out = _equilibrium(chain, t, gamma, q0)
    if out[1]:
        return out
    n2 = 2 * chain.n_joints
    st = chain.state(np.zeros(n2), gamma, jacobian=False)
    cold = np.clip(t @ (st.torque * chain._compliance), -chain.bend_limit, chain.bend_limit)
    again = _equilibrium(chain, t, gamma, cold)
    return again if again[1] else out


def _equilibrium(chain: Chain, t: Array, gamma: Array, q0: Array
                 ) -> tuple[Array, bool, Array, TendonState]:
    n2, m = 2 * chain.n_joints, chain.n_tendons
    lim = chain.bend_limit
    zero = np.zeros(m)
    q = np.clip(np.array(q0, dtype=float), -lim, lim)
    f, jac, st = newton_system(chain, q, t, zero, gamma)
    worst = float(np.abs(f[:n2]).max(initial=0.0))
    for _ in range(MAX_INNER):
        if worst < 1e-12:
            break
        J = jac()[:n2, :n2]
        try:
            step = np.linalg.solve(J, -f[:n2])
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(J, -f[:n2], rcond=None)[0]
        biggest = float(np.abs(step).max(initial=0.0))
        if biggest > 2 * lim:
            step *= 2 * lim / biggest
        alpha = 1.0
        while True:  # backtracking on the residual (the stops' kinks can overshoot)
            trial = np.clip(q + alpha * step, -lim, lim)
            fn, jn, sn = newton_system(chain, trial, t, zero, gamma)
            wn = float(np.abs(fn[:n2]).max(initial=0.0))
            if wn < (1 - 1e-4 * alpha) * worst or alpha < 1e-4:
                break
            alpha *= 0.5
        q, f, jac, st, worst = trial, fn, jn, sn, wn
    J = jac()
    try:
        dq_dt = np.linalg.solve(J[:n2, :n2], -J[:n2, n2:])
    except np.linalg.LinAlgError:
        dq_dt = np.linalg.lstsq(J[:n2, :n2], -J[:n2, n2:], rcond=None)[0]
    return q, worst < 1e-9, dq_dt, st


def tip_jacobian(chain: Chain, q: Array) -> tuple[Array, Array]:
    """The tip (3,) and d(tip)/dq (3, 2n) at ``q``."""
    frames, origins = kinematics.link_frames(q, chain.link_lengths)
    return origins[-1], kinematics.vertex_jacobian(q, frames, origins)[-1]


def least_tension_step(G: Array, r: Array, t: Array, allowed: Mask) -> tuple[Array, Mask]:
    """New tensions ``x`` = argmin |x|^2 subject to G (x - t) = r in the least-squares
    sense, with ``x >= 0``: tensions that would turn negative are held at zero, the most
    negative first. ``allowed``: (m,) bool, the tendons that may carry tension. Returns x
    and the mask of tendons held at zero."""
    m = len(t)
    b = r + G @ t
    free = allowed.copy()
    x = np.zeros(m)
    for _ in range(m + 1):
        x = np.zeros(m)
        if free.any():
            x[free] = np.linalg.lstsq(G[:, free], b, rcond=None)[0]
        negative = free & (x < 0)
        if not negative.any():
            break
        free[np.argmin(np.where(negative, x, np.inf))] = False
    return np.maximum(x, 0.0), allowed & ~free


def solve_target(chain: Chain, target: Array, gamma: Array, t0: Array, q0: Array,
                 allowed: Mask, d_max: Array, d_min: Array) -> InverseState:
    """Tensions that put the tip of ``chain`` at ``target`` (mm, base frame), from the
    start ``t0``/``q0`` (a nearby solution, or zeros). ``allowed`` (m,) bool: the tendons
    driven (the others stay slack); ``d_max``/``d_min`` (m,): the displacement range of each
    driven tendon (mm; +-inf for none)."""
    c = chain.tendon_stretch

    def evaluate(t: Array, q_start: Array) -> tuple:
        q, ok, dq_dt, st = equilibrium_at_tensions(chain, t, gamma, q_start)
        tip, V = tip_jacobian(chain, q)
        d = st.displacement + c * t
        viol = np.where(allowed, np.maximum(np.maximum(d - d_max, d_min - d), 0.0), 0.0)
        err = float(np.linalg.norm(target - tip))
        merit = err * err + float((LIMIT_WEIGHT * viol) @ (LIMIT_WEIGHT * viol))
        if not ok:  # no equilibrium found at these tensions: not a step to take
            merit = np.inf
        return q, ok, dq_dt, d, tip, V, err, merit, st.grad

    t = np.where(allowed, np.maximum(t0, 0.0), 0.0)
    q, ok, dq_dt, d, tip, V, err, merit, grad = evaluate(t, q0)
    scale = tension_scale_for_stop(chain, gamma)  # the tensions' natural sizes
    clamped = np.zeros(len(t), dtype=bool)
    lam = 1e-4
    it = 0
    while it < MAX_OUTER:
        it += 1
        G = V @ dq_dt
        dd_dt = grad @ dq_dt + np.diag(c)  # d(displacement taken up)/dt
        high, low = allowed & (d > d_max - 1e-9), allowed & (d < d_min + 1e-9)
        held = high | low
        rows = rhs = None
        if held.any():  # hold them at their limit: d + dd/dt (x - t) = limit
            bound = np.where(high, d_max, d_min)[held]
            rows = LIMIT_WEIGHT * dd_dt[held]
            rhs = LIMIT_WEIGHT * (bound - d[held] + dd_dt[held] @ t)
        if err < TIP_TOL_MM and not held.any():
            # on the target: drift along the solutions toward the least tension
            x, clamped = least_tension_step(G, target - tip, t, allowed)
            step = x - t
            size = float(np.abs(step).max(initial=0.0))
            if size <= 1e-12 * max(1.0, float(np.abs(t).max(initial=0.0))):
                break
            alpha, moved = 1.0, False
            while alpha > 1e-4:
                tn = np.maximum(t + alpha * step, 0.0)
                trial = evaluate(tn, q)
                if trial[6] < TIP_TOL_MM and float(tn @ tn) < float(t @ t):
                    moved = True
                    break
                alpha *= 0.5
            if not moved:
                break
            last = float(np.abs(t).max())
            t = tn
            q, ok, dq_dt, d, tip, V, err, merit, grad = trial
            if alpha * size <= 1e-10 * max(1.0, last):
                break
            continue
        # toward the target: Levenberg-Marquardt in tensions scaled to their natural size,
        # projected on t >= 0 (a tension at zero that the step would lower stays there)
        A = G if rows is None else np.vstack([G, rows])
        res = target - tip if rows is None else np.concatenate(
            [target - tip, rhs - rows @ t])
        As = A * scale
        H, g = As.T @ As, As.T @ res
        free = allowed & ~((t <= 0) & (g < 0))
        clamped = allowed & ~free
        moved = False
        for _ in range(16):
            step = damped_step(H, g, free, lam, scale, dq_dt, chain.bend_limit)
            tn = np.where(allowed, np.maximum(t + step, 0.0), 0.0)
            trial = evaluate(tn, q)
            if trial[7] < merit:
                moved = True
                lam = max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        if not moved:
            break
        small = float(np.abs(tn - t).max(initial=0.0)) <= 1e-13 * max(
            1.0, float(np.abs(t).max(initial=0.0)) / float(scale.max()))
        t = tn
        q, ok, dq_dt, d, tip, V, err, merit, grad = trial
        if small:
            break
    at_limit = allowed & ((d > d_max - 1e-6) | (d < d_min + 1e-6))
    return InverseState(t=t, q=q, displacement=d, tip=tip, error_mm=err, iterations=it,
                        clamped=clamped, at_limit=at_limit, converged=ok)


def damped_step(H: Array, g: Array, free: Mask, lam: float, scale: Array, dq_dt: Array,
                bend_limit: float) -> Array:
    """One Levenberg-Marquardt step in tensions scaled by ``scale`` (``H``, ``g``: the
    scaled Gauss-Newton matrix and gradient), on the ``free`` tensions only, damped by
    ``lam`` relative to H's diagonal; shortened so that no joint is predicted to turn by
    more than ``TRUST_RAD`` of its range."""
    du = np.zeros(len(g))
    if free.any():
        Hf = H[np.ix_(free, free)]
        damped = Hf + np.diag(lam * (np.diag(Hf) + 1e-12 * np.trace(Hf) + 1e-30))
        try:
            du[free] = np.linalg.solve(damped, g[free])
        except np.linalg.LinAlgError:
            du[free] = np.linalg.lstsq(damped, g[free], rcond=None)[0]
    step = scale * du
    turn = float(np.abs(dq_dt @ step).max(initial=0.0))
    if turn > TRUST_RAD * bend_limit:
        step *= TRUST_RAD * bend_limit / turn
    return step


def tension_scale_for_stop(chain: Chain, gamma: Array) -> Array:
    """Per tendon, the tension (scale) that alone would bend the most-loaded joint axis of
    the straight robot to its stop: the natural size of a tension sample (m,)."""
    st = chain.state(np.zeros(2 * chain.n_joints), gamma, jacobian=False)
    lever = np.abs(st.torque * chain._compliance).max(axis=1)
    return chain.bend_limit / np.maximum(lever, 1e-12)


def solve_displacements(chain: Chain, commanded: Array, gamma: Array, t0: Array, q0: Array,
                        max_iter: int = 80) -> tuple[Array, Array, float, int, bool]:
    """The equilibrium for commanded displacements, found in tension space: ``t >= 0``
    with, per tendon, ``d_i(q(t)) + c_i t_i = commanded_i`` while taut and
    ``d_i(q(t)) <= commanded_i`` while slack (loose tendons, ``-inf``, stay slack).
    Levenberg-Marquardt on those residuals, as ``solve_target`` does on the tip's. The
    forward solver's fallback when its Newton iteration on (q, t) fails (it does, from a
    cold start, for about half of the reachable displacement sets of the bundled
    three-segment robots). Returns tensions, joint angles, the largest residual (mm),
    iterations and whether the equilibrium at the end converged."""
    c = chain.tendon_stretch
    loose = ~np.isfinite(commanded)
    scale = tension_scale_for_stop(chain, gamma)

    def evaluate(t: Array, q_start: Array) -> tuple:
        q, ok, dq_dt, st = equilibrium_at_tensions(chain, t, gamma, q_start)
        gap = np.where(loose, 0.0, st.displacement + c * t - np.where(loose, 0.0, commanded))
        r = np.where(t > 0, gap, np.maximum(gap, 0.0))
        jac = st.grad @ dq_dt + np.diag(c)
        return q, ok, dq_dt, r, jac, (float(r @ r) if ok else np.inf)

    t = np.where(loose, 0.0, np.maximum(t0, 0.0))
    q, ok, dq_dt, r, jac, merit = evaluate(t, q0)
    lam = 1e-3
    it = 0
    while it < max_iter and merit > 1e-22:
        it += 1
        rows = (t > 0) | (r > 0)  # the residuals that count at this point
        A = (jac * rows[:, None]) * scale
        H, g = A.T @ A, -(A.T @ r)
        free = ~loose & ~((t <= 0) & (g < 0))
        moved = False
        for _ in range(16):
            step = damped_step(H, g, free, lam, scale, dq_dt, chain.bend_limit)
            tn = np.where(loose, 0.0, np.maximum(t + step, 0.0))
            trial = evaluate(tn, q)
            if trial[5] < merit:
                moved, lam = True, max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        if not moved:
            break
        t = tn
        q, ok, dq_dt, r, jac, merit = trial
    return t, q, float(np.abs(r).max(initial=0.0)), it, ok
