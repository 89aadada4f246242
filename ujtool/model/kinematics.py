"""Forward kinematics of the universal-joint chain (SPEC section 2).

Pure numpy. Angles in radians, lengths in mm. The state is
``q = [alpha_1, beta_1, ..., alpha_n, beta_n]`` and ``R_k = R_{k-1} Rx(alpha_k) Ry(beta_k)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .compiled import frames_single, vertex_jacobian_single

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """Cross product over the last axis (..., 3), broadcasting like ``np.cross``, without its
    axis bookkeeping (which dominates for the small batches of the solvers)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def rot_x(angle: ArrayLike) -> Array:
    """Rotation matrices about x, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*a.shape, 3, 3)


def rot_y(angle: ArrayLike) -> Array:
    """Rotation matrices about y, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*a.shape, 3, 3)


def rot_z(angle: ArrayLike) -> Array:
    """Rotation matrices about z, shape (..., 3, 3)."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*a.shape, 3, 3)


def euler_xyz(angles_rad: ArrayLike) -> Array:
    """Extrinsic x-y-z Euler rotation ``Rz @ Ry @ Rx`` (SPEC sensor.rotation)."""
    ax, ay, az = np.asarray(angles_rad, dtype=float)
    return rot_z(az) @ rot_y(ay) @ rot_x(ax)


def joint_rotations(q: ArrayLike) -> Array:
    """Relative rotations ``Rx(alpha_k) Ry(beta_k)`` of every joint, shape (..., n, 3, 3)
    for states (..., 2n)."""
    q = np.asarray(q, dtype=float)
    alpha, beta = q[..., 0::2], q[..., 1::2]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    rel = np.empty((*alpha.shape, 3, 3))  # Rx(alpha) @ Ry(beta), written out
    rel[..., 0, 0], rel[..., 0, 1], rel[..., 0, 2] = cb, 0.0, sb
    rel[..., 1, 0], rel[..., 1, 1], rel[..., 1, 2] = sa * sb, ca, -sa * cb
    rel[..., 2, 0], rel[..., 2, 1], rel[..., 2, 2] = -ca * sb, sa, ca * cb
    return rel


def link_frames(q: ArrayLike, link_lengths: ArrayLike) -> tuple[Array, Array]:
    """Orientation and origin of every link frame in the base frame, for one state (2n,)
    or a batch (..., 2n) on the leading axes.

    Returns ``R`` (..., n, 3, 3) and ``origins`` (..., n+1, 3): origins[k] is joint k+1
    (link k+1's frame origin, 0-based k), origins[n] the tip.
    """
    lengths = np.asarray(link_lengths, dtype=float)
    q = np.asarray(q, dtype=float)
    n, batch = len(lengths), q.shape[:-1]
    if not batch:  # one state: the common case inside the solvers, compiled
        return frames_single(np.ascontiguousarray(q), np.ascontiguousarray(lengths))
    rel = joint_rotations(q)
    frames = np.empty((*batch, n, 3, 3))
    current = np.broadcast_to(np.eye(3), (*batch, 3, 3))
    for k in range(n):
        current = current @ rel[..., k, :, :]
        frames[..., k, :, :] = current
    steps = frames[..., :, :, 2] * lengths[:, None]
    origins = np.concatenate([np.zeros((*batch, 1, 3)), np.cumsum(steps, axis=-2)], axis=-2)
    return frames, origins


def joint_axes(q: ArrayLike, frames: ArrayLike) -> tuple[Array, Array]:
    """Both axes of every joint in the base frame, each (..., n, 3): axis 1 is the proximal
    link's x, axis 2 its y after the alpha turn (SPEC section 2). ``frames`` from
    ``link_frames`` of the same states."""
    q = np.asarray(q, dtype=float)
    frames = np.asarray(frames, dtype=float)
    prev = np.empty_like(frames)  # each joint's proximal frame: the base, then link k-1
    prev[..., 0, :, :] = np.eye(3)
    prev[..., 1:, :, :] = frames[..., :-1, :, :]
    alpha = q[..., 0::2]
    # axis 2 = prev @ (0, cos alpha, sin alpha): the proximal y turned by alpha about x
    axis_b = (prev[..., :, 1] * np.cos(alpha)[..., None]
              + prev[..., :, 2] * np.sin(alpha)[..., None])
    return prev[..., :, 0], axis_b


def joint_torques(moment: ArrayLike, q: ArrayLike, frames: ArrayLike) -> Array:
    """Generalized torques (..., 2n) of moments (..., n, 3) about the joint centres (base
    frame): each projected on its joint's two axes, ordered like ``q``."""
    axis_a, axis_b = joint_axes(q, frames)
    m = np.asarray(moment, dtype=float)
    out = np.empty((*m.shape[:-2], 2 * m.shape[-2]))
    out[..., 0::2] = (m * axis_a).sum(axis=-1)
    out[..., 1::2] = (m * axis_b).sum(axis=-1)
    return out


def vertex_jacobian(q: ArrayLike, frames: ArrayLike, origins: ArrayLike) -> Array:
    """d(backbone vertex)/dq, (n+1, 3, 2n) for one state: a joint's turn about either axis
    moves every vertex after it by axis x lever (compiled: ``compiled.vertex_jacobian_single``)."""
    return vertex_jacobian_single(np.ascontiguousarray(q, dtype=float),
                                  np.ascontiguousarray(frames, dtype=float),
                                  np.ascontiguousarray(origins, dtype=float))


_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def backbone_and_tip_jacobian(q: ArrayLike, link_lengths: ArrayLike) -> tuple[Array, Array]:
    """The backbone vertices (n+1, 3) and d(tip)/dq (3, 2n) of one state: the last row of
    ``vertex_jacobian``, with the frames built in place (the inverse solver's inner loop
    calls it once per iterate)."""
    lengths = np.asarray(link_lengths, dtype=float)
    q = np.asarray(q, dtype=float)
    rel = joint_rotations(q)
    n = len(lengths)
    frames = np.empty((n + 1, 3, 3))  # the base's, then every link's
    current = frames[0] = _EYE3
    for k in range(n):
        current = frames[k + 1] = current @ rel[k]
    steps = frames[1:, :, 2] * lengths[:, None]
    reach = np.cumsum(steps, axis=0)
    tip = reach[-1]
    prev, alpha = frames[:-1], q[0::2]
    axes = np.empty((n, 2, 3))  # per joint: the proximal x, its y turned by alpha (SPEC 2)
    axes[:, 0] = prev[:, :, 0]
    axes[:, 1] = prev[:, :, 1] * np.cos(alpha)[:, None] + prev[:, :, 2] * np.sin(alpha)[:, None]
    lever = (tip - reach + steps)[:, None, :]      # tip minus each joint's centre
    vertices = np.empty((n + 1, 3))
    vertices[0] = 0.0
    vertices[1:] = reach
    return vertices, cross(axes, lever).reshape(2 * n, 3).T


def backbone(q: ArrayLike, link_lengths: ArrayLike) -> Array:
    """Backbone polyline: base origin, joints 2..n, tip; shape (n+1, 3), mm."""
    return link_frames(q, link_lengths)[1]


def tip_position(q: ArrayLike, link_lengths: ArrayLike) -> Array:
    """Tip position (3,), mm."""
    return backbone(q, link_lengths)[-1]


def arc_lengths(link_lengths: ArrayLike) -> Array:
    """Arc length of every backbone vertex from the base origin, shape (n+1,), mm."""
    return np.concatenate([[0.0], np.cumsum(np.asarray(link_lengths, dtype=float))])


def world_way_points(q: ArrayLike, link_lengths: ArrayLike, way_points: ArrayLike,
                     frames: ArrayLike | None = None, origins: ArrayLike | None = None
                     ) -> Array:
    """Tendon way points in the base frame, shape (m, 2n+1, 3) (NaN past a tendon's end);
    ``frames``, ``origins``: ``link_frames`` of q when the caller has them already."""
    if frames is None or origins is None:
        frames, origins = link_frames(q, link_lengths)
    frames, origins = np.asarray(frames, dtype=float), np.asarray(origins, dtype=float)
    wp = np.asarray(way_points, dtype=float)
    out = np.empty_like(wp)
    out[:, 0] = wp[:, 0]
    local = wp[:, 1:].reshape(wp.shape[0], -1, 2, 3)  # (m, n, prox/dist, 3)
    world = np.einsum("kab,mkpb->mkpa", frames, local) + origins[None, :-1, None, :]
    out[:, 1:] = world.reshape(wp.shape[0], -1, 3)
    return out
