"""Write every file of `design parts` into a folder; nothing is written if a check fails,
and the files appear together (a failure or interruption while writing leaves none)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..io.description import Robot
from ..io.files import output_folder
from .crossings import crossing_clearance
from .export import export_3mf, export_dxf, export_json, export_stl, export_svg
from .parts import Design, build_design, pose_assembly


def summary(design: Design, joint_angles: np.ndarray | None = None) -> dict:
    """design.json: part list with counts, volumes and masses, and what the checks found;
    with ``joint_angles`` (the assembly's pose, rad) also the tendon crossings there."""
    geom, f = design.geometry, design.findings
    parts = [design.joint, design.base, *design.links]
    posed = None
    if joint_angles is not None:
        spare, name, joint = crossing_clearance(design.robot, joint_angles, geom)
        posed = {"max_joint_angle_deg": round(math.degrees(float(np.abs(joint_angles).max())), 3),
                 "tendon_crossing_clearance_mm": round(spare, 4),
                 "closest_tendon": name, "at_joint": joint}
    info = {
        "robot": design.robot.name,
        "parts": [{"name": p.name, "file": f"{p.name}.stl", "count": p.count,
                   "links": p.members or None, "volume_mm3": round(p.volume_mm3, 3),
                   "density_g_cm3": p.density, "mass_g": round(p.mass_g, 4)} for p in parts],
        "total_mass_g": round(sum(p.mass_g * p.count for p in parts), 3),
        "bend_limit_deg": {"described": design.robot.joint.bend_limit,
                           "realized": round(math.degrees(f.bend_limit), 4)},
        "min_web_mm": round(f.min_web, 4),
        "min_wall_mm": round(f.min_wall, 4),
        "narrowest_slot_mm": round(f.narrowest_slot, 4),
        "lobe_retention_mm": round(2 * geom.lobe_radius - f.narrowest_slot, 4),
        "tendon_passage": f.passage,
        "tendon_passage_clearance_mm": round(f.passage_clearance, 4),
        "tendon_passage_clear_to_deg": round(math.degrees(f.passage_clear_to), 2),
        "first_tendon_contact": None if f.first_contact is None else {
            "tendon": f.first_contact[0], "joint": f.first_contact[1]},
        "link_inner_diameter_mm": round(2 * geom.r_link_inner, 4),
        "link_outer_diameter_mm": round(2 * geom.r_link_outer, 4),
        "link_flange_contact_deg": round(math.degrees(f.flange_contact), 2),
        "joint": {"axis_offset_mm": 0.0, "link_face_mm": round(geom.face, 4),
                  "half_gap_mm": design.robot.joint.half_gap,
                  "min_half_gap_mm": round(geom.min_face, 4),
                  "socket_web_mm": round(geom.socket_web_realized, 4),
                  "pivot_radius_mm": geom.lobe_radius, "socket_radius_mm": geom.socket_radius,
                  "module_height_mm": round(_height(design.joint.solid), 4)},
        "pose": posed,
    }
    info["notes"] = design_notes(design, posed)
    return info


def design_notes(design: Design, posed: dict | None = None) -> list[str]:
    """What a builder should know that is not a failed check."""
    f = design.findings
    notes = []
    if posed is not None and posed["tendon_crossing_clearance_mm"] < 0:
        notes.append(f"at the assembly's pose tendon {posed['closest_tendon']} touches joint "
                     f"{posed['at_joint']}'s module (its crossing reaches "
                     f"{-posed['tendon_crossing_clearance_mm']:.2f} mm into it)")
    slot, lobe = f.narrowest_slot, 2 * design.geometry.lobe_radius
    if slot >= lobe:
        notes.append(f"the neck slots leave their sockets {slot:.3f} mm wide (at the bore), "
                     f"no narrower than the {lobe:g} mm lobes: a lobe is held in its socket only "
                     "while the tendons press the joint together; a narrower "
                     "manufacturing.neck_width or a larger pivot_radius would snap it in")
    if f.first_contact is None or not math.isfinite(f.passage_clear_to):
        return notes
    name, joint = f.first_contact
    return notes + [f"past {math.degrees(f.passage_clear_to):.2f} deg of bend (about both axes) "
            f"tendon {name} touches joint {joint}'s module bore: the straight crossings the "
            "model assumes hold up to there; tendons closer to the axis, a smaller "
            "joint.half_gap or tendons outside the module (manufacturing.link_outer_diameter) "
            "keep clear longer"]


def _height(solid) -> float:
    box = solid.bounding_box()
    return float(box[5] - box[2])


def write_parts(robot: Robot, out_dir: Path, source: str = "<description>",
                joint_angles: np.ndarray | None = None
                ) -> tuple[list[tuple[Path, str]], list[str]]:
    """Build, then write; returns (path, description) of every file written, and the
    design notes (as in design.json)."""
    design = build_design(robot, source)  # raises before anything is written
    assembly = pose_assembly(design, joint_angles)
    files: list[tuple[str, str]] = []
    with output_folder(out_dir) as tmp:

        def note(name: str, what: str) -> Path:
            files.append((name, what))
            return tmp / name

        g = design.geometry
        export_stl(design.joint.solid, note("joint.stl", f"joint module x{design.joint.count}"))
        export_3mf(design.joint.solid, note("joint.3mf", "joint module (3MF, mm)"), "joint")
        export_dxf(g, note("joint.dxf", "unrolled cut pattern, mm, layer CUT"))
        export_svg(g, note("joint.svg", "unrolled cut pattern drawing"))
        from .pictures import plot_assembly_views, plot_joint_pattern

        plot_joint_pattern(note("joint.png", "unrolled cut pattern with its dimensions"), g,
                           title=f"joint.dxf of {robot.name}: the unrolled joint module, "
                                 f"\N{LATIN CAPITAL LETTER O WITH STROKE}"
                                 f"{robot.tube.outer_diameter:g}/{robot.tube.inner_diameter:g} "
                                 f"tube, {robot.joint.bend_limit:g}\N{DEGREE SIGN} bend limit "
                                 "(mm)")
        export_stl(design.base.solid, note("base.stl", "base adapter (joint 1's x-axis lobes)"))
        for p in design.links:
            export_stl(p.solid, note(f"{p.name}.stl", f"link x{p.count} (links "
                                     f"{', '.join(map(str, p.members))})"))
        export_stl(assembly, note("assembly.stl", "whole robot, posed"))
        plot_assembly_views(note("assembly.png", "rendered assembly: three views, a joint "
                                 "close-up, the tendon paths"), design, joint_angles)
        info = summary(design, joint_angles)
        export_json(info, note("design.json", "part list, masses, checks"))
    return [(out_dir / name, what) for name, what in files], info["notes"]
