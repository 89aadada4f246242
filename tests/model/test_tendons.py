"""Tendon kernel: displacements, torques and their derivatives against independent checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import approx_fprime, check_grad

import ujtool
from ujtool.model.kinematics import link_frames, world_way_points
from ujtool.model.tendons import tendon_state

RNG = np.random.default_rng(7)


def path_lengths(world_points: np.ndarray) -> np.ndarray:
    """Length of every tendon's path through its way points in the base frame, (m,), mm.

    An independent check of ``tendon_state``'s displacement: uses world coordinates.
    """
    seg = np.diff(world_points, axis=1)
    lens = np.linalg.norm(seg, axis=2)
    return np.nansum(lens, axis=1)


def torque_jacobians(state) -> np.ndarray:
    """d(torque_i)/dq for every tendon, (m, 2n, 2n): one weighted Jacobian per tendon."""
    return np.stack([state.torque_jacobian(w) for w in np.eye(state.torque.shape[0])])


def _random_robot(n: int, m: int, seed: int) -> ujtool.Robot:
    rng = np.random.default_rng(seed)
    tendons = [{"name": f"t{i}", "routing": "helical", "radius": float(rng.uniform(4.6, 7.4)),
                "azimuth": float(rng.uniform(0, 360)), "twist": float(rng.uniform(-40, 40)),
                "end_link": int(rng.integers(max(1, n // 2), n + 1))} for i in range(m)]
    return ujtool.parse_description({
        "name": "random", "tube": {"outer_diameter": 15.0, "inner_diameter": 9.0},
        "joint": {"bend_limit": 30.0, "half_gap": 1.5},
        "links": {"lengths": [float(v) for v in rng.uniform(8, 20, n)]},
        "tendons": tendons, "model": {"friction": 0.15}})


CASES = [(3, 1, 0), (10, 2, 1), (10, 3, 2), (20, 3, 3), (30, 9, 4)]


@pytest.mark.parametrize("n,m,seed", CASES)
def test_displacement_equals_world_path_length_change(n, m, seed):
    """The local per-joint formula agrees with path lengths through world way points."""
    robot = _random_robot(n, m, seed)
    chain = robot.to_model()
    q = RNG.uniform(-0.3, 0.3, 2 * n)
    world0 = world_way_points(np.zeros(2 * n), chain.link_lengths, chain.way_points)
    world = world_way_points(q, chain.link_lengths, chain.way_points)
    expected = path_lengths(world0) - path_lengths(world)
    np.testing.assert_allclose(chain.displacement(q), expected, atol=1e-10)


@pytest.mark.parametrize("n,m,seed", CASES)
def test_displacement_gradient_matches_finite_differences(n, m, seed):
    chain = _random_robot(n, m, seed).to_model()
    q = RNG.uniform(-0.3, 0.3, 2 * n)
    for i in range(m):
        err = check_grad(lambda x, i=i: chain.displacement(x)[i],
                         lambda x, i=i: chain.state(x, np.ones(m), False).grad[i], q)
        assert err < 1e-5


@pytest.mark.parametrize("n,m,seed", CASES)
@pytest.mark.parametrize("gamma", [1.0, -1.0])
def test_torque_jacobian_matches_finite_differences(n, m, seed, gamma):
    """d(torque)/dq, including the Capstan tension terms, against central differences."""
    chain = _random_robot(n, m, seed).to_model()
    gam = np.full(m, gamma)
    q = RNG.uniform(-0.3, 0.3, 2 * n)
    jac = torque_jacobians(chain.state(q, gam, True))
    h = 1e-6
    for c in range(2 * n):
        dq = np.zeros(2 * n)
        dq[c] = h
        fd = (chain.state(q + dq, gam, False).torque - chain.state(q - dq, gam, False).torque)
        np.testing.assert_allclose(jac[:, :, c], fd / (2 * h), atol=1e-6, rtol=1e-5)


def test_torque_is_cross_product_of_tension_and_lever_arm():
    """SPEC 3.2 computed literally in the base frame: tension vector of the segment crossing
    each joint, crossed with its lever arm, projected on the joint's two axes."""
    robot = _random_robot(6, 2, 11)
    chain = robot.to_model()
    n, mu, gamma = 6, chain.friction, np.array([1.0, -1.0])
    q = RNG.uniform(-0.3, 0.3, 2 * n)
    world = world_way_points(q, chain.link_lengths, chain.way_points)
    frames, origins = link_frames(q, chain.link_lengths)
    st = chain.state(q, gamma, False)
    for i in range(2):
        pts = world[i][~np.isnan(world[i]).any(axis=1)]
        seg = np.diff(pts, axis=0)
        unit = seg / np.linalg.norm(seg, axis=1, keepdims=True)
        wrap = np.arccos(np.clip(np.sum(unit[1:] * unit[:-1], axis=1), -1, 1))
        tension = np.concatenate([[1.0], np.exp(-gamma[i] * mu * np.cumsum(wrap))])
        for k in range(len(seg) // 2):
            crossing = 2 * k  # segment from link k-1's distal (or base) point to link k's proximal
            force = -tension[crossing] * unit[crossing]  # pulls the distal body toward the base
            moment = np.cross(pts[crossing + 1] - origins[k], force)
            prev = np.eye(3) if k == 0 else frames[k - 1]
            axis_a = prev[:, 0]
            axis_b = prev @ np.array([0.0, np.cos(q[2 * k]), np.sin(q[2 * k])])
            np.testing.assert_allclose(st.torque[i, 2 * k: 2 * k + 2],
                                       [moment @ axis_a, moment @ axis_b], atol=1e-10)


def test_frictionless_torque_is_displacement_gradient():
    chain = _random_robot(8, 3, 5).to_model().replace(friction=0.0)
    q = RNG.uniform(-0.2, 0.2, 16)
    st = tendon_state(chain.tendons, q, 0.0, np.ones(3))
    np.testing.assert_allclose(st.torque, st.grad, atol=1e-14)


def test_capstan_tension_falls_along_pulled_tendon_and_rises_when_released():
    chain = _random_robot(10, 1, 3).to_model().replace(friction=0.2)
    q = RNG.uniform(-0.2, 0.2, 20)
    pulled = chain.state(q, np.ones(1), False).crossing_tension[0]
    released = chain.state(q, -np.ones(1), False).crossing_tension[0]
    e = int(chain.end_links[0])
    assert pulled[0] == released[0] == 1.0
    assert np.all(np.diff(pulled[:e]) < 0) and np.all(np.diff(released[:e]) > 0)
    np.testing.assert_allclose(pulled[:e] * released[:e], 1.0)  # exp(-x) * exp(+x)


def test_tendon_ending_early_loads_no_joint_beyond_its_end():
    robot = ujtool.load("designs/multisegment-30.yaml")
    chain = robot.to_model()
    q = RNG.uniform(-0.2, 0.2, 60)
    st = chain.state(q, np.ones(9), False)
    for i, e in enumerate(chain.end_links):
        assert np.all(st.torque[i, 2 * e:] == 0)
        assert np.all(np.abs(st.torque[i, : 2 * e]).reshape(-1, 2).sum(axis=1) > 0)


def test_numeric_gradient_helper_agrees():
    """scipy's approx_fprime as a second, independent estimate of the gradient."""
    chain = _random_robot(5, 1, 9).to_model()
    q = RNG.uniform(-0.2, 0.2, 10)
    fd = approx_fprime(q, lambda x: chain.displacement(x)[0], 1e-7)
    np.testing.assert_allclose(chain.state(q, np.ones(1), False).grad[0], fd, atol=1e-5)
