"""Build every part of a robot from its description: the one entry point of `design parts`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import manifold3d as mf
import numpy as np

from ..description import Robot
from ..model.kinematics import link_frames, rot_x
from .checks import Findings, check_design
from .joint import JointGeometry, module_solid
from .links import LinkSpec, link_solid, link_specs


@dataclass
class Part:
    name: str
    solid: mf.Manifold
    count: int
    density: float  # g/cm^3
    members: list[int] = field(default_factory=list)  # link indices (1-based) using it

    @property
    def volume_mm3(self) -> float:
        return float(self.solid.volume())

    @property
    def mass_g(self) -> float:
        return self.volume_mm3 * self.density / 1000.0


@dataclass
class Design:
    robot: Robot
    geometry: JointGeometry
    specs: list[LinkSpec]
    findings: Findings
    joint: Part
    base: Part
    links: list[Part]
    link_of: list[int]  # for link k (0-based): index into ``links``


def build_design(robot: Robot, source: str = "<description>", check: bool = True) -> Design:
    """Check the description and build the joint module, the base and each distinct link."""
    geom = JointGeometry.from_robot(robot)
    specs = link_specs(robot, geom)
    findings = (check_design(robot, geom, specs, source) if check else
                Findings(math.nan, math.nan, geom.realized_bend_limit(), geom.narrowest_slot()))
    man = robot.manufacturing
    r = man.tendon_channel_diameter / 2
    joint = Part("joint", module_solid(geom), robot.n_joints, man.joint_density)
    base = Part("base", link_solid(specs[0], geom, r), 1, man.link_density)
    parts: list[Part] = []
    keys: dict[tuple, int] = {}
    link_of = []
    for k, spec in enumerate(specs[1:]):
        key = spec.key()
        if key not in keys:
            keys[key] = len(parts)
            parts.append(Part(spec.name, link_solid(spec, geom, r), 0, man.link_density))
        idx = keys[key]
        parts[idx].count += 1
        parts[idx].members.append(k + 1)
        link_of.append(idx)
    return Design(robot, geom, specs, findings, joint, base, parts, link_of)


def pose_assembly(design: Design, joint_angles: np.ndarray | None = None) -> mf.Manifold:
    """All parts posed at joint angles (rad, [alpha_1, beta_1, ...]; default straight)."""
    n = design.robot.n_joints
    q = np.zeros(2 * n) if joint_angles is None else np.asarray(joint_angles, dtype=float)
    frames, origins = link_frames(q, design.robot.link_lengths)
    placed = [design.base.solid]
    previous = np.eye(3)
    for k in range(n):
        module_frame = previous @ rot_x(q[2 * k])
        placed.append(design.joint.solid.transform(np.column_stack([module_frame, origins[k]])))
        link = design.links[design.link_of[k]].solid
        placed.append(link.transform(np.column_stack([frames[k], origins[k]])))
        previous = frames[k]
    return mf.Manifold.batch_boolean(placed, mf.OpType.Add)
