"""``ujtool design``: hardware from the robot description (``parts``; more to come)."""
# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer

from ..errors import InputError
from ..io.description import load
from ..io.files import check_output_dir
from ..shapes.forward import estimate
from ._app import CONTEXT, app, err, handles_errors, out, print_json
from .estimate import parse_displacements

design_app = typer.Typer(no_args_is_help=True, context_settings=CONTEXT,
                         help="Design hardware from the robot description: joint modules, "
                              "links, cut patterns.")
app.add_typer(design_app, name="design")


def parts(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    out_dir: Path = typer.Option(..., "--out", help="Folder to write the parts into."),
    pose_from: Path | None = typer.Option(None, "--pose-from", help="Description whose "
                                          "estimate poses assembly.stl (default: ROBOT)."),
    tendon: list[str] = typer.Option([], "--tendon", "-t", metavar="NAME=MM",
                                     help="Pose the assembly at these tendon displacements."),
    json_out: bool = typer.Option(False, "--json",
                                  help="Print the files written and design.json's content as "
                                       "one JSON object on stdout."),
) -> None:
    """Write joint.stl/.3mf/.dxf/.svg/.png, link_NN.stl, base.stl, assembly.stl/.png and
    design.json."""
    from ..design.parts_output import write_parts

    check_output_dir(out_dir, "--out", [p for p in (robot, pose_from) if p is not None],
                     force=True)
    desc = load(robot)
    q = None
    if pose_from is not None and not tendon:
        raise InputError("--pose-from needs at least one --tendon NAME=MM")
    if tendon:
        pose_desc = load(pose_from) if pose_from is not None else desc
        if pose_desc.n_joints != desc.n_joints:
            raise InputError(f"--pose-from {pose_from}: {pose_desc.n_joints} joints, but "
                             f"{robot} has {desc.n_joints}")
        q = np.radians(estimate(pose_desc, parse_displacements(tendon)).joint_angles_deg)
    with err.status("building parts", spinner="dots"):
        written, notes = write_parts(desc, out_dir, source=str(robot), joint_angles=q)
    if json_out:
        import json

        print_json({"files": [{"path": str(p), "what": w} for p, w in written],
                    "design": json.loads((out_dir / "design.json").read_text())})
        return
    for path, what in written:
        out.print(f"{path}  {what}")
    for text in notes:
        err.print(f"note: {text}")
    if q is not None:
        out.print(f"assembly posed at max |angle| {math.degrees(np.abs(q).max()):.2f} deg")


design_app.command("parts")(handles_errors(parts))
