"""Helices: fitting one to points, and the discrete helix of a uniform chain (closed forms).

Pitch angle convention (used everywhere in ujtool): the angle between the helix tangent and
the plane normal to the helix axis; 0 is a flat circle, 90 deg a straight line. A helix of
radius ``r`` and pitch angle ``phi`` has curvature ``cos(phi)^2 / r`` and torsion
``sin(phi) cos(phi) / r``.

Pure numpy/scipy, radians inside unless a name says ``_deg``; lengths in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

Array = NDArray[np.float64]


@dataclass(frozen=True)
class HelixFit:
    """A helix fitted to points.

    ``axis`` unit direction (3,), oriented along the points' progress; ``centre`` a point on
    the axis (3,); ``radius_mm``; ``pitch_deg`` (see module doc); ``turn_deg`` angle about
    the axis between consecutive points; ``handedness`` +1 right-handed, -1 left;
    ``radial_mm`` (N,) each point's distance from the axis; ``rms_mm`` root mean square
    distance from the points to the fitted helix.
    """

    axis: Array
    centre: Array
    radius_mm: float
    pitch_deg: float
    turn_deg: float
    handedness: int
    radial_mm: Array
    rms_mm: float
    # Parametrization: point(k) = centre + radius (cos a e1 + sin a e2) + rise a axis,
    # a = angle0 + turn k (radians; rise in mm per radian).
    basis: tuple[Array, Array]
    angle0: float
    rise_mm_per_rad: float

    def points(self, parameter: ArrayLike) -> Array:
        """Points on the fitted helix at the (fractional) point indices ``parameter``."""
        return _helix_points(self, np.asarray(parameter, dtype=float))


def _frame(axis: Array) -> tuple[Array, Array]:
    """Two unit vectors completing ``axis`` to a right-handed frame."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def _axis_from_angles(angles: Array) -> Array:
    theta, phi = angles
    return np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                     math.cos(theta)])


def _given_axis(points: Array, axis: Array) -> tuple[
        Array, Array, Array, Array, Array, float, Array, float, float]:
    """For a fixed axis direction: circle fit in the normal plane, then axial position
    linear in the (unwrapped) angle about the axis. Returns residuals and the pieces."""
    e1, e2 = _frame(axis)
    u, v, w = points @ e1, points @ e2, points @ axis
    # Algebraic (Kasa) circle fit, then refined radius as the mean distance.
    A = np.stack([u, v, np.ones_like(u)], axis=1)
    sol = np.linalg.lstsq(A, u ** 2 + v ** 2, rcond=None)[0]
    cu, cv = sol[0] / 2, sol[1] / 2
    du, dv = u - cu, v - cv
    radial = np.hypot(du, dv)
    radius = float(radial.mean())
    angle = np.unwrap(np.arctan2(dv, du))
    B = np.stack([angle, np.ones_like(angle)], axis=1)
    slope, offset = np.linalg.lstsq(B, w, rcond=None)[0]
    axial = w - (slope * angle + offset)
    residual = np.concatenate([radial - radius, axial])
    return residual, e1, e2, np.array([cu, cv]), radial, radius, angle, slope, offset


def fit_helix(points: ArrayLike, axis_guess: ArrayLike | None = None) -> HelixFit:
    """Least-squares helix through points (N, 3), N >= 5, ordered along the curve.

    The unknowns are the axis direction (two angles); for each direction the centre and
    radius come from a circle fit in the plane normal to it and the axial rise from a line
    fit of axial position against the angle turned about it; the direction minimizes the
    distance from the points to that helix. Initial direction: a helix's tangents all make
    the same angle with its axis, so consecutive tangent differences are normal to it.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 5:
        raise ValueError(f"expected at least 5 points of shape (N, 3), got {pts.shape}")
    tangents = np.diff(pts, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    bends = np.diff(tangents, axis=0)
    overall = pts[-1] - pts[0]
    starts = [overall / max(np.linalg.norm(overall), 1e-300)]
    if axis_guess is not None:
        starts = [np.asarray(axis_guess, dtype=float)]
    elif np.linalg.norm(bends) > 1e-9:  # else straight: any helix of radius 0 along the line
        starts.append(np.linalg.svd(bends)[2][-1])
        darboux = np.cross(tangents[:-1], tangents[1:]).sum(axis=0)
        if np.linalg.norm(darboux) > 1e-12:
            starts.append(darboux / np.linalg.norm(darboux))

    def residual(angles: Array) -> Array:
        return _given_axis(pts, _axis_from_angles(angles))[0]

    best = None
    for axis in starts:  # a tapered or irregular shape can trap one start in a poor minimum
        start = np.array([math.acos(np.clip(axis[2], -1, 1)), math.atan2(axis[1], axis[0])])
        trial = least_squares(residual, start, method="lm", xtol=1e-14, ftol=1e-14)
        if best is None or trial.cost < best.cost:
            best = trial
    assert best is not None  # starts is never empty
    axis = _axis_from_angles(best.x)
    if axis @ overall < 0:
        axis = -axis
    res, e1, e2, c, radial, radius, angle, slope, offset = _given_axis(pts, axis)
    centre = c[0] * e1 + c[1] * e2 + offset * axis
    turn = float(np.mean(np.diff(angle))) if len(angle) > 1 else 0.0
    # rise per radian about the axis: slope; tangent's axial vs tangential: slope / radius.
    pitch = math.degrees(math.atan2(abs(slope), radius)) if radius > 1e-12 else 90.0
    handed = 1 if slope >= 0 else -1  # the axis points along the points' progress
    rms = float(np.sqrt(np.mean((res.reshape(2, -1) ** 2).sum(axis=0))))
    return HelixFit(axis, centre, radius, pitch, math.degrees(turn), handed, radial, rms,
                    (e1, e2), float(angle[0]), float(slope))


def _helix_points(fit: HelixFit, index: Array) -> Array:
    e1, e2 = fit.basis
    angle = fit.angle0 + math.radians(fit.turn_deg) * index
    ring = fit.radius_mm * (np.cos(angle)[:, None] * e1 + np.sin(angle)[:, None] * e2)
    return fit.centre + ring + (fit.rise_mm_per_rad * angle)[:, None] * fit.axis


def discrete_helix(bend_rad: float, twist_rad: float, link_mm: float) -> tuple[float, float]:
    """Radius (mm) and pitch angle (deg) of the chain whose every joint bends by
    ``bend_rad`` with the bend direction advancing by ``twist_rad`` per link.

    The joints of such a chain lie on a helix; small-angle closed form (curvature
    ``bend/l``, torsion ``twist/l``): ``r = l bend / (bend^2 + twist^2)``,
    ``tan(pitch) = twist / bend``.
    """
    if bend_rad <= 0:
        return 0.0, 90.0
    radius = link_mm * bend_rad / (bend_rad ** 2 + twist_rad ** 2)
    return radius, math.degrees(math.atan2(abs(twist_rad), bend_rad))


def uniform_chain_for(radius_mm: float, pitch_deg: float, link_mm: float) -> tuple[float, float]:
    """Inverse of ``discrete_helix``: (bend, twist) in radians per joint for a helix of the
    given radius and pitch angle."""
    phi = math.radians(pitch_deg)
    kappa, tau = math.cos(phi) ** 2 / radius_mm, math.sin(phi) * math.cos(phi) / radius_mm
    return kappa * link_mm, tau * link_mm
