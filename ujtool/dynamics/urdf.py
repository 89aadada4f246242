"""The designed robot as a URDF with its part meshes (`ujtool export urdf`), for ROS/RViz.

URDF joints have one axis each, so each universal joint k is two revolute joints with a
light link between them: ``alpha_k`` about the proximal link's x axis (parent: the link
before, origin at joint k's centre), then ``beta_k`` about y of ``cross_k`` (the frame
turned by alpha_k), whose child is ``link_k``. ``link_k``'s frame is then ujtool's link frame
R_k = R_{k-1} Rx(alpha_k) Ry(beta_k) at joint k (docs/model.md). The joint module turns with
alpha_k alone (as `design parts` poses it), so its mesh is ``cross_k``'s visual. Masses
and inertias are the bodies' (the module's split between its links); ``cross_k`` carries
1 mg, which URDF readers such as MuJoCo's need for a moving link. Meshes are the parts'
STL files in millimetres, scaled by 0.001 in the URDF; everything else is SI.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..design.export import export_stl
from .mjcf import MM, numbers
from .robot import PhysicalRobot

#: Mass (kg) and inertia (kg m^2) of the light link between a universal joint's two axes.
CROSS_MASS = 1e-6
CROSS_INERTIA = 1e-12


def _inertial(link: ET.Element, mass_kg: float, com_m: tuple[float, ...],
              inertia: tuple[float, ...]) -> None:
    el = ET.SubElement(link, "inertial")
    ET.SubElement(el, "origin", xyz=numbers(com_m), rpy="0 0 0")
    ET.SubElement(el, "mass", value=f"{mass_kg:.10g}")
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    ET.SubElement(el, "inertia", ixx=f"{ixx:.10g}", ixy=f"{ixy:.10g}", ixz=f"{ixz:.10g}",
                  iyy=f"{iyy:.10g}", iyz=f"{iyz:.10g}", izz=f"{izz:.10g}")


def _mesh(link: ET.Element, filename: str) -> None:
    for tag in ("visual", "collision"):
        el = ET.SubElement(link, tag)
        ET.SubElement(el, "origin", xyz="0 0 0", rpy="0 0 0")
        geometry = ET.SubElement(el, "geometry")
        ET.SubElement(geometry, "mesh", filename=filename, scale="0.001 0.001 0.001")


def build_urdf(phys: PhysicalRobot, mesh_dir: str = "meshes") -> str:
    """The URDF text; meshes referred to as ``mesh_dir/<part>.stl`` (relative)."""
    robot = phys.robot
    design = phys.design
    root = ET.Element("robot", name=robot.name)
    # MuJoCo's URDF compiler reads this (ROS's parsers ignore it): where the meshes are.
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(mj, "compiler", meshdir=mesh_dir, strippath="true", discardvisual="true")
    lengths = robot.link_lengths
    limit = phys.physical.bend_limit_rad
    damping = phys.physical.damping

    def link(name: str, index: int | None, mesh: str | None) -> None:
        el = ET.SubElement(root, "link", name=name)
        if index is None:
            _inertial(el, CROSS_MASS, (0.0, 0.0, 0.0),
                      (CROSS_INERTIA, CROSS_INERTIA, CROSS_INERTIA, 0.0, 0.0, 0.0))
        else:
            p = phys.bodies.properties[index]
            mass, com, inertia = p.si()
            _inertial(el, mass, tuple(float(v) for v in com), inertia)
        if mesh is not None:
            _mesh(el, f"{mesh_dir}/{mesh}.stl")

    def joint(name: str, parent: str, child: str, origin_mm: tuple[float, float, float],
              axis: str, stiffness: float) -> None:
        el = ET.SubElement(root, "joint", name=name, type="revolute")
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        ET.SubElement(el, "origin", xyz=numbers(origin_mm, MM), rpy="0 0 0")
        ET.SubElement(el, "axis", xyz=axis)
        ET.SubElement(el, "limit", lower=f"{-limit:.12g}", upper=f"{limit:.12g}",
                      effort=f"{stiffness * limit:.10g}", velocity="10")
        ET.SubElement(el, "dynamics", damping=f"{damping:.10g}",
                      friction=f"{phys.physical.friction_torque:.10g}")

    link("base", 0, "base")
    parent = "base"
    for k in range(robot.n_joints):
        origin = (0.0, 0.0, 0.0 if k == 0 else float(lengths[k - 1]))
        stiffness = float(phys.physical.stiffness[k])
        link(f"cross_{k + 1}", None, "joint")
        link(f"link_{k + 1}", k + 1, design.links[design.link_of[k]].name)
        joint(f"alpha_{k + 1}", parent, f"cross_{k + 1}", origin, "1 0 0", stiffness)
        joint(f"beta_{k + 1}", f"cross_{k + 1}", f"link_{k + 1}", (0.0, 0.0, 0.0), "0 1 0",
              stiffness)
        parent = f"link_{k + 1}"
    ET.SubElement(root, "link", name="tip")  # a frame: no mass
    el = ET.SubElement(root, "joint", name="tip", type="fixed")
    ET.SubElement(el, "parent", link=parent)
    ET.SubElement(el, "child", link="tip")
    ET.SubElement(el, "origin", xyz=numbers((0.0, 0.0, float(lengths[-1])), MM), rpy="0 0 0")
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(phys: PhysicalRobot, folder: Path) -> list[tuple[Path, str]]:
    """``robot.urdf`` and ``meshes/*.stl`` into ``folder`` (a staging folder: the caller
    moves it into place whole). Returns (path, what) of every file."""
    design = phys.design
    meshes = folder / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    files = [(folder / "robot.urdf", "the robot: links, universal joints as two revolute "
              "joints, masses, inertias, limits")]
    (folder / "robot.urdf").write_text(build_urdf(phys))
    for part in (design.base, design.joint, *design.links):
        export_stl(part.solid, meshes / f"{part.name}.stl")
        files.append((meshes / f"{part.name}.stl", f"mesh of {part.name} (mm)"))
    return files
