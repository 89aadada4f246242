"""Build every part of a robot from its description: the one entry point of `design parts`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import manifold3d as mf
import numpy as np

from ..io.description import Robot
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


@dataclass(frozen=True)
class Placement:
    """One part of the assembly: ``kind`` joint/link/base, its number (joint k or link k,
    1-based; 0 for the base), and the rigid motion taking its own frame to the world."""

    kind: str
    number: int
    part: Part
    rotation: np.ndarray
    origin: np.ndarray

    def solid(self) -> mf.Manifold:
        return self.part.solid.transform(np.column_stack([self.rotation, self.origin]))


def placements(design: Design, joint_angles: np.ndarray | None = None) -> list[Placement]:
    """Every part with its pose at joint angles (rad, [alpha_1, beta_1, ...]; default
    straight): the base at the base frame; joint k's module turned by alpha_k about link
    k-1's x axis, R_{k-1} Rx(alpha_k), at joint k; link k at its SPEC frame R_k."""
    n = design.robot.n_joints
    q = np.zeros(2 * n) if joint_angles is None else np.asarray(joint_angles, dtype=float)
    frames, origins = link_frames(q, design.robot.link_lengths)
    out = [Placement("base", 0, design.base, np.eye(3), np.zeros(3))]
    previous = np.eye(3)
    for k in range(n):
        out.append(Placement("joint", k + 1, design.joint, previous @ rot_x(q[2 * k]),
                             origins[k]))
        out.append(Placement("link", k + 1, design.links[design.link_of[k]], frames[k],
                             origins[k]))
        previous = frames[k]
    return out


def pose_assembly(design: Design, joint_angles: np.ndarray | None = None) -> mf.Manifold:
    """All parts posed at joint angles (rad, [alpha_1, beta_1, ...]; default straight)."""
    return mf.Manifold.batch_boolean([p.solid() for p in placements(design, joint_angles)],
                                     mf.OpType.Add)
