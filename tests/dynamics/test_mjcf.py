"""The MJCF against ujtool's own model: tendon lengths, joint limits, actuators, masses."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from ujtool.design.parts_output import summary
from ujtool.dynamics.mjcf import MM
from ujtool.model.kinematics import world_way_points

from .conftest import built


def _model(name: str, check: bool = True) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(built(name, check).mjcf(gravity=False))
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("name", ["ujtdcr-170-fab", "locomotion-helix"])
def test_straight_tendon_lengths_are_ujtool_path_lengths(name: str) -> None:
    """Straight pose: MuJoCo's spatial tendon lengths equal the path through every way point
    in the base frame (ujtool's world way points), and the file's rest lengths say so."""
    phys = built(name)
    model, data = _model(name)
    mujoco.mj_forward(model, data)
    chain = phys.robot.base_model()
    n = chain.n_joints
    world = world_way_points(np.zeros(2 * n), chain.link_lengths, chain.way_points)
    for i, tendon in enumerate(phys.robot.tendon_names):
        points = world[i][~np.isnan(world[i]).any(axis=1)]
        length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        assert data.ten_length[model.tendon(tendon).id] / MM == pytest.approx(length, abs=1e-9)
        custom = model.numeric(f"rest_length_{tendon}").data[0]
        assert custom / MM == pytest.approx(length, abs=1e-9)


def test_joints_limits_actuators_and_sites() -> None:
    phys = built("locomotion-helix")
    model, data = _model("locomotion-helix")
    n = phys.robot.n_joints
    assert model.njnt == 2 * n
    limit = phys.design.findings.bend_limit  # the realized bend limit of the parts
    assert np.allclose(model.jnt_range, [[-limit, limit]] * (2 * n), atol=1e-12)
    # alpha about the proximal link's x, beta about y turned by alpha (ujtool's order)
    assert np.allclose(model.jnt_axis[0::2], [1, 0, 0]) and np.allclose(model.jnt_axis[1::2],
                                                                          [0, 1, 0])
    k = phys.robot.joint_stiffness_nmm * MM
    assert np.allclose(model.jnt_stiffness, k)
    for servo in phys.robot.actuators.servos:
        a = model.actuator(servo.tendon)
        assert a.forcerange[1] == 0.0 and a.forcerange[0] == pytest.approx(
            -servo.torque_limit_nm / (servo.spool_radius * MM))
    # a site at every way point: 2n + 1 per tendon, and the tip
    assert model.nsite == len(phys.robot.tendons) * (2 * n + 1) + 1
    mujoco.mj_forward(model, data)
    assert data.site("tip").xpos / MM == pytest.approx([0, 0, phys.robot.length_mm])


@pytest.mark.parametrize("name", ["ujtdcr-170-fab", "locomotion-helix"])
def test_total_mass_is_design_json(name: str) -> None:
    phys = built(name)
    model, _ = _model(name)
    info = json.loads(json.dumps(summary(phys.design)))
    assert model.body_mass.sum() / 1e-3 == pytest.approx(info["total_mass_g"], abs=1e-3)
    # and the inertias are physical (positive definite, triangle inequality holds)
    assert (model.body_inertia[1:] > 0).all()
    i = model.body_inertia[1:]
    assert (i[:, 0] + i[:, 1] >= i[:, 2] * (1 - 1e-9)).all()


def test_a_set_bend_and_joint_friction_are_exported_as_mujoco_has_them() -> None:
    """rest_bend is every hinge's spring reference, joint_friction its dry friction (the
    reference stiffness times the friction angle), per-segment stiffness its stiffness; the
    URDF carries the friction too."""
    import xml.etree.ElementTree as ET
    from dataclasses import replace

    from ujtool.dynamics.mjcf import physical
    from ujtool.dynamics.urdf import build_urdf

    phys = built("locomotion-helix")
    robot = phys.robot.with_updates({"model.effects": {
        "rest_bend": {"x": 0.4, "y": -0.2}, "joint_friction": {"lag": 0.3},
        "stiffness_gradient": {"g": 1.0}}})
    bent = replace(phys, robot=robot,
                   physical=physical(robot, phys.design.findings.bend_limit))
    model = mujoco.MjModel.from_xml_string(bent.mjcf(gravity=False))
    n = robot.n_joints
    assert np.allclose(model.qpos_spring[0::2], np.radians(0.4))
    assert np.allclose(model.qpos_spring[1::2], np.radians(-0.2))
    k = robot.joint_stiffness_nmm * MM
    assert np.allclose(model.dof_frictionloss, k * np.radians(0.3))
    assert np.allclose(model.jnt_stiffness[0::2], k * np.linspace(1.0, 2.0, n))
    assert built("locomotion-helix").physical.friction_torque == 0.0  # none described
    frictions = [float(d.get("friction")) for d in ET.fromstring(build_urdf(bent)).iter(
        "dynamics")]
    assert len(frictions) == 2 * n and np.allclose(frictions, k * np.radians(0.3))
