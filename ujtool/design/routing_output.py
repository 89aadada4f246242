"""Writers of `design routing`: the new description (YAML) and the report (Markdown + PNG)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..io.description import HelicalTendon, WaypointTendon, parse_description
from ..io.description_text import dump_description
from ..io.files import atomic_write_text
from ..io.yamlio import load_yaml_text
from .routing import RoutingDesign, friction_sensitivity, passage_summary

NOT_A_HELIX_MM = 2.0  # fit rms (mm) beyond which a pitch says nothing about the shape


def gait_amplitude_of(path: Path) -> float:
    """The helical-roll gait amplitude (mm) of a `design routing` result (routing.json)."""
    from ..errors import InputError

    try:
        data = json.loads(Path(path).read_text())
        value = float(data["gait_amplitude_mm"])
    except OSError:
        raise InputError(f"{path}: cannot read file") from None
    except (ValueError, KeyError, TypeError):
        raise InputError(f"{path}: expected a `ujtool design routing` result with "
                         "gait_amplitude_mm") from None
    return value


def _routing_row(t: HelicalTendon | WaypointTendon) -> str:
    """A row of the report's routing table."""
    assert isinstance(t, HelicalTendon)  # design routing routes every tendon as a helix
    return f"| {t.name} | {t.radius:g} | {t.azimuth:g} | {t.twist:g} |"


def description_text(design: RoutingDesign, source: str) -> str:
    """The new description, headed by comments that say how it was made and which
    actuation forms the helix (the description has no key for an actuation)."""
    req = design.request
    pulls = " ".join(f"--tendon {k}={v:.4f}" for k, v in design.displacements.items())
    head = [
        f"# Tendon routing by `ujtool design routing {source} --helix-pitch {req.pitch_deg:g} "
        f"--tube-inner-diameter {req.tube_inner_diameter:g} --tendon-count {req.tendons}`.",
        f"# Estimated shape under the actuation below: a {design.pitch_deg:.2f} deg helix "
        f"(pitch angle: tangent vs the plane normal",
        f"# to the axis), radius {design.fit.radius_mm:.3f} mm, envelope "
        f"{design.envelope_diameter_mm:.3f} mm in a {req.tube_inner_diameter:g} mm bore.",
        f"# Form it:   ujtool estimate THIS.yaml {pulls}",
        f"# Roll it:   ujtool actuate THIS.yaml --gait helical-roll --amplitude "
        f"{design.gait_amplitude_mm:.4f}",
    ]
    text = "\n".join(head) + "\n" + dump_description(design.robot)
    parse_description(load_yaml_text(text, "<design routing>"),
                      source="<design routing>")  # round-trips
    return text


def write_description(design: RoutingDesign, path: Path, source: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, description_text(design, source))
    return path


def write_report(design: RoutingDesign, folder: Path, *, source: str, out_yaml: str,
                 sensitivity: list[dict[str, Any]] | None = None) -> list[Path]:
    """``report.md``, ``helix.png`` and ``routing.json`` in ``folder``; returns the paths
    written."""
    from ..plots import plot_helix_fit

    folder.mkdir(parents=True, exist_ok=True)
    req, fit = design.request, design.fit
    tube_r, robot_r = req.tube_inner_diameter / 2, design.robot.outer_diameter / 2
    n = len(fit.radial_mm)
    png = plot_helix_fit(
        folder / "helix.png", design.shape.backbone_mm, fit.points(np.linspace(0, n - 1, 400)),
        axis=fit.axis, centre=fit.centre, tube_radius=tube_r, robot_radius=robot_r,
        arc_mm=design.shape.arc_lengths_mm, radial_mm=fit.radial_mm,
        title=f"{design.robot.name}: requested {req.pitch_deg:g} deg, achieved "
              f"{design.pitch_deg:.2f} deg")
    sens = sensitivity if sensitivity is not None else friction_sensitivity(design)
    data = design.to_json()
    gap = design.wall_gap_mm
    rows = [
        ("pitch angle (deg)", f"{req.pitch_deg:g}", f"{design.pitch_deg:.3f}"),
        ("helix radius, centreline (mm)", f"{(req.tube_inner_diameter - 2 * robot_r) / 2:.3f}",
         f"{fit.radius_mm:.3f} (fit), vertices {fit.radial_mm.min():.3f}..."
         f"{fit.radial_mm.max():.3f}"),
        ("envelope diameter (mm)", f"<= {req.tube_inner_diameter:g} (bore)",
         f"{design.envelope_diameter_mm:.3f}"),
        ("gap to the wall (mm)", f"<= {req.wall_tolerance:g} along the length",
         f"{gap.min():.3f}...{gap.max():.3f} (mean {gap.mean():.3f})"),
        ("turns over the length", f">= {req.min_turns:g}", f"{design.turns:.2f}"),
        ("tendon crossings to the joint modules (mm)", ">= 0 (clear)",
         "{:.3f} ({} at joint {})".format(*design.crossing_clearance)),
    ]
    lines = [
        f"# Tendon routing for a {req.pitch_deg:g} deg helix: {design.robot.name}",
        "",
        f"Made by `ujtool design routing {source}` (written: `{out_yaml}`). Pitch angle: the "
        "angle between the helix tangent and the plane normal to the helix axis (0 deg a flat "
        "circle, 90 deg straight). The achieved values come from a least-squares helix fitted "
        "to the estimated backbone (fast estimator, friction "
        f"{design.robot.model.friction:g}).",
        "",
        "| quantity | requested | achieved |",
        "|---|---|---|",
        *[f"| {a} | {b} | {c} |" for a, b, c in rows],
        "",
        f"Helix: {data['handedness']}-handed, fit rms {fit.rms_mm:.3f} mm, "
        f"{data['joints_at_stop']} joint(s) on a stop.",
        "",
        "## Routing",
        "",
        passage_summary(design) + ".",
        "",
        "| tendon | radius (mm) | azimuth at the base (deg) | twist (deg/link) |",
        "|---|---|---|---|",
        *[_routing_row(t) for t in design.robot.tendons],
        "",
        "## Actuation that forms the helix",
        "",
        "| tendon | displacement (mm, > 0 pulls) | state |",
        "|---|---|---|",
        *[f"| {k} | {v:.4f} | {'slack' if k in design.shape.slack else 'taut'} |"
          for k, v in design.displacements.items()],
        "",
        "```",
        f"ujtool estimate {out_yaml} " + " ".join(
            f"--tendon {k}={v:.4f}" for k, v in design.displacements.items()),
        f"ujtool actuate {out_yaml} --gait helical-roll --amplitude "
        f"{design.gait_amplitude_mm:.4f}",
        "```",
        "",
        "The others sit at the helical-roll gait's phase-0 values (amplitude x cos(2 pi i / "
        "k)), so the gait of that amplitude turns this helix about the tube.",
        "",
        "## Sensitivity of the pitch to friction",
        "",
        "The same routing and actuation, estimated at other Capstan coefficients:",
        "",
        "| friction mu | pitch (deg) | helix radius (mm) | envelope (mm) | fit rms (mm) "
        "| reachable |",
        "|---|---|---|---|---|---|",
        *[_sensitivity_row(s) for s in sens],
        "",
        "A pulled tendon loses tension at every way point it wraps around (Capstan), so the "
        "joints near the tip bend less than those near the base and the helix tapers; a fit "
        "rms well above 0.1 mm means the shape is no longer one helix (beyond "
        f"{NOT_A_HELIX_MM:g} mm no pitch is given).",
        "",
        "## Shape",
        "",
        f"![estimated backbone and fitted helix]({png.name})",
        "",
    ]
    if design.notes:
        lines[2:2] = ["", *[f"**Warning:** {note}." for note in design.notes]]
    md = folder / "report.md"
    md.write_text("\n".join(lines))
    # The machine-readable result beside it: `ujtool actuate --amplitude-from` reads it.
    result = folder / "routing.json"
    result.write_text(json.dumps(data, indent=2) + "\n")
    return [md, png, result]


def _sensitivity_row(s: dict[str, Any]) -> str:
    reach = "yes" if s["feasible"] else "no"
    if s["fit_rms_mm"] > NOT_A_HELIX_MM:
        return (f"| {s['friction']:g} | no single helix | - | - | {s['fit_rms_mm']:.3f} "
                f"| {reach} |")
    return (f"| {s['friction']:g} | {s['pitch_deg']:.2f} | {s['helix_radius_mm']:.3f} | "
            f"{s['envelope_diameter_mm']:.3f} | {s['fit_rms_mm']:.3f} | {reach} |")
