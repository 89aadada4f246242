"""External loads on the chain (the ``gravity`` and ``payload`` effects): constant
world-frame forces at the link centres and the tip, their generalized joint torques and
the closed-form Jacobian of those torques. Loads are per joint stiffness (rad/mm): a weight
W in N over a stiffness k in N mm/rad is ``W / k``."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .compiled import load_torques_single
from .kinematics import cross, joint_axes, joint_torques, link_frames

if TYPE_CHECKING:
    from .chain import Chain

Array = NDArray[Any]


def load_torques(chain: Chain, qs: Array) -> Array:
    """Generalized torques of the external loads for a batch of states (B, 2n) -> (B, 2n)."""
    lengths: Array = np.asarray(chain.link_lengths, dtype=np.float64)
    B, n = qs.shape[0], len(lengths)
    if B == 1:  # one state (every Newton step): the lean single-state kinematics
        frames, origins = (a[None] for a in link_frames(qs[0], lengths))
    else:
        frames, origins = link_frames(qs, lengths)
    per_link = np.zeros((B, n, 3))
    per_force = np.zeros((B, n, 3))
    weight = chain.link_weight
    if weight is not None:
        centres = origins[:, :-1] + 0.5 * frames[:, :, :, 2] * lengths[None, :, None]
        per_link += cross(centres, weight)
        per_force += weight
    tip = chain.tip_force
    if tip is not None:
        per_link[:, -1] += cross(origins[:, -1], tip)
        per_force[:, -1] += tip
    moment = (np.cumsum(per_link[:, ::-1], axis=1)[:, ::-1]
              - cross(origins[:, :-1], np.cumsum(per_force[:, ::-1], axis=1)[:, ::-1]))
    return joint_torques(moment, qs, frames)


def external_torque(chain: Chain, q: Array) -> tuple[Array, Callable[[], Array]]:
    """Generalized torques (2n,) of the link weights and tip force (rad, per stiffness), and
    a deferred analytic Jacobian d/dq (see ``load_jacobian``); one state, compiled
    (``ujtool.model.compiled.load_torques_single``; ``load_torques`` is the batch form)."""
    q = np.ascontiguousarray(q, dtype=float)
    zero = np.zeros(3)
    weight = zero if chain.link_weight is None else np.asarray(chain.link_weight, float)
    tip = zero if chain.tip_force is None else np.asarray(chain.tip_force, float)
    torque = load_torques_single(q, np.asarray(chain.link_lengths, dtype=float), weight, tip)
    return torque, lambda: load_jacobian(chain, q)


@lru_cache(maxsize=8)
def _upper(size: int) -> Array:
    """Mask of the upper triangle with its diagonal (u <= v), (size, size)."""
    return np.triu(np.ones((size, size), dtype=bool))


def load_jacobian(chain: Chain, q: Array) -> Array:
    """d(generalized load torques)/dq (2n, 2n), in closed form.

    The loads are constant world-frame forces f_i at points c_i (link centres, the tip), so
    ``tau_j = sum_i f_i . dc_i/dq_j`` (the Jacobian transpose) and its derivative is
    ``sum_i f_i . d2c_i/dq_l dq_j``. For a serial chain with axis a_j through p_j,
    ``d2c/dq_l dq_j = a_u x (a_v x (c - p_v))`` with u the proximal and v the distal axis of
    the two (the distal axis turns with the proximal one; both of a joint's axes pass
    through its centre, the second turning with the first), which makes the matrix
    symmetric. Expanding the double cross product, the sum over the points distal to v
    needs only suffix sums of f, f c' and f . c: three (2n x 3)(3 x 2n) products instead of
    4n more kinematic passes.
    """
    lengths: Array = np.asarray(chain.link_lengths, dtype=float)
    n = len(lengths)
    frames, origins = link_frames(q, lengths)
    forces = np.zeros((n, 3))         # per link (the tip force rides on link n)
    points_f = np.zeros((n, 3, 3))    # sum f c' per link
    f_dot_c = np.zeros(n)
    weight = chain.link_weight
    if weight is not None:
        w = np.asarray(weight, dtype=float)
        centres = origins[:-1] + 0.5 * frames[:, :, 2] * lengths[:, None]
        forces += w
        points_f += w[None, :, None] * centres[:, None, :]
        f_dot_c += centres @ w
    tip = chain.tip_force
    if tip is not None:
        f = np.asarray(tip, dtype=float)
        forces[-1] += f
        points_f[-1] += np.outer(f, origins[-1])
        f_dot_c[-1] += f @ origins[-1]
    # suffix sums: everything on links k..n (distal to joint k, 0-based)
    S_f = np.cumsum(forces[::-1], axis=0)[::-1]
    S_fc = np.cumsum(points_f[::-1], axis=0)[::-1]
    S_fdc = np.cumsum(f_dot_c[::-1])[::-1]
    axis_a, axis_b = joint_axes(q, frames)
    axes = np.empty((2 * n, 3))
    axes[0::2], axes[1::2] = axis_a, axis_b
    k = np.repeat(np.arange(n), 2)   # axis v belongs to joint k[v]: links k..n are distal
    p = origins[:-1][k]              # (2n, 3) the centre each axis passes through
    # For the pair (u proximal, v distal), with the suffix sums taken from v's joint:
    # sum_i f_i . (a_u x (a_v x (c_i - p_v)))
    #   = a_u . (S_fc' a_v) - (S_f . a_v)(a_u . p_v) - (a_u . a_v)(S_fdc - S_f . p_v)
    X = np.einsum("vji,vj->vi", S_fc[k], axes)           # S_fc' a_v: (2n, 3)
    along = np.einsum("vi,vi->v", S_f[k], axes)           # S_f . a_v
    rest = S_fdc[k] - np.einsum("vi,vi->v", S_f[k], p)    # S_fdc - S_f . p_v
    upper = axes @ X.T - (axes @ p.T) * along - (axes @ axes.T) * rest  # valid for u <= v
    return np.where(_upper(2 * n), upper, upper.T)
