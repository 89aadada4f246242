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
tendons. The drift is local: least-norm steps on the linearized tip equation, each
allowed to leave a tip error (``DRIFT_TOL_MM``) that the next steps take back, until a step
gains less than ``DRIFT_GAIN`` or after ``MAX_DRIFT`` steps.

The iteration (``solve_target``): one Newton system in (q, t). The joint equations are
linearized with the tip rather than solved between steps, ``dq = a + B dt`` (``a`` the
Newton correction of the angles, ``B = dq/dt`` by the implicit function theorem), so a
step costs one evaluation of the fast solver's system (``newton_system``). Away from the
target, a Levenberg-Marquardt step on the tip error (plus heavily weighted rows holding
tendons at their displacement limit, let go once the step would take them back inside)
in tensions scaled to their natural size, a tension the step would take below zero fixed
at zero (``damped_step``), with a trust region in joint space. The merit adds the joints'
imbalance as a tip distance. At the end the joints are balanced exactly at the tensions
found (Newton on q alone). ``solve_displacements`` runs a Levenberg-Marquardt iteration on
the displacement equations with the equilibrium solved at every step
(``equilibrium_at_tensions``): the forward solver's fallback.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import kinematics
from .chain import Chain, gesv
from .solve import newton_system
from .tendons import TendonState

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]

TIP_TOL_MM = 1e-6        # tip error at which a target counts as met (default)
DRIFT_FROM_MM = 1e-4     # tip error below which the drift starts (its steps need it)
DRIFT_TOL_MM = 0.3       # tip error a drift step may leave (the next steps take it back)
DRIFT_GAIN = 1e-4        # the drift stops once a step would lower |t|^2 by less than this share
MAX_DRIFT = 10           # drift steps per target at most
POLISH_RAD = 1e-12       # equilibrium residual (rad) the answer is balanced to
MAX_OUTER = 60           # Gauss-Newton steps per target
MAX_INNER = 25           # Newton steps of one equilibrium at given tensions
LIMIT_WEIGHT = 1e3       # weight of a displacement-limit row against the tip rows (mm/mm)
LAMBDA0 = 1e-6           # first Levenberg-Marquardt damping, relative to the diagonal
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
    last: _Point | None = field(default=None, repr=False)  # its last iterate (tendon state,
    # backbone), to go on from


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
    cold = np.clip(t @ (st.torque * chain.compliance), -chain.bend_limit, chain.bend_limit)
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
                 allowed: Mask, d_max: Array, d_min: Array, tol_mm: float = TIP_TOL_MM,
                 warm: InverseState | None = None, scale: Array | None = None
                 ) -> InverseState:
    """Tensions that put the tip of ``chain`` at ``target`` (mm, base frame), from the
    start ``t0``/``q0`` (a nearby solution, or zeros). ``allowed`` (m,) bool: the tendons
    driven (the others stay slack); ``d_max``/``d_min`` (m,): the displacement range of each
    driven tendon (mm; +-inf for none). ``tol_mm``: the tip error (and the equilibrium
    residual as a tip distance) at which the target is met. ``warm``: the solution this
    start is (same chain and friction directions), whose last iterate is then not
    evaluated again. ``scale``: ``tension_scale_for_stop`` of this chain and friction, if
    the caller keeps it.

    One Newton system in (q, t): the equilibrium rows are not solved to the end between
    steps but linearized with the tip, ``dq = a + B dt`` (``a`` the equilibrium correction,
    ``B = dq/dt``), so a step costs one evaluation of the fast solver's system. The merit
    adds the equilibrium residual, as a tip distance (rad times the robot's length). Each
    step either drifts toward less tension on the target (``_Search.drift``) or moves
    toward it (``_Search.toward``); the answer is then balanced (``_Search.polish``)."""
    search = _Search(chain, np.asarray(target, dtype=float), gamma, allowed, d_max, d_min,
                     tol_mm, tension_scale_for_stop(chain, gamma) if scale is None else scale)
    here = search.start(t0, q0, warm)
    lam, it = LAMBDA0, 0
    clamped = np.zeros(chain.n_tendons, dtype=bool)
    drifting, drifts = True, 0
    linear: tuple[_Point, Array, Array] | None = None
    while it < MAX_OUTER:
        it += 1
        done = search.met(here)
        if done and drifting and linear is not None:
            drifting = search.drift_gains(here, linear[2])
        if done and not drifting:
            break  # on the target, in equilibrium, every held tendon at its limit
        if linear is None or linear[0] is not here:
            linear = (here, *_linearize(here, search.n2))
        step = search.linear_step(here, linear[1], linear[2])
        if drifting and done and here.err < DRIFT_FROM_MM and not step.held.any():
            if drifts < MAX_DRIFT and search.drift_gains(here, linear[2]):
                drifts += 1
                moved, clamped = search.drift(here, step)
            else:
                moved = None
            if moved is None:
                drifting = False  # no more to gain: the least tension near here
            else:
                here = moved
            continue
        trial, lam, clamped = search.toward(here, step, lam)
        if trial is None:
            break
        here = trial
    here = search.polish(here)
    at_limit = allowed & ((here.d > d_max - 1e-6) | (here.d < d_min + 1e-6))
    return InverseState(t=here.t, q=here.q, displacement=here.d, tip=here.tip,
                        error_mm=here.err, iterations=it, clamped=clamped,
                        at_limit=at_limit, converged=here.balance * search.length < tol_mm,
                        last=here)


@dataclass(frozen=True)
class _Step:
    """The linearization of one iterate for a step: ``a``/``B`` (dq = a + B dt), the tip's
    Jacobian in tensions ``G`` and its linear miss ``r`` after dq = a, d(displacement)/dt,
    the linearized displacements and the tendons at their upper / lower limit."""

    a: Array
    B: Array
    G: Array
    r: Array
    dd_dt: Array
    d_lin: Array
    high: Mask
    low: Mask

    @property
    def held(self) -> Mask:
        return self.high | self.low


@dataclass
class _Search:
    """One target's search (``solve_target``): the chain, the target and bounds, and the
    named steps of the iteration."""

    chain: Chain
    target: Array
    gamma: Array
    allowed: Mask
    d_max: Array
    d_min: Array
    tol_mm: float
    scale: Array

    def __post_init__(self) -> None:
        self.c = self.chain.tendon_stretch
        self.n2, self.m = 2 * self.chain.n_joints, self.chain.n_tendons
        self.lim = self.chain.bend_limit
        self.zero = np.zeros(self.m)
        self.length = float(np.sum(self.chain.link_lengths))

    def point(self, t: Array, q: Array) -> _Point:
        """The iterate at tensions t and angles q, scored for the target."""
        f, jac, st = newton_system(self.chain, q, t, self.zero, self.gamma)
        vertices, V = kinematics.backbone_and_tip_jacobian(q, self.chain.link_lengths)
        fq = f[:self.n2]
        return self.scored(_Point(t, q, fq, jac, st, vertices[-1], V,
                                  st.displacement + self.c * t, 0.0,
                                  float(np.abs(fq).max(initial=0.0)), 0.0, vertices))

    def scored(self, p: _Point) -> _Point:
        """``p`` with the tip error and merit for this target."""
        viol = np.where(self.allowed, np.maximum(np.maximum(p.d - self.d_max,
                                                            self.d_min - p.d), 0.0), 0.0)
        miss = self.target - p.tip
        p.err = math.sqrt(float(miss @ miss))
        p.merit = (p.err * p.err + float((LIMIT_WEIGHT * viol) @ (LIMIT_WEIGHT * viol))
                   + self.length * self.length * float(p.fq @ p.fq))
        return p

    def start(self, t0: Array, q0: Array, warm: InverseState | None) -> _Point:
        """The first iterate: the warm solution's last one, or t0/q0 (its equilibrium
        solved first when it is far from one)."""
        t = np.where(self.allowed, np.maximum(t0, 0.0), 0.0)
        if warm is not None and warm.last is not None and warm.last.t is warm.t:
            here = self.scored(replace(warm.last))
        else:
            here = self.point(t, np.clip(np.array(q0, dtype=float), -self.lim, self.lim))
        if here.balance * self.length > 1.0:
            q_eq, ok = equilibrium_at_tensions(self.chain, t, self.gamma, here.q)[:2]
            if ok:
                here = self.point(t, q_eq)
        return here

    def met(self, p: _Point) -> bool:
        """On the target and in equilibrium, to the tolerance."""
        return p.merit < self.tol_mm ** 2 and p.balance * self.length < self.tol_mm

    def drift_gains(self, here: _Point, B: Array) -> bool:
        """Whether drifting toward less tension would still gain (from the last
        linearization; false once the tensions are the least for the tip)."""
        x = least_tension_step(here.V @ B, np.zeros(3), here.t, self.allowed)[0]
        norm = float(here.t @ here.t)
        return norm - float(x @ x) > DRIFT_GAIN * norm

    def linear_step(self, here: _Point, a: Array, B: Array) -> _Step:
        G = here.V @ B
        dd_dt = here.st.grad @ B                     # d(displacement taken up)/dt
        dd_dt.flat[:: self.m + 1] += self.c
        return _Step(a, B, G, self.target - here.tip - here.V @ a, dd_dt,
                     here.d + here.st.grad @ a,
                     self.allowed & (here.d > self.d_max - 1e-9),
                     self.allowed & (here.d < self.d_min + 1e-9))

    def drift(self, here: _Point, step: _Step) -> tuple[_Point | None, Mask]:
        """On the target: one step along the solutions toward the least tension, which
        also takes back the tip error the last one left (the Levenberg-Marquardt steps take
        back what it leaves itself); None when no step of it keeps the tip near."""
        t = here.t
        norm = float(t @ t)
        x, clamped = least_tension_step(step.G, step.r, t, self.allowed)
        alpha = 1.0
        while alpha > 1e-3:
            tn = np.maximum(t + alpha * (x - t), 0.0)
            trial = self.point(tn, _advance(q=here.q, a=step.a, B=step.B, dt=tn - t,
                                            lim=self.lim))
            if trial.err < DRIFT_TOL_MM and float(tn @ tn) < norm:
                return trial, clamped
            alpha *= 0.5
        return None, clamped

    def toward(self, here: _Point, step: _Step, lam: float
               ) -> tuple[_Point | None, float, Mask]:
        """Toward the target: Levenberg-Marquardt in tensions scaled to their natural
        size, projected on t >= 0 (a tension at zero that the step would lower stays
        there), tendons at a displacement limit held there unless the step takes them back
        inside. The better iterate (None when none lowers the merit), the new damping and
        the tendons held at zero tension."""
        t, held, G, r = here.t, step.held, step.G, step.r
        if held.any():
            # a bound, not an equality: a tendon the step without the holds takes back
            # inside its range is let go
            As, gs = G * self.scale, (G * self.scale).T @ r
            free = self.allowed & ~((t <= 0) & (gs < 0))
            inward = step.dd_dt @ damped_step(As.T @ As, gs, free, lam, self.scale, step.B,
                                              self.lim, t)
            held = held & ~((step.high & (step.d_lin + inward < self.d_max))
                            | (step.low & (step.d_lin + inward > self.d_min)))
        if held.any():  # hold them at their limit: d_lin + dd/dt dt = limit
            bound = np.where(step.high, self.d_max, self.d_min)[held]
            A = np.vstack([G, LIMIT_WEIGHT * step.dd_dt[held]])
            res = np.concatenate([r, LIMIT_WEIGHT * (bound - step.d_lin[held])])
        else:
            A, res = G, r
        As = A * self.scale
        H, g = As.T @ As, As.T @ res
        free = self.allowed & ~((t <= 0) & (g < 0))
        clamped = self.allowed & ~free
        for k in range(16):
            dt = damped_step(H, g, free, lam, self.scale, step.B, self.lim, t)
            tn = np.where(self.allowed, np.maximum(t + dt, 0.0), 0.0)
            # the equilibrium correction is damped too once the step alone fails
            trial = self.point(tn, _advance(here.q, step.a * 0.5 ** max(k - 3, 0), step.B,
                                            tn - t, self.lim))
            if trial.merit < here.merit:
                return trial, max(lam / 3.0, 1e-9), clamped
            lam = max(lam * 10.0, 1e-4)
        return None, lam, clamped

    def polish(self, here: _Point) -> _Point:
        """The joints balanced exactly at the tensions found (Newton on q alone)."""
        for _ in range(3):
            if here.balance < POLISH_RAD:
                break
            J = here.jac()[:self.n2, :self.n2]
            _, _, a, info = gesv(J, -here.fq)
            if info != 0 or not np.isfinite(a).all():
                break
            polished = self.point(here.t, _advance(here.q, a, np.zeros((self.n2, 0)),
                                                   np.zeros(0), self.lim))
            if polished.balance >= here.balance:
                break
            here = polished
        return here


@dataclass
class _Point:
    """One iterate of ``solve_target``: tensions, angles, the equilibrium rows' residual
    and deferred Jacobian, the tendon state, the tip and its Jacobian, displacements, tip
    error, largest equilibrium residual, merit."""

    t: Array
    q: Array
    fq: Array
    jac: Any
    st: TendonState
    tip: Array
    V: Array
    d: Array
    err: float
    balance: float
    merit: float
    backbone: Array | None = None


def _linearize(p: _Point, n2: int) -> tuple[Array, Array]:
    """The equilibrium rows linearized at ``p``: dq = a + B dt, with ``a`` the Newton
    correction of the angles and ``B`` = dq/dt (implicit function theorem)."""
    J = p.jac()
    rhs = np.empty((n2, J.shape[1] - n2 + 1))
    rhs[:, 0] = -p.fq
    rhs[:, 1:] = -J[:n2, n2:]
    _, _, sol, info = gesv(J[:n2, :n2], rhs)
    if info != 0 or not np.isfinite(sol).all():
        sol = np.linalg.lstsq(J[:n2, :n2], rhs, rcond=None)[0]
    return sol[:, 0], sol[:, 1:]


def _advance(q: Array, a: Array, B: Array, dt: Array, lim: float) -> Array:
    """The angles after a step: q + a + B dt, within the stops; the correction ``a`` is
    shortened so that no joint turns by more than the bend limit at once."""
    dq = a + B @ dt
    biggest = float(np.abs(dq).max(initial=0.0))
    if biggest > 2 * lim:
        dq *= 2 * lim / biggest
    return np.minimum(np.maximum(q + dq, -lim), lim)


def damped_step(H: Array, g: Array, free: Mask, lam: float, scale: Array, dq_dt: Array,
                bend_limit: float, t: Array | None = None) -> Array:
    """One Levenberg-Marquardt step in tensions scaled by ``scale`` (``H``, ``g``: the
    scaled Gauss-Newton matrix and gradient), on the ``free`` tensions only, damped by
    ``lam`` relative to H's diagonal; shortened so that no joint is predicted to turn by
    more than ``TRUST_RAD`` of its range. With the tensions ``t``, a tension the step would
    take below zero is set to zero and the others solved again with it fixed there (a step
    clipped afterwards would not be a Newton step on the tendons that stay taut)."""
    m = len(g)
    du = np.zeros(m)
    fixed = np.zeros(m, dtype=bool)
    for _ in range(m + 1):
        solve = free & ~fixed
        if not solve.any():
            break
        Hf = H[solve][:, solve]
        damped = Hf.copy()
        damped.flat[:: len(Hf) + 1] += lam * np.trace(Hf) / len(Hf) + 1e-30
        rhs = g[solve] - H[solve][:, fixed] @ du[fixed] if fixed.any() else g[solve]
        try:
            du[solve] = np.linalg.solve(damped, rhs)
        except np.linalg.LinAlgError:
            du[solve] = np.linalg.lstsq(damped, rhs, rcond=None)[0]
        if t is None:
            break
        below = solve & (t + scale * du < 0)
        if not below.any():
            break
        fixed |= below
        du[below] = -t[below] / scale[below]
    step = scale * du
    turn = float(np.abs(dq_dt @ step).max(initial=0.0))
    if turn > TRUST_RAD * bend_limit:
        step *= TRUST_RAD * bend_limit / turn
    return step


def tension_scale_for_stop(chain: Chain, gamma: Array) -> Array:
    """Per tendon, the tension (scale) that alone would bend the most-loaded joint axis of
    the straight robot to its stop: the natural size of a tension sample (m,)."""
    st = chain.state(np.zeros(2 * chain.n_joints), gamma, jacobian=False)
    lever = np.abs(st.torque * chain.compliance).max(axis=1)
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
            step = damped_step(H, g, free, lam, scale, dq_dt, chain.bend_limit, t)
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


def random_shapes(chain: Chain, driven: Mask, count: int, rng: np.random.Generator
            ) -> Iterator[tuple[Array, Array, Array, Array, bool]]:
    """``count`` random shapes the driven tendons can hold (see ``ujtool.shapes.workspace``): yields
    (tensions, joint angles, tip, displacement taken up, converged); the first is the
    straight robot."""
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    gamma = np.ones(m)
    scale = 2.0 * tension_scale_for_stop(chain, gamma)
    active = (rng.random((count, m)) < 0.5) & driven
    idx = np.flatnonzero(driven)
    none = ~active.any(axis=1)
    active[none, idx[rng.integers(0, max(len(idx), 1), int(none.sum()))]] = True
    tensions = active * rng.random((count, m)) * scale
    tensions[0] = 0.0
    torque0 = chain.state(np.zeros(n2), gamma, jacobian=False).torque * chain.compliance
    for t in tensions:
        q0 = np.clip(t @ torque0, -chain.bend_limit, chain.bend_limit)
        q, ok, _, st = equilibrium_at_tensions(chain, t, gamma, q0)
        yield t, q, chain.tip(q), st.displacement + chain.tendon_stretch * t, ok


def sample_shapes(chain: Chain, driven: Mask, count: int, rng: np.random.Generator
                  ) -> tuple[Array, Array, Array]:
    """Tensions (k, m), joint angles (k, 2n) and tips (k, 3) of ``count`` random shapes
    (the converged ones)."""
    rows = [(t, q, tip) for t, q, tip, _, ok in random_shapes(chain, driven, count, rng) if ok]
    t, q, tip = (np.array(col) for col in zip(*rows, strict=True))
    return t, q, tip
