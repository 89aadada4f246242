"""The URDF read back by MuJoCo's URDF compiler: its frames are ujtool's."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from ujtool.dynamics.mjcf import MM
from ujtool.dynamics.urdf import write_urdf
from ujtool.model.kinematics import link_frames

from .conftest import built


def test_urdf_frames_equal_ujtool_link_frames(tmp_path) -> None:
    """MuJoCo's URDF compiler reads the export (meshes and all); at random joint angles
    its link frames are ujtool's to 1e-9 (m and rotation entries)."""
    phys = built("locomotion-helix")
    files = write_urdf(phys, tmp_path)
    assert (tmp_path / "robot.urdf").is_file() and len(files) == 2 + len(phys.design.links) + 1
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "robot.urdf"))
    data = mujoco.MjData(model)
    n = phys.robot.n_joints
    assert model.nq == 2 * n
    # the base is fixed to the world (MuJoCo fuses it there); every link has its body's mass
    for k in range(n):
        assert model.body(f"link_{k + 1}").mass[0] / 1e-3 == pytest.approx(
            phys.bodies.properties[k + 1].mass_g, rel=1e-9)
    rng = np.random.default_rng(3)
    limit = phys.design.findings.bend_limit
    for _ in range(5):
        q = rng.uniform(-limit, limit, 2 * n)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        frames, origins = link_frames(q, phys.robot.link_lengths)
        for k in range(n):
            body = model.body(f"link_{k + 1}").id
            assert np.abs(data.xpos[body] - origins[k] * MM).max() < 1e-9
            assert np.abs(data.xmat[body].reshape(3, 3) - frames[k]).max() < 1e-9
    assert math.isclose(model.jnt_range[0, 1], limit, abs_tol=1e-12)
    # the tip frame (a massless link MuJoCo fuses away) sits at the last link's end
    tip = ET.parse(tmp_path / "robot.urdf").getroot().find("./joint[@name='tip']/origin")
    assert [float(v) for v in tip.get("xyz").split()] == pytest.approx(
        [0, 0, phys.robot.link_lengths[-1] * MM], abs=1e-12)
