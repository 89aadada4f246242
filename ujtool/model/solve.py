"""The two estimators of the base model (SPEC section 3): ``paper`` and ``fast``.

Both solve the same physics: joint angles proportional to the generalized torques of the
tendons (uniform stiffness, tensions scaled per tendon), tendon displacements met by the
taut tendons, slack tendons carrying no tension, joint limits as mechanical stops
(tensions as tension scales: ``ujtool.model.chain``). ``ujtool.model.estimate.solve`` picks
one and rescues the fast one where it fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .chain import Chain, Equilibrium, Factors, as_vector, gesv, getrs
from .loads import external_torque
from .tendons import TendonState, tendon_state

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)
Solver = Literal["fast", "paper"]
SOLVERS: tuple[Solver, ...] = ("fast", "paper")


def nnls(a: Array, b: Array) -> Array:
    """Non-negative least squares, ``min |a x - b|`` over ``x >= 0`` (Lawson and Hanson's
    active set), for the tiny (m x m, m the tendons) systems of the initial guess.

    Written here rather than taken from scipy.optimize because importing that package
    costs a single ``ujtool estimate`` call about 0.12 s; tests check it against
    ``scipy.optimize.nnls``.
    """
    m, n = a.shape
    x = np.zeros(n)
    passive = np.zeros(n, dtype=bool)
    tol = 10 * np.finfo(float).eps * max(m, n) * max(float(np.abs(a).sum(axis=0).max()), 1.0)
    w = a.T @ (b - a @ x)
    for _ in range(3 * n + 1):
        if passive.all() or np.where(passive, -np.inf, w).max() <= tol:
            break
        passive[int(np.argmax(np.where(passive, -np.inf, w)))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(a[:, passive], b, rcond=None)[0]
            if np.all(z[passive] > tol):
                break
            blocking = passive & (z <= tol)
            step = float(np.min(x[blocking] / (x[blocking] - z[blocking])))
            x = x + step * (z - x)
            passive &= x > tol
            x[~passive] = 0.0
        x = z
        w = a.T @ (b - a @ x)
    return x


def initial_guess(chain: Chain, commanded: Array, gamma: Array) -> tuple[Array, Array]:
    """Linearized equilibrium at the straight robot: ``q = sum t_i tau_i(0)`` with
    ``t >= 0`` from non-negative least squares on ``d_j = grad d_j(0) . q``."""
    st = chain.state(np.zeros(2 * chain.n_joints), gamma, jacobian=False)
    torque = st.torque * chain.compliance
    # (m, m): d_j + stretch_j t_j per unit t_i (pretensioned antagonists are taut at q = 0
    # only through their stretch, which the diagonal holds)
    gram = st.grad @ torque.T + np.diag(chain.tendon_stretch)
    rest = 0.0 if chain.rest_angles is None else chain.rest_angles
    if not np.any(commanded > 0):
        return np.clip(np.zeros(2 * chain.n_joints) + rest, -chain.bend_limit,
                       chain.bend_limit), np.zeros(chain.n_tendons)
    t = nnls(gram, np.where(np.isfinite(commanded), np.maximum(commanded, 0.0), 0.0))
    q = np.clip(t @ torque + rest, -chain.bend_limit, chain.bend_limit)
    return q, t


# -- fast: semismooth Newton on the square system ---------------------------------------

def solve_fast(chain: Chain, commanded: ArrayLike, gamma: ArrayLike | None = None,
               q0: ArrayLike | None = None, t0: ArrayLike | None = None,
               tol: float = 1e-11, max_iter: int = 60,
               previous: Equilibrium | None = None,
               history: Array | None = None) -> Equilibrium:
    """Equilibrium as a square nonsmooth system solved by Newton's method.

    Unknowns x = [q (2n), t (m)]. Equations:
    ``q - clip(C (sum_i t_i tau_i(q)) + rest, +-limit) = 0`` (stops as a clip; C the
    compliance, rest the unloaded joint angles, zero unless a ``rest_bend`` says)
    and per tendon ``mid(sigma t, d(q) - d_cmd + stretch t, sigma (t - t_max)) = 0``
    (slack complementarity, plus an upper bound that flags unreachable pulls).

    ``previous``: an estimate for nearby displacements; its solution and last Newton matrix
    (factorized) give a first-order (continuation) prediction, so one Newton step usually
    suffices. ``history``: the joint angles of the shape before in a sequence, where joints
    with Coulomb friction stick (``newton_system``); None: frictionless joints.
    """
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    commanded = as_vector(commanded, m, 0.0)
    gamma = as_vector(gamma, m, 1.0)
    if previous is not None:
        q, t = _predict(previous, commanded, n2)
    elif q0 is None or t0 is None:
        q, t = initial_guess(chain, commanded, gamma)
    else:
        q, t = np.array(q0, dtype=float), np.maximum(np.array(t0, dtype=float), 0.0)
    _, rho, _ = chain.scales
    lim = chain.bend_limit
    weights = chain.residual_weights
    jac: Array | None = None
    lu: Factors | None = None

    f, J, st = newton_system(chain, q, t, commanded, gamma, history)
    err = np.abs(weights * f)
    merit = 0.5 * float(err @ err)
    worst = float(err.max())
    it = stalls = 0
    while worst >= tol and it < max_iter:
        it += 1
        jac = J()
        step, lu = _newton_step(jac, f)
        if _quadratic_finish(worst, step, rho, J):
            # Deep in Newton's quadratic basin with a tiny step and no switch within reach:
            # the residual after it is O(|step|^2), below the tolerance; update the outputs
            # to first order instead of paying one more evaluation.
            q, t = q + step[:n2], np.maximum(t + step[n2:], 0.0)
            st = TendonState(st.displacement + st.grad @ step[:n2], st.grad,
                             st.crossing_tension, st.torque)
            worst = 0.0
            break
        # A joint never needs to move more than its whole range in one step.
        biggest = float(np.abs(step[:n2]).max(initial=0.0))
        alpha = min(1.0, 2 * lim / biggest) if biggest > 0 else 1.0
        while True:  # backtracking on the merit; the Jacobian at the trial point is reused
            qn, tn = q + alpha * step[:n2], np.maximum(t + alpha * step[n2:], 0.0)
            fn, Jn, stn = newton_system(chain, qn, tn, commanded, gamma, history)
            errn = np.abs(weights * fn)
            with np.errstate(over="ignore"):  # a wild trial step: an infinite merit, halved
                mn = 0.5 * float(errn @ errn)
            if mn <= (1 - 1e-4 * alpha) * merit or alpha < 1e-6:
                break
            alpha *= 0.5
        stalled = mn > 0.999 * merit
        q, t, f, J, st, merit = qn, tn, fn, Jn, stn, mn
        worst = float(errn.max())
        # No progress twice in a row: an unreachable command (the caller then searches the
        # closest reachable one) rather than a slow approach; stop instead of iterating on.
        stalls = stalls + 1 if stalled else 0
        if stalls >= 3:
            break
    eq = result(chain, q, t, st, commanded, gamma, worst < 1e3 * tol, "fast", it, worst)
    eq.jacobian, eq.lu, eq.history = jac, lu, history
    return eq


def _newton_step(jac: Array, f: Array) -> tuple[Array, Factors | None]:
    """Solve ``jac step = -f``; with the LU factors, or None when jac is singular (then the
    least-squares step)."""
    lu, piv, step, info = gesv(jac, -f)
    if info == 0 and np.isfinite(step).all():
        return step, (lu, piv)
    return np.linalg.lstsq(jac, -f, rcond=None)[0], None


def newton_system(chain: Chain, q: Array, t: Array, commanded: Array, gamma: Array,
                  history: Array | None = None
                  ) -> tuple[Array, Callable[[], Array], TendonState]:
    """Residual F(q, t) of the fast formulation and a deferred Jacobian dF/d(q, t).

    ``history``: the joint angles of the shape before (a sequence's), which joints with
    Coulomb friction (``chain.joint_friction``) stick at: a joint stays there while its
    load keeps within the friction angle W of it, ``mid(u - W, history, u + W)``, and
    follows its load W behind once pushed beyond (u = C load + rest)."""
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    sigma, _, t_max = chain.scales
    comp, lim, c = chain.compliance, chain.bend_limit, chain.tendon_stretch
    st = tendon_state(chain.tendons, q, chain.friction, gamma, jacobian=False)
    load = t @ st.torque
    if chain.loaded:
        ext, ext_jac = external_torque(chain, q)
        load = load + ext
    torque = comp * load
    if chain.rest_angles is not None:  # q - rest = C load: the rest shape, unloaded
        torque = torque + chain.rest_angles
    sticking = None
    friction = history is not None and chain.joint_friction > 0
    if friction:
        assert history is not None
        lag = comp * chain.joint_friction
        held = np.minimum(np.maximum(history, torque - lag), torque + lag)
        moving = (history < torque - lag) | (history > torque + lag)
        stick_margin = float(np.minimum(np.abs(history - torque + lag),
                                        np.abs(history - torque - lag)).min(initial=np.inf))
        torque = held
    size = np.abs(torque)
    free = size < lim
    if friction:
        sticking = free & ~moving
        free = free & moving
    f = np.empty(n2 + m)
    np.subtract(q, np.minimum(np.maximum(torque, -lim), lim), out=f[:n2])
    gap = st.displacement - commanded + c * t
    lower, upper = sigma * t, sigma * (t - t_max)  # upper <= lower
    taut = (gap <= lower) & (gap >= upper)
    np.minimum(np.maximum(gap, upper), lower, out=f[n2:])  # mid(lower, gap, upper)

    def jacobian() -> Array:  # deferred: not needed once converged
        N = n2 + m
        J = np.empty((N, N))
        diagonal = J.reshape(-1)[::N + 1]  # a view
        nfc = -(free * comp)[:, None]
        dload = st.torque_jacobian(t)
        if chain.loaded:
            dload = dload + ext_jac()
        np.multiply(nfc, dload, out=J[:n2, :n2])
        diagonal[:n2] += 1.0
        np.multiply(nfc, st.torque.T, out=J[:n2, n2:])
        np.multiply(taut[:, None], st.grad, out=J[n2:, :n2])
        J[n2:, n2:] = 0.0
        diagonal[n2:] = np.where(taut, c, sigma)
        return J

    jacobian.free = free  # type: ignore[attr-defined]
    jacobian.taut = taut  # type: ignore[attr-defined]
    jacobian.sticking = sticking  # type: ignore[attr-defined]
    # Distances to the switches of the nonsmooth system: a joint reaching (or leaving) its
    # stop or starting (or ceasing) to slip (rad), a tendon going slack or taut (mm).
    jacobian.margin = lambda: (  # type: ignore[attr-defined]
        float(min(np.minimum.reduce(np.abs(size - lim), initial=np.inf),
                  stick_margin if sticking is not None else np.inf)),
        float(np.minimum.reduce(np.minimum(np.abs(gap - lower), np.abs(gap - upper)),
                                initial=np.inf)))
    return f, jacobian, st


QUADRATIC_STEP = 3e-7   # rad (tension steps scaled to rad by the lever scale)
QUADRATIC_START = 1e-6  # residual below which the Newton step is in its quadratic basin
SWITCH_MARGIN = 1e-4    # rad from a stop, mm from a slack/taut switch


def _quadratic_finish(worst: float, step: Array, rho: Array,
                      jacobian: Callable[[], Array]) -> bool:
    """``worst``: the largest weighted residual before ``step``."""
    if worst >= QUADRATIC_START:
        return False
    n2 = len(step) - len(rho)
    size = max(np.abs(step[:n2]).max(initial=0.0), np.abs(step[n2:] * rho).max(initial=0.0))
    if size >= QUADRATIC_STEP:
        return False
    joint_margin, tendon_margin = jacobian.margin()  # type: ignore[attr-defined]
    return joint_margin > SWITCH_MARGIN and tendon_margin > SWITCH_MARGIN


def _predict(previous: Equilibrium, commanded: Array, n2: int) -> tuple[Array, Array]:
    """Euler predictor: J dx = d(commanded) on the taut rows (F_taut = d(q) - d_cmd + ...)."""
    q, t = previous.joint_angles.copy(), previous.tension_scale.copy()
    if previous.jacobian is None:
        return q, t
    both = np.isfinite(commanded) & np.isfinite(previous.commanded) & ~previous.slack
    rhs = np.zeros(n2 + len(commanded))
    delta = rhs[n2:]  # the change of command where both are finite, 0 elsewhere
    np.subtract(commanded, previous.commanded, out=delta, where=both)
    if not delta.any():
        return q, t
    if previous.lu is not None:
        dx, info = getrs(*previous.lu, rhs)
        if info != 0:
            return q, t
    else:
        try:
            dx = np.linalg.solve(previous.jacobian, rhs)
        except np.linalg.LinAlgError:
            return q, t
    if not np.isfinite(dx).all():
        return q, t
    lim = previous.chain.bend_limit
    return np.minimum(np.maximum(q + dx[:n2], -lim), lim), np.maximum(t + dx[n2:], 0.0)


def sensitivities(eq: Equilibrium, *, offsets: Array | None = None,
                  extra_stretch: Array | None = None, stiffness: Array | None = None,
                  loads: Array | None = None, rest: Array | None = None,
                  lag: bool = False, held: Array | None = None
                  ) -> tuple[Array, Array, Array]:
    """d(joint angles)/d(parameter) at a ``fast`` estimate by the implicit function theorem
    on the Newton system, ``J dx = -dF/dtheta``: one linear solve for every parameter, no
    new equilibrium.

    Always d/d(friction) and d/d(stretch), (2n,) each; and (2n, k) for further parameters
    given by how they enter (zero columns when none): ``offsets`` (m, k) d(command reaching
    tendon i)/dtheta (dead band, pretension), ``extra_stretch`` (m, k) d(compliance of
    tendon i)/dtheta, ``stiffness`` (n, k) d(log stiffness of joint j)/dtheta, ``loads``
    (2n, k) d(generalized load torques)/dtheta at this shape (gravity, payload: the torques
    of a unit load, the loads being linear in their size), ``rest`` (2n, k) d(rest
    angles)/dtheta (rest_bend), ``lag``: one last column d/d(joint friction angle, deg).

    With joint friction in a sequence (``eq.history``) a sticking joint stays where the
    shape before left it, so its derivatives are that shape's: ``held`` (2n, 2 + k), the
    previous shape's d(joint angles)/d(every column), carries them along the sequence (None:
    the history taken as fixed).
    """
    chain, q, t = eq.chain, eq.joint_angles, eq.tension_scale
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    at = eq.commanded if eq.solved_for is None else eq.solved_for
    _, jacobian, st = newton_system(chain, q, t, at, eq.gamma, eq.history)
    J = jacobian()
    free, comp = jacobian.free, chain.compliance  # type: ignore[attr-defined]
    taut = jacobian.taut & (t > 0)  # type: ignore[attr-defined]
    assert st.wrap is not None
    dtorque_dmu = (-eq.gamma[:, None] * st.wrap).repeat(2, axis=1) * st.torque  # (m, 2n)
    k = sum(0 if a is None else a.shape[1] for a in (offsets, extra_stretch, stiffness,
                                                     loads, rest)) + int(lag)
    rhs = np.zeros((n2 + m, 2 + k))
    rhs[:n2, 0] = free * comp * (t @ dtorque_dmu)
    rhs[n2:, 1] = -(taut * t * (chain.tendon_stretch > 0))
    col = 2
    if offsets is not None:  # F_i = d_i(q) - command_i + c_i t_i on taut rows
        rhs[n2:, col:col + offsets.shape[1]] = taut[:, None] * offsets
        col += offsets.shape[1]
    if extra_stretch is not None:
        rhs[n2:, col:col + extra_stretch.shape[1]] = -(taut * t)[:, None] * extra_stretch
        col += extra_stretch.shape[1]
    sticking = jacobian.sticking  # type: ignore[attr-defined]
    slipping_side = eq.history is not None and (lag or sticking is not None)
    if stiffness is not None or slipping_side:  # the joints' load, where it is needed
        load = t @ st.torque
        if chain.loaded:
            load = load + external_torque(chain, q)[0]
    side = np.zeros(n2)
    if slipping_side:
        # slipping: q = u + side C W, the joint W behind its load u
        u = comp * load + (0.0 if chain.rest_angles is None else chain.rest_angles)
        # +1: it came from above and lags there (pushed down), -1 from below; at W = 0
        # the side a friction would first hold it on
        side = np.sign(eq.history - u)
    if stiffness is not None:  # F_q = q - C load, dC/dtheta = -C dlog k/dtheta
        if sticking is not None:
            load = load + side * chain.joint_friction  # the friction scales with C too
        rhs[:n2, col:col + stiffness.shape[1]] = (-(free * comp * load)[:, None]
                                                  * np.repeat(stiffness, 2, axis=0))
        col += stiffness.shape[1]
    if loads is not None:  # F_q = q - C (t tau + load)
        rhs[:n2, col:col + loads.shape[1]] = (free * comp)[:, None] * loads
        col += loads.shape[1]
    if rest is not None:  # F_q = q - (C load + rest)
        rhs[:n2, col:col + rest.shape[1]] = free[:, None] * rest
        col += rest.shape[1]
    if lag:  # slipping: F_q = q - (u + side C W)
        rhs[:n2, col] = free * comp * side * (math.pi / 180.0)
    if sticking is not None and held is not None:  # F_q = q - history
        rhs[:n2][sticking] = held[sticking]
    _, _, dx, info = gesv(J, rhs)
    if info != 0 or not np.isfinite(dx).all():  # singular (e.g. on a switch): least squares
        dx = np.linalg.lstsq(J, rhs, rcond=None)[0]
    return dx[:n2, 0], dx[:n2, 1], dx[:n2, 2:]


def equilibrium_from(chain: Chain, q: Array, t: Array, commanded: Array, gamma: Array,
                     iterations: int = 0, state: TendonState | None = None,
                     backbone: Array | None = None) -> Equilibrium:
    """The ``Equilibrium`` of joint angles ``q`` and tensions ``t`` that balance (found by
    another iteration, e.g. the inverse's) for ``commanded`` displacements; ``state`` and
    ``backbone``: the tendon state and backbone at ``q`` if the caller has them."""
    st = chain.state(q, gamma, jacobian=False) if state is None else state
    eq = result(chain, q, t, st, commanded, gamma, True, "fast", iterations, 0.0)
    if backbone is not None and np.array_equal(eq.joint_angles, q):
        eq.__dict__["backbone"] = backbone  # the cached property, already known
    return eq


#: A tension whose own term in its tendon's residual (sigma t, weighted by 1/rho like the
#: residual) is below this is none: the Newton solve stops within 1e-11 of the equilibrium,
#: so a tendon that should be slack may come out carrying 1e-13 (and a joint turn of as
#: little), taut or slack by the last bits of a sum.
ZERO_TENSION = 1e-9


def result(chain: Chain, q: Array, t: Array, st: TendonState, commanded: Array,
            gamma: Array, converged: bool, solver: str, it: int, residual: float) -> Equilibrium:
    sigma, rho, t_max = chain.scales
    lim = chain.bend_limit
    q = np.minimum(np.maximum(q, -lim), lim)
    # Without this an unpulled tendon comes out taut at 1e-13 on one machine and slack at 0
    # on another, and what depends on it (the slack flags, a dead band's sensitivity) with
    # it: the docs' dead band had screened at 4.2e3 on one and 4.5e3 on the other.
    slack = sigma * t / rho <= ZERO_TENSION
    t = np.where(slack, 0.0, t)
    reached = commanded - chain.tendon_stretch * t
    saturated = t >= 0.999 * t_max
    # A pull beyond the limits leaves the tendon short of its command (or at t_max).
    short = st.displacement < reached - 1e-6
    feasible = not (saturated | short).any()
    return Equilibrium(q, t, slack, st.displacement, commanded, gamma,
                       bool(converged), feasible, solver, it, chain, residual)


# -- paper: normalized moments vs normalized angles, SLSQP ------------------------------

#: The smallest pull the paper solver bends the robot for (mm); below it, straight.
PAPER_PULL_MM = 1e-6


def solve_paper(chain: Chain, commanded: ArrayLike, gamma: ArrayLike | None = None,
                q0: ArrayLike | None = None, max_iter: int = 200) -> Equilibrium:
    """The published formulation: minimize ``|m/|m| - q/|q||^2`` with SLSQP.

    Variables: joint angles and, for the second and later taut tendons, their tension
    relative to the first (>= 0); equality constraints: the taut tendons' displacements;
    bounds: the joint limits. Gradients by finite differences (scipy's default), as a
    straightforward implementation of the paper would have them. Which tendons are taut is
    found by an outer active-set loop: a slack tendon whose path would exceed its free length
    joins, a taut one whose relative tension falls to zero with the cost above tolerance
    leaves.
    """
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    commanded = as_vector(commanded, m, 0.0)
    gamma = as_vector(gamma, m, 1.0)
    comp, c = chain.compliance, chain.tendon_stretch
    guess_q, guess_t = initial_guess(chain, commanded, gamma)
    if q0 is not None:
        guess_q = np.asarray(q0, dtype=float)
    # A pull below a micrometre moves nothing any instrument sees, and the normalized
    # formulation has no direction at q = 0: the straight robot is its answer.
    active = [i for i in range(m) if commanded[i] > PAPER_PULL_MM]
    if not active:
        q = np.zeros(n2)
        st = chain.state(q, gamma, jacobian=False)
        return result(chain, q, np.zeros(m), st, commanded, gamma, True, "paper", 0, 0.0)
    tried: set[tuple[int, ...]] = set()
    total_iter = 0
    while True:
        ref = max(active, key=lambda i: (guess_t[i], commanded[i]))
        others = [i for i in active if i != ref]
        q, rel, cost, nit = _slsqp(chain, commanded, gamma, ref, others, guess_q,
                                   guess_t, max_iter)
        total_iter += nit
        tried.add(tuple(sorted(active)))
        st = chain.state(q, gamma, jacobian=False)
        moment = comp * (st.torque[ref] + rel @ st.torque[others]) if others else \
            comp * st.torque[ref]
        scale = float(np.linalg.norm(q)) / max(float(np.linalg.norm(moment)), 1e-300)
        t = np.zeros(m)
        t[ref] = scale
        t[others] = rel * scale
        violated = [i for i in range(m) if i not in active
                    and st.displacement[i] < commanded[i] - c[i] * t[i] - 1e-7]
        dropped = [i for j, i in enumerate(others) if rel[j] < 1e-9 and cost > 1e-10]
        change = None
        if violated:
            worst = min(violated, key=lambda i: st.displacement[i] - commanded[i])
            change = sorted(active + [worst])
        elif dropped:
            change = sorted(set(active) - {dropped[0]})
        if change is None or tuple(change) in tried:
            break
        active, guess_q = change, q
        guess_t = np.maximum(t, guess_t)
    return result(chain, q, t, st, commanded, gamma, cost < 1e-8, "paper", total_iter,
                   float(np.sqrt(cost)))


def _slsqp(chain: Chain, commanded: Array, gamma: Array, ref: int, others: list[int],
           q0: Array, t0: Array, max_iter: int) -> tuple[Array, Array, float, int]:
    n2 = 2 * chain.n_joints
    lim, comp = chain.bend_limit, chain.compliance
    taut = [ref] + others
    c = chain.tendon_stretch[taut]

    def split(z: Array) -> tuple[Array, Array]:
        return z[:n2], z[n2:]

    def moments(z: Array) -> tuple[Array, Array, TendonState]:
        q, rel = split(z)
        st = chain.state(q, gamma, jacobian=False)
        mom = comp * (st.torque[ref] + (rel @ st.torque[others] if others else 0.0))
        return q, mom, st

    def cost(z: Array) -> float:
        q, mom, _ = moments(z)
        nq, nm = np.linalg.norm(q), np.linalg.norm(mom)
        if nq < 1e-300 or nm < 1e-300:
            return 4.0
        return float(np.sum((mom / nm - q / nq) ** 2))

    def equality(z: Array) -> Array:
        q, mom, st = moments(z)
        scale = float(np.linalg.norm(q)) / max(float(np.linalg.norm(mom)), 1e-300)
        rel = np.concatenate([[1.0], split(z)[1]])
        return st.displacement[taut] - commanded[taut] + c * scale * rel  # c per taut tendon

    t_ref = max(t0[ref], 1e-12)
    q_init = np.array(q0, dtype=float)
    if np.linalg.norm(q_init) < 1e-12:
        q_init = 1e-4 * comp * chain.state(np.zeros(n2), gamma, False).torque[ref]
    # Conditioning only: SLSQP works on q / q_scale so that tiny bends (|q| near its
    # finite-difference step) are as well resolved as large ones.
    q_scale = max(float(np.abs(q_init).max()), 1e-300)
    z0 = np.concatenate([q_init / q_scale, np.maximum(t0[others] / t_ref, 0.0)])

    def unscale(z: Array) -> Array:
        return np.concatenate([z[:n2] * q_scale, z[n2:]])

    from scipy.optimize import minimize  # only the published solver needs scipy.optimize

    bounds = [(-lim / q_scale, lim / q_scale)] * n2 + [(0.0, None)] * len(others)
    res = minimize(lambda z: cost(unscale(z)), z0, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": lambda z: equality(unscale(z))}],
                   options={"maxiter": max_iter, "ftol": 1e-13})
    q, rel = split(unscale(res.x))
    return np.clip(q, -lim, lim), np.maximum(rel, 0.0), float(res.fun), int(res.nit)
