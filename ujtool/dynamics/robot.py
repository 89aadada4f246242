"""A description made physical: its parts built (and checked, as `design parts` checks
them), their bodies, the joints' realized bend limit and the physical numbers of the
``physics`` section, ready for the MJCF and URDF writers."""

from __future__ import annotations

from dataclasses import dataclass

from ..design.parts import Design, build_design
from ..io.description import Robot
from .bodies import Bodies, bodies_of
from .mjcf import DEFAULT_NUMERICS, Numerics, Physical, Placement, physical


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
        """The MJCF text (``scene.scene_xml``): fixed to the world, or placed in a tube."""
        from .scene import scene_xml

        return scene_xml(self, placement, gravity=gravity, numerics=numerics)


def physical_robot(robot: Robot, source: str = "<description>",
                   check: bool = True) -> PhysicalRobot:
    """Build the parts (refusing, with `design parts`' one-line errors, a design it refuses,
    unless ``check`` is False) and the bodies of ``robot``."""
    design = build_design(robot, source, check=check)
    box = design.base.solid.bounding_box()
    centres = [float(box[2] + box[5]) / 2] + [float(v) / 2 for v in robot.link_lengths]
    return PhysicalRobot(robot, design, bodies_of(design),
                         physical(robot, design.findings.bend_limit), centres)
