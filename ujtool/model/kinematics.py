"""Forward kinematics of the universal-joint chain (SPEC section 2).

Pure numpy. Angles in radians, lengths in mm. The state is
``q = [alpha_1, beta_1, ..., alpha_n, beta_n]`` and ``R_k = R_{k-1} Rx(alpha_k) Ry(beta_k)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """Cross product over the last axis (..., 3), broadcasting like ``np.cross``, without its
    axis bookkeeping (which dominates for the small batches of the solvers)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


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
    """Relative rotations ``Rx(alpha_k) Ry(beta_k)`` of every joint, shape (n, 3, 3)."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    return rot_x(q[:, 0]) @ rot_y(q[:, 1])


def link_frames(q: ArrayLike, link_lengths: ArrayLike) -> tuple[Array, Array]:
    """Orientation and origin of every link frame in the base frame.

    Returns ``R`` (n, 3, 3) and ``origins`` (n+1, 3): origins[k] is joint k+1 (link k+1's
    frame origin, 0-based k), origins[n] the tip.
    """
    lengths = np.asarray(link_lengths, dtype=float)
    rel = joint_rotations(q)
    n = len(lengths)
    frames = np.empty((n, 3, 3))
    origins = np.zeros((n + 1, 3))
    current = np.eye(3)
    for k in range(n):
        current = current @ rel[k]
        frames[k] = current
        origins[k + 1] = origins[k] + current[:, 2] * lengths[k]
    return frames, origins


def backbone(q: ArrayLike, link_lengths: ArrayLike) -> Array:
    """Backbone polyline: base origin, joints 2..n, tip; shape (n+1, 3), mm."""
    return link_frames(q, link_lengths)[1]


def tip_position(q: ArrayLike, link_lengths: ArrayLike) -> Array:
    """Tip position (3,), mm."""
    return backbone(q, link_lengths)[-1]


def arc_lengths(link_lengths: ArrayLike) -> Array:
    """Arc length of every backbone vertex from the base origin, shape (n+1,), mm."""
    return np.concatenate([[0.0], np.cumsum(np.asarray(link_lengths, dtype=float))])


def world_way_points(q: ArrayLike, link_lengths: ArrayLike, way_points: ArrayLike) -> Array:
    """Tendon way points in the base frame, shape (m, 2n+1, 3) (NaN past a tendon's end)."""
    frames, origins = link_frames(q, link_lengths)
    wp = np.asarray(way_points, dtype=float)
    out = np.empty_like(wp)
    out[:, 0] = wp[:, 0]
    local = wp[:, 1:].reshape(wp.shape[0], -1, 2, 3)  # (m, n, prox/dist, 3)
    world = np.einsum("kab,mkpb->mkpa", frames, local) + origins[None, :-1, None, :]
    out[:, 1:] = world.reshape(wp.shape[0], -1, 3)
    return out
