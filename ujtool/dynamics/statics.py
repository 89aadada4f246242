"""The exported chain at rest: the shape MuJoCo settles to under tendon displacements, base
fixed, gravity off. Its statics are those of ujtool's model with friction 0 (the tendons
slide freely in MuJoCo) and the tendon compliance of the export (``model.stretch`` = joint
stiffness / tendon stiffness), which ``frictionless_model`` gives; the tests compare them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConvergenceError
from ..model.chain import Chain
from .mjcf import MM
from .robot import PhysicalRobot
from .stepping import caught_warnings, divergence

Array = NDArray[np.float64]

#: While settling, every joint axis is damped with this many seconds times its stiffness:
#: near critical for the chain's slowest bending mode, so it comes to rest in a few
#: seconds (the rest shape does not depend on damping).
SETTLE_DAMPING_S = 0.3


@dataclass(frozen=True)
class Rest:
    """A settled shape: joint angles (2n,) rad in ujtool's order, tip (3,) mm in the base
    frame, tendon displacements (m,) mm, and the largest joint speed left (rad/s)."""

    joint_angles: Array
    tip_mm: Array
    displacement_mm: Array
    residual_speed: float


def frictionless_model(phys: PhysicalRobot) -> Chain:
    """ujtool's model of the exported chain: friction 0, the export's tendon compliance, the
    description's stiffness and set bend (no loads: the statics have no gravity; the joints
    frictionless)."""
    robot = phys.robot
    stretch = robot.joint_stiffness_nmm / (phys.physical.tendon_kp / 1e3)
    return robot.to_model().replace(friction=0.0, stretch=stretch, link_weight=None,
                                    tip_force=None, joint_friction=0.0, extra_stretch=None,
                                    marker=None)


def settle(phys: PhysicalRobot, displacements: ArrayLike, *, seconds: float = 6.0,
           speed_tol: float = 1e-4) -> Rest:
    """Hold the servo tendons at ``displacements`` (mm, in ``actuators.servos`` order) from
    the straight robot until the chain is at rest (every joint slower than ``speed_tol``
    rad/s) or ``seconds`` of simulated time have passed."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(phys.mjcf(gravity=False))
    data = mujoco.MjData(model)
    names = list(phys.physical.max_tension)
    d = np.asarray(displacements, dtype=float)
    data.ctrl[:] = [phys.physical.rest_length[n] - v * MM for n, v in zip(names, d, strict=True)]
    model.dof_damping[:] = SETTLE_DAMPING_S * np.repeat(phys.physical.stiffness, 2)
    steps = int(round(0.05 / model.opt.timestep))
    speed = np.inf
    with caught_warnings():
        while data.time < seconds:
            before = data.time
            mujoco.mj_step(model, data, nstep=steps)
            if (why := divergence(data)) is not None:  # data.time restarted at the reset
                raise ConvergenceError(f"{phys.robot.name}: the chain did not settle: {why} "
                                       f"between t = {before:.4g} and "
                                       f"{before + steps * model.opt.timestep:.4g} s")
            speed = float(np.abs(data.qvel).max())
            if speed < speed_tol:
                break
    lengths = np.array([data.ten_length[model.tendon(n).id] for n in phys.robot.tendon_names])
    rest = np.array([phys.physical.rest_length[n] for n in phys.robot.tendon_names])
    return Rest(np.asarray(data.qpos, dtype=float).copy(), data.site("tip").xpos / MM,
                (rest - lengths) / MM, speed)
