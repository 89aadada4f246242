"""The compiled single-state kernels (``ujtool.model.compiled``) against the numpy batch
forms they stand in for: link frames and the external loads' torques, at random large
bends of a three-segment robot. (The tendon kernel is checked in test_tendons against
finite differences, the world-frame path length and the SPEC cross product.)"""

from __future__ import annotations

import numpy as np

import ujtool
from ujtool.model.kinematics import link_frames
from ujtool.model.loads import external_torque, load_torques


def test_frames_and_load_torques_of_one_state_equal_the_batch_forms():
    robot = ujtool.load("designs/tdcr-3seg.yaml")
    chain = robot.to_model().replace(link_weight=np.array([1e-4, -3e-4, 2e-4]),
                                     tip_force=np.array([-2e-4, 1e-4, 5e-4]))
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-0.4, 0.4, 2 * chain.n_joints)
        frames, origins = link_frames(q, chain.link_lengths)
        batch_frames, batch_origins = link_frames(np.stack([q, -q]), chain.link_lengths)
        np.testing.assert_allclose(frames, batch_frames[0], atol=1e-14)
        np.testing.assert_allclose(origins, batch_origins[0], atol=1e-12)
        np.testing.assert_allclose(np.einsum("kij,kil->kjl", frames, frames),
                                   np.broadcast_to(np.eye(3), frames.shape), atol=1e-13)
        np.testing.assert_allclose(external_torque(chain, q)[0],
                                   load_torques(chain, np.stack([q, -q]))[0], atol=1e-15)
