"""``ujtool locomote``: will the designed robot roll up this tube, how fast, and can the
servos do it? The helical rolling gait simulated in MuJoCo."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import InputError
from ..io.description import load
from ..io.files import check_output_dir, output_folder
from ._app import Status, check_picture, command, out, print_json


@command()
def locomote(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="Robot description (YAML).")],
    tube_inner_diameter: Annotated[float, typer.Option(
        "--tube-inner-diameter", help="Bore of the tube, mm.")],
    frequency: Annotated[float, typer.Option(help="Gait frequency, Hz.")],
    gait: Annotated[str, typer.Option(help="The gait: helical-roll.")] = "helical-roll",
    slope: Annotated[float, typer.Option(help="Slope of the tube, deg (0 horizontal, 90 "
                                              "vertical; negative: downhill).")] = 0.0,
    wall_friction: Annotated[float, typer.Option(
        help="Friction coefficient of the wall (0.8: rubber on printed links).")] = 0.8,
    amplitude: Annotated[float | None, typer.Option(help="Gait amplitude, mm.")] = None,
    amplitude_from: Annotated[Path | None, typer.Option(
        help="Take the gait amplitude from a `design routing` result (routing.json).")] = None,
    cycles: Annotated[float, typer.Option(
        help="Gait cycles at full amplitude (plus half a cycle of ramp in and out).")] = 3.0,
    reverse: Annotated[bool, typer.Option("--reverse", help="Run the gait backwards.")] = False,
    max_slope: Annotated[bool, typer.Option(
        "--max-slope", help="Also find the steepest slope it still climbs (to 1 deg).")] = False,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Write trajectory.csv, scene.xml and locomotion.json here.")] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the robot in the cut-away tube and its advance and roll to this PNG.")
    ] = None,
    animation: Annotated[Path | None, typer.Option(
        help="Write a short animation of the run to this GIF.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Simulate the helical rolling gait in a tube (MuJoCo) and report the advance, slip,
    grip, tendon tensions and whether the servos can do it."""
    from ..dynamics.locomote import (
        GaitRequest,
        check_tube,
        gait_series,
        locomote,
        tube_for,
        write_run,
    )
    from ..dynamics.locomote import max_slope as find_slope
    from ..dynamics.robot import physical_robot

    if gait != "helical-roll":
        raise InputError(f"--gait: must be helical-roll, got {gait!r}")
    inputs = [robot] + ([amplitude_from] if amplitude_from else [])
    if out_dir is not None:
        check_output_dir(out_dir, "--out", inputs, force=True)
    check_picture(plot, "--plot", inputs)
    if animation is not None:
        from ..io.files import check_output_file

        check_output_file(animation, "--animation", inputs, suffixes=(".gif",))
    if amplitude_from is not None:
        if amplitude is not None:
            raise InputError("give --amplitude or --amplitude-from, not both")
        from ..design.routing_output import gait_amplitude_of

        amplitude = gait_amplitude_of(amplitude_from)
    if amplitude is None:
        raise InputError("--gait helical-roll needs --amplitude MM (or --amplitude-from "
                         "routing.json)")
    desc = load(robot)
    check_tube(desc, tube_inner_diameter, slope, wall_friction)
    request = GaitRequest(frequency, amplitude, cycles, reverse)
    gait_series(desc, request)  # the gait's own refusals, before the parts are built
    tube = tube_for(desc, tube_inner_diameter, slope, wall_friction, request)
    with Status("locomote", every=10.0) as status:
        status.update("building parts")
        phys = physical_robot(desc, str(robot))

        def progress(done: float, total: float) -> None:
            status.count(round(done, 1), round(total, 1), "s simulated", stage="simulating")

        run = locomote(phys, tube, request, progress=progress,
                       frames=80 if animation is not None else 0)
        steepest = None
        if max_slope:
            steepest = find_slope(phys, tube_inner_diameter, wall_friction, request,
                                  say=lambda text: status.update(text, "max slope"))
    if steepest is not None:
        from dataclasses import replace

        run = replace(run, max_slope_deg=steepest)
    report = run.to_json()
    if out_dir is not None:
        with output_folder(out_dir) as tmp:
            write_run(run, tmp)
    if plot is not None:
        from ..plots.locomotion import plot_locomotion

        plot_locomotion(run, plot)
    if animation is not None:
        from ..plots.locomotion import animate_locomotion

        animate_locomotion(run, animation)
    if json_out:
        print_json(report)
        return
    _print(report, run.instability, out_dir, plot, animation)


def _print(r: dict, instability: str | None, out_dir: Path | None, plot: Path | None,
           animation: Path | None = None) -> None:
    def f(v: float | None, digits: int = 1) -> str:
        return "n/a" if v is None else f"{v:.{digits}f}"

    t = r["tube"]
    out.print(f"{r['robot']} in a {t['inner_diameter_mm']:g} mm tube at {t['slope_deg']:g} deg, "
              f"wall friction {t['wall_friction']:g}; helical-roll "
              f"{r['gait']['frequency_hz']:g} Hz, amplitude {r['gait']['amplitude_mm']:g} mm"
              + (", reversed" if r["gait"]["reverse"] else ""))
    if instability is not None:
        out.print(f"UNSTABLE simulation ({instability}): no result (docs/locomote.md, "
                  "Numerics)")
        return
    out.print(f"advance {f(r['advance_mm'])} mm in all, {f(r['advance_per_cycle_mm'])} mm per "
              f"cycle ({f(r['speed_mm_s'], 2)} mm/s); no slip "
              f"{f(r['no_slip_advance_per_cycle_mm'])} mm per cycle: slip ratio "
              f"{f(r['slip_ratio'], 2)}")
    out.print(f"the base turns {f(r['roll_deg_per_cycle'], 0)} deg per cycle; helix pitch in "
              f"the tube {f(r['helix_pitch_deg'])} deg; wall normal force "
              f"{f(r['wall_normal_force_n'])} N for a weight of {f(r['weight_n'], 2)} N; grip "
              f"margin {f(r['grip_margin'])}")
    feasible = "yes" if r["servo_feasible"] else "NO"
    out.print(f"tendon tension up to {f(r['max_tendon_tension_n'])} N, servo torque up to "
              f"{f(r['max_servo_torque_nm'], 2)} of {f(r['servo_torque_limit_nm'], 2)} N m: "
              f"the servos can do it: {feasible}"
              + (f" ({r['servo_note']})" if r["servo_note"] else ""))
    if r["max_slope_deg"] is not None:
        out.print(f"steepest slope it climbs: {r['max_slope_deg']:g} deg")
    out.print(f"{f(r['contacts_mean'])} contacts on average; about {f(r['realtime_factor'])}x "
              f"real time (MuJoCo {r['mujoco_version']})")
    if out_dir is not None:
        out.print(f"wrote {out_dir}/trajectory.csv, scene.xml, locomotion.json")
    if plot is not None:
        out.print(f"wrote {plot}")
    if animation is not None:
        out.print(f"wrote {animation}")
