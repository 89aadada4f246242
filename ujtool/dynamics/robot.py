"""A description made physical: its parts built (and checked, as `design parts` checks
them), their bodies, the joints' realized bend limit and the physical numbers of the
``physics`` section, ready for the MJCF and URDF writers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..design.parts import Design, build_design
from ..io.description import Robot
from .bodies import Bodies, bodies_of
from .contact import Hertz, soft_constraint
from .mjcf import (
    DEFAULT_NUMERICS,
    NOMINAL_CONTACT_N,
    STOP_STIFFNESS,
    Numerics,
    Physical,
    Placement,
    Softness,
    build_mjcf,
    physical,
)

#: A joint stop's mode turns at most this many radians per step (half the contacts'
#: bound: the stops are the stiffest constraints of the chain).
STOP_OMEGA_STEPS = 0.25


@dataclass(frozen=True)
class PhysicalRobot:
    """The robot's parts, bodies and physical numbers."""

    robot: Robot
    design: Design
    bodies: Bodies
    physical: Physical
    contact_centres: list[float]  # per body (base, links): contact sphere height, mm

    @property
    def contact_radius_mm(self) -> float:
        return self.robot.outer_diameter / 2

    def mjcf(self, placement: Placement | None = None, *, gravity: bool = True,
             numerics: Numerics = DEFAULT_NUMERICS) -> str:
        """The MJCF text, fixed to the world or placed in a tube, with the joint stops' and
        wall contacts' physical stiffnesses. MuJoCo's soft constraints are specified per
        unit of their degree of freedom's inverse inertia (``contact.soft_constraint``),
        which MuJoCo computes when it compiles the model (``body_invweight0``,
        ``dof_invweight0``): so the scene is compiled once with MuJoCo's defaults to read
        them, and written again with the stiffnesses mapped through them."""
        import mujoco

        from .stepping import caught_warnings

        args: dict[str, Any] = {"placement": placement, "gravity": gravity,
                                "contact_centres": self.contact_centres, "numerics": numerics}
        first = build_mjcf(self.robot, self.bodies, self.physical, **args)
        with caught_warnings():
            model = mujoco.MjModel.from_xml_string(first)
        soft = self._softness(model, numerics, placement)
        return build_mjcf(self.robot, self.bodies, self.physical, softness=soft, **args)

    def _softness(self, model: Any, numerics: Numerics, placement: Placement | None
                  ) -> Softness:
        """The stops' and contacts' MuJoCo parameters for a compiled first pass."""
        n = self.robot.n_joints
        stops = []
        for k in range(n):
            for label in ("alpha", "beta"):
                dof = model.jnt_dofadr[model.joint(f"{label}{k + 1}").id]
                stops.append(soft_constraint(
                    STOP_STIFFNESS * float(self.physical.stiffness[k]),
                    float(model.dof_invweight0[dof]), numerics.timestep,
                    omega_steps=STOP_OMEGA_STEPS))
        if placement is None:
            return Softness(stops)
        tube = placement.wall.tube
        hertz = Hertz.of(tube.wall, tube.radius, self.contact_radius_mm)
        names = ["base"] + [f"link{k + 1}" for k in range(n)]
        return Softness(stops, [hertz.contact(NOMINAL_CONTACT_N,
                                              float(model.body_invweight0[model.body(b).id, 0]),
                                              numerics.timestep) for b in names])


def physical_robot(robot: Robot, source: str = "<description>",
                   check: bool = True) -> PhysicalRobot:
    """Build the parts (refusing, with `design parts`' one-line errors, a design it refuses,
    unless ``check`` is False) and the bodies of ``robot``."""
    design = build_design(robot, source, check=check)
    box = design.base.solid.bounding_box()
    centres = [float(box[2] + box[5]) / 2] + [float(v) / 2 for v in robot.link_lengths]
    return PhysicalRobot(robot, design, bodies_of(design),
                         physical(robot, design.findings.bend_limit), centres)
