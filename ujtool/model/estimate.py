"""The shape estimate: ``solve`` runs the chosen solver and, when the fast one fails,
rescues the answer: the equilibrium searched in tension space (the inverse's kernels), or
the closest feasible shape of a command beyond the joint limits."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .chain import Array, Chain, Equilibrium, as_vector
from .inverse import solve_displacements
from .solve import SOLVERS, Solver, result, solve_fast, solve_paper


def solve(chain: Chain, commanded: ArrayLike, gamma: ArrayLike | None = None,
          solver: Solver = "fast", precision: float = 1e-9, **kwargs: object) -> Equilibrium:
    """Estimate the shape for commanded displacements (mm); see ``solve_fast``/``solve_paper``.

    When the displacements cannot all be reached (joint limits, or tendons held against
    the pull) the ``fast`` result is the closest feasible shape (every commanded pull scaled
    back until it is reachable); ``paper`` returns SLSQP's closest point. ``feasible`` is
    False in both cases. ``precision``: how closely (as a share of the pulls) the closest
    feasible shape is searched.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver must be 'fast' or 'paper', got {solver!r}")
    if solver == "paper":
        # SLSQP already returns the closest point it reaches within the bounds.
        return solve_paper(chain, commanded, gamma, **kwargs)  # type: ignore[arg-type]
    eq = solve_fast(chain, commanded, gamma, **kwargs)  # type: ignore[arg-type]
    if eq.feasible and eq.converged:
        return eq
    return rescue(chain, commanded, gamma, eq, precision=precision)


def rescue(chain: Chain, commanded: ArrayLike, gamma: ArrayLike | None, failed: Equilibrium,
           *, precision: float = 1e-9, by_tensions: bool = True) -> Equilibrium:
    """The shape of a command the fast solver failed on (``failed``): the equilibrium
    searched in tension space from the straight robot (``by_tensions``), else the
    continuation of the pull from zero, which ends on the command when it is reachable and
    at the closest feasible shape when it is not. A caller that has already tried the fast
    solver from nearby shapes (a calibration following its recorded sequence) leaves the
    tension-space search out: it then almost never finds what the continuation does not."""
    cmd = np.asarray(commanded, dtype=float)
    if by_tensions:
        rescued = _by_tensions(chain, cmd, gamma)
        if rescued is not None:
            return rescued
    return _closest_feasible(chain, cmd, gamma, solve_fast, failed, precision)


def _by_tensions(chain: Chain, commanded: Array, gamma: ArrayLike | None
                 ) -> Equilibrium | None:
    """The equilibrium searched in tension space (``inverse.solve_displacements``) when the
    Newton iteration on (q, t) fails, from the straight robot; None unless it meets every
    command to 1e-7 mm."""
    m, n2 = chain.n_tendons, 2 * chain.n_joints
    cmd = as_vector(commanded, m, 0.0)
    g = as_vector(gamma, m, 1.0)
    t, q, residual, it, ok = solve_displacements(chain, cmd, g, np.zeros(m), np.zeros(n2))
    if not ok or residual > 1e-7:
        return None
    st = chain.state(q, g, jacobian=False)
    eq = result(chain, q, t, st, cmd, g, True, "fast", it, residual)
    return eq if eq.feasible else None


def _closest_feasible(chain: Chain, commanded: Array, gamma: ArrayLike | None,
                      fn: object, failed: Equilibrium, precision: float = 1e-9) -> Equilibrium:
    lo, hi, best = 0.0, 1.0, None
    pulls = np.maximum(commanded, 0.0)
    base = np.minimum(commanded, 0.0)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        eq = fn(chain, base + mid * pulls, gamma, max_iter=25, previous=best)  # type: ignore
        if eq.feasible and eq.converged:
            lo, best = mid, eq
        else:
            hi = mid
        if hi - lo < precision:
            break
    if best is not None and lo > 1.0 - max(1e-6, 2 * precision):
        # The whole command is reachable: only the cold start failed, which the
        # continuation up to it has now warm-started.
        full = fn(chain, commanded, gamma, previous=best)  # type: ignore[operator]
        if full.feasible and full.converged:
            return full
    if best is None:  # nothing of the pull is reachable: the robot stays as without it
        best = fn(chain, base, gamma)  # type: ignore[operator]
        if not best.converged:
            return failed
    best.feasible = False
    best.solved_for = best.commanded
    best.commanded = commanded
    return best
