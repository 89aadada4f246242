"""The helix fit and the discrete-helix closed forms, against exact helices."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ujtool.design.helix import discrete_helix, fit_helix, uniform_chain_for
from ujtool.design.routing import helix_joint_angles
from ujtool.model.kinematics import backbone


def helix_points(radius_mm: float, pitch_deg: float, n: int, step_mm: float,
                 handedness: int = 1) -> np.ndarray:
    """``n`` points spaced ``step_mm`` apart in arc length on a helix about +z (n, 3)."""
    phi = math.radians(pitch_deg)
    turn = step_mm * math.cos(phi) / radius_mm * handedness
    k = np.arange(n)
    return np.stack([radius_mm * np.cos(turn * k), radius_mm * np.sin(turn * k),
                     step_mm * math.sin(phi) * k], axis=1)


@pytest.mark.parametrize("radius", [1.0, 3.0, 12.0])
@pytest.mark.parametrize("pitch", [20.0, 45.0, 70.0, 80.0, 85.0])
@pytest.mark.parametrize("handedness", [1, -1])
def test_fit_recovers_an_exact_helix_in_any_pose(radius, pitch, handedness):
    # 30 deg about the axis from point to point, 1.5 turns
    step = radius * math.radians(30.0) / math.cos(math.radians(pitch))
    n = 19
    pts = helix_points(radius, pitch, n, step, handedness)
    rot = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    shift = np.array([5.0, -2.0, 40.0])
    fit = fit_helix(pts @ rot.T + shift)
    assert fit.radius_mm == pytest.approx(radius, rel=1e-9)
    assert fit.pitch_deg == pytest.approx(pitch, abs=1e-7)
    assert fit.handedness == handedness
    assert abs(fit.axis @ (rot @ [0, 0, 1])) == pytest.approx(1.0, abs=1e-9)
    assert fit.rms_mm < 1e-8
    # the fitted helix passes through the points it was fitted to
    assert np.abs(fit.points(np.arange(n)) - (pts @ rot.T + shift)).max() < 1e-7


def test_fit_tolerates_measurement_noise():
    rng = np.random.default_rng(7)
    pts = helix_points(3.0, 75.0, 30, 8.0) + rng.normal(0, 0.02, (30, 3))
    fit = fit_helix(pts)
    assert fit.radius_mm == pytest.approx(3.0, abs=0.05)
    assert fit.pitch_deg == pytest.approx(75.0, abs=0.3)


def test_fit_refuses_too_few_points():
    with pytest.raises(ValueError, match="at least 5 points"):
        fit_helix(np.zeros((4, 3)))


@pytest.mark.parametrize("pitch,tol", [(70.0, 1.5), (75.0, 0.8), (80.0, 0.3)])
def test_uniform_chain_forms_the_closed_form_helix(pitch, tol):
    """A chain whose joints all bend by b toward an azimuth turning by t per link is a
    discrete helix: radius l b / (b^2 + t^2), tan(pitch) = t / b (small angles)."""
    bend, twist = uniform_chain_for(3.0, pitch, 8.0)
    assert discrete_helix(bend, twist, 8.0) == pytest.approx((3.0, pitch))
    pts = backbone(helix_joint_angles(bend, twist, 20), np.full(20, 8.0))
    fit = fit_helix(pts)
    # small-angle closed form; the universal joint's two axes are not a pure bend either:
    # off by more the larger the bend per joint (17.9 deg at 70, 4.6 deg at 80)
    assert fit.pitch_deg == pytest.approx(pitch, abs=tol)
    assert fit.radius_mm == pytest.approx(3.0, rel=0.08)
    assert abs(fit.turn_deg) == pytest.approx(math.degrees(twist), rel=0.08)


def test_small_bends_match_the_closed_form_closely():
    bend, twist = math.radians(1.0), math.radians(10.0)
    pts = backbone(helix_joint_angles(bend, twist, 60), np.full(60, 5.0))
    fit = fit_helix(pts)
    radius, pitch = discrete_helix(bend, twist, 5.0)
    assert fit.radius_mm == pytest.approx(radius, rel=0.01)
    assert fit.pitch_deg == pytest.approx(pitch, abs=0.05)
