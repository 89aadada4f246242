"""``ujtool design routing``: tendon routing for a helix of chosen pitch in a narrow tube."""
# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

from pathlib import Path

import typer

from ..io.description import load
from ..io.files import check_output_dir, check_output_file, output_folder
from ._app import err, handles_errors, out, print_json
from .design import design_app


def routing(
    robot: Path = typer.Argument(..., metavar="ROBOT",
                                 help="Robot description (YAML) to route."),
    helix_pitch: float = typer.Option(
        ..., "--helix-pitch", metavar="DEG",
        help="Pitch angle of the helix: the angle between the helix tangent and the plane "
             "normal to the helix axis (0 deg a flat circle, 90 deg straight)."),
    tube_inner_diameter: float = typer.Option(
        ..., "--tube-inner-diameter", metavar="MM",
        help="Bore of the tube to move in; the helix's envelope (robot diameter included) "
             "touches it along the length."),
    tendons: int = typer.Option(3, "--tendon-count", "--tendons", metavar="K",
                                help="Helical tendons to route, 360/K deg apart (--tendons is "
                                     "the old name)."),
    out_yaml: Path = typer.Option(..., "--out", help="Write the routed description here."),
    report: Path | None = typer.Option(None, "--report", metavar="DIR",
                                       help="Write report.md and helix.png here."),
    min_turns: float = typer.Option(1.0, "--min-turns",
                                    help="Fewest helix turns over the robot's length."),
    wall_tolerance: float = typer.Option(
        0.5, "--wall-tolerance", metavar="MM",
        help="Largest gap to the bore counted as pressing on the wall (warned beyond)."),
    json_out: bool = typer.Option(False, "--json", help="Print the result as one JSON object."),
) -> None:
    """Route the tendons so that the estimated shape is a helix of the given pitch angle
    pressing on the bore of the tube; write the description and the actuation forming it.

    Pitch angle: between the helix tangent and the plane normal to the helix axis (0 deg a
    flat circle, 90 deg straight)."""
    from ..design.routing import Request, design_routing, friction_sensitivity, passage_summary
    from ..design.routing_output import write_description, write_report

    check_output_file(out_yaml, "--out", [robot], suffixes=(".yaml", ".yml"))
    if report is not None:
        check_output_dir(report, "--report", [robot, out_yaml], force=True)
    desc = load(robot)
    request = Request(helix_pitch, tube_inner_diameter, tendons, min_turns, wall_tolerance)
    with err.status("searching the routing", spinner="dots"):
        design = design_routing(desc, request)
        sensitivity = friction_sensitivity(design)
    written = [out_yaml]
    if report is None:
        write_description(design, out_yaml, str(robot))
    else:
        with output_folder(report) as folder:
            names = write_report(design, folder, source=str(robot), out_yaml=str(out_yaml),
                                 sensitivity=sensitivity)
            write_description(design, out_yaml, str(robot))
        written += [report / p.name for p in names]
    if json_out:
        data = design.to_json()
        data["friction_sensitivity"] = [{k: (round(v, 4) if isinstance(v, float) else v)
                                         for k, v in s.items()} for s in sensitivity]
        data["written"] = [str(p) for p in written]
        print_json(data)
        return
    gap = design.wall_gap_mm
    r = design.routing
    out.print(f"pitch {design.pitch_deg:.2f} deg (requested {helix_pitch:g}), helix radius "
              f"{design.fit.radius_mm:.3f} mm, envelope {design.envelope_diameter_mm:.3f} mm "
              f"in a {tube_inner_diameter:g} mm bore (gap {gap.min():.3f}..{gap.max():.3f} mm)")
    out.print(f"routing: {len(design.robot.tendons)} tendons at radius {r.radius_mm:.3f} mm, "
              f"twist {r.twist_deg:.3f} deg/link, first at {r.azimuth_deg:g} deg")
    out.print("actuation: " + "  ".join(f"{k}={v:.4f}" for k, v in design.displacements.items())
              + f" mm   (gait amplitude {design.gait_amplitude_mm:.4f} mm)")
    out.print(passage_summary(design))
    for path in written:
        err.print(f"wrote {path}")


design_app.command("routing")(handles_errors(routing))
