"""External loads (``ujtool.model.loads``): the closed-form Jacobian of the load torques
against finite differences."""

from __future__ import annotations

import numpy as np

import ujtool
from ujtool.model.loads import load_jacobian, load_torques


def test_the_load_jacobian_is_the_derivative_of_the_load_torques():
    """Closed-form d(load torques)/dq against central differences, at a random large bend
    with both a link weight and a tip force; and symmetric, as a Hessian must be."""
    three = ujtool.load("designs/tdcr-3seg.yaml")
    chain = three.to_model().replace(link_weight=np.array([1e-4, -3e-4, 2e-4]),
                                     tip_force=np.array([-2e-4, 1e-4, 5e-4]))
    q = np.random.default_rng(3).uniform(-0.3, 0.3, 2 * three.n_joints)
    J = load_jacobian(chain, q)
    h = 1e-6
    eye = np.eye(len(q)) * h
    fd = ((load_torques(chain, q + eye) - load_torques(chain, q - eye)) / (2 * h)).T
    np.testing.assert_allclose(J, fd, atol=1e-8 * np.abs(fd).max())
    np.testing.assert_allclose(J, J.T, atol=1e-12)
