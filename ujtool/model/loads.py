"""External loads on the chain (the ``gravity`` and ``payload`` effects): constant
world-frame forces at the link centres and the tip, their generalized joint torques and
the closed-form Jacobian of those torques. Loads are per joint stiffness (rad/mm): a weight
W in N over a stiffness k in N mm/rad is ``W / k``."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .compiled import load_jacobian_single, load_torques_single
from .kinematics import cross, joint_torques, link_frames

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
    torque = load_torques_single(q, *_compiled_loads(chain))
    return torque, lambda: load_jacobian(chain, q)


def _compiled_loads(chain: Chain) -> tuple[Array, Array, Array]:
    """The compiled kernels' load arguments: link lengths, the link weight and the tip force
    (zeros for none)."""
    zero = np.zeros(3)
    weight = zero if chain.link_weight is None else np.asarray(chain.link_weight, float)
    tip = zero if chain.tip_force is None else np.asarray(chain.tip_force, float)
    return np.asarray(chain.link_lengths, dtype=float), weight, tip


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
    4n more kinematic passes. Compiled (``ujtool.model.compiled.load_jacobian_single``);
    the tests check it against finite differences of ``load_torques``.
    """
    return load_jacobian_single(np.ascontiguousarray(q, dtype=float), *_compiled_loads(chain))
