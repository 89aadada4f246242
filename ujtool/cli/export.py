"""``ujtool export``: the designed robot as a MuJoCo model (MJCF) or a URDF with meshes."""
# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

from pathlib import Path

import typer

from ..io.description import load
from ..io.files import atomic_write_text, check_output_dir, check_output_file, output_folder
from ._app import CONTEXT, app, err, handles_errors, out

export_app = typer.Typer(no_args_is_help=True, context_settings=CONTEXT,
                         help="Export the designed robot for simulators and ROS: MJCF "
                              "(MuJoCo) or URDF with its part meshes.")
app.add_typer(export_app, name="export")


def mjcf(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    out_file: Path = typer.Option(..., "--out", help="MJCF file to write (robot.xml)."),
    tube_inner_diameter: float | None = typer.Option(
        None, "--tube-inner-diameter", help="Put the robot, free, in a straight tube of this "
        "bore (mm); without it the base is fixed to the world."),
    slope: float | None = typer.Option(None, "--slope", help="With a tube: its slope, deg "
                                       "(0 horizontal, 90 vertical)."),
    tube_material: str | None = typer.Option(
        None, "--tube-material", help="With a tube: its wall (rubber, pvc, steel; default "
        "rubber)."),
    wall_friction: float | None = typer.Option(
        None, "--wall-friction", help="With a tube: the wall's friction coefficient "
        "(default: the material's)."),
) -> None:
    """Write the robot as MJCF: a body per link with the parts' masses, two hinges per
    universal joint, spatial tendons through every way point, pull-only servo actuators;
    with a tube, the robot lies free in it, on a ring of wall capsules."""
    from ..dynamics.locomote import exported_scene
    from ..dynamics.robot import physical_robot
    from ..dynamics.tube import Tube
    from ..errors import InputError

    check_output_file(out_file, "--out", [robot], suffixes=(".xml",))
    if tube_inner_diameter is None:
        given = [n for n, v in (("--slope", slope), ("--tube-material", tube_material),
                                ("--wall-friction", wall_friction)) if v is not None]
        if given:
            raise InputError(f"{given[0]} describes the tube: give --tube-inner-diameter too")
    tube = None if tube_inner_diameter is None else Tube(
        tube_inner_diameter, slope or 0.0, tube_material or "rubber", wall_friction)
    desc = load(robot)
    if tube is not None:
        tube.check_fits(desc.outer_diameter)
    with err.status("building parts", spinner="dots"):
        phys = physical_robot(desc, str(robot))
    xml, wall = exported_scene(phys, tube)
    atomic_write_text(out_file, xml)
    out.print(f"{out_file}  {desc.n_joints} links, {2 * desc.n_joints} hinges, "
              f"{len(desc.tendons)} tendons, {len(phys.physical.max_tension)} actuators, "
              f"{phys.bodies.total_mass_g:.3f} g"
              + ("" if wall is None else f"; in a {wall.tube.inner_diameter:g} mm "
                 f"{wall.tube.material} tube of {wall.segments} capsules at "
                 f"{wall.tube.slope_deg:g} deg"))


def urdf(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    out_dir: Path = typer.Option(..., "--out", help="Folder to write robot.urdf and "
                                 "meshes/ into."),
) -> None:
    """Write robot.urdf (two revolute joints per universal joint) and the part meshes."""
    from ..dynamics.robot import physical_robot
    from ..dynamics.urdf import write_urdf

    check_output_dir(out_dir, "--out", [robot], force=True)
    desc = load(robot)
    with err.status("building parts", spinner="dots"):
        phys = physical_robot(desc, str(robot))
    with output_folder(out_dir) as tmp:
        files = write_urdf(phys, tmp)
    for path, what in files:
        out.print(f"{out_dir / path.relative_to(tmp)}  {what}")


export_app.command("mjcf")(handles_errors(mjcf))
export_app.command("urdf")(handles_errors(urdf))
