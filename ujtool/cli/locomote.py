"""``ujtool locomote``: will the designed robot roll up this tube, how fast, and can the
servos do it? The helical rolling gait simulated in MuJoCo; ``--pull-out``: the grip test
a lab runs with a spring scale."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from ..dynamics.contact import MATERIALS
from ..errors import InputError
from ._app import Status, check_picture, command, out, print_json

MATERIAL_HELP = ", ".join(f"{k} ({m.wall_friction:g})" for k, m in MATERIALS.items())


@command()
def locomote(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="Robot description (YAML).")],
    tube_inner_diameter: Annotated[float, typer.Option(
        "--tube-inner-diameter", help="Bore of the tube, mm.")],
    frequency: Annotated[float | None, typer.Option(
        help="Gait frequency, Hz (not with --pull-out).")] = None,
    gait: Annotated[str, typer.Option(help="The gait: helical-roll.")] = "helical-roll",
    slope: Annotated[float, typer.Option(help="Slope of the tube, deg (0 horizontal, 90 "
                                              "vertical; negative: downhill).")] = 0.0,
    tube_material: Annotated[str, typer.Option(
        help=f"The wall: its stiffness and default friction: {MATERIAL_HELP}.")] = "rubber",
    wall_friction: Annotated[float | None, typer.Option(
        help="Friction coefficient of the wall (default: the material's).")] = None,
    amplitude: Annotated[float | None, typer.Option(help="Gait amplitude, mm.")] = None,
    amplitude_from: Annotated[Path | None, typer.Option(
        help="Take the gait amplitude from a `design routing` result (routing.json).")] = None,
    gait_from: Annotated[Path | None, typer.Option(
        help="Take the gait (amplitude, frequency, cycles) from a gait file: the gait.json "
             "`design for-tube` writes.")] = None,
    cycles: Annotated[float | None, typer.Option(
        help="Gait cycles at full amplitude (after half a cycle of ramp in; default 3, or "
             "the --gait-from file's).")] = None,
    reverse: Annotated[bool, typer.Option("--reverse", help="Run the gait backwards.")] = False,
    no_tether: Annotated[bool, typer.Option(
        "--no-tether", help="Leave the tether out (its weight, drag and twist).")] = False,
    max_slope: Annotated[bool, typer.Option(
        "--max-slope", help="Also find the steepest slope it climbs (to 1 deg).")] = False,
    check_numerics: Annotated[bool, typer.Option(
        "--check-numerics", help="Run again at half the time step and report the change.")
    ] = False,
    pull_out: Annotated[bool, typer.Option(
        "--pull-out", help="The grip test: hold the gait's pose and drag the robot out of "
                           "the tube with a spring scale.")] = False,
    pull_out_measured: Annotated[float | None, typer.Option(
        help="With --pull-out: the force measured on the real robot (N); fit the wall "
             "friction that reproduces it.")] = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Write trajectory.csv, scene.xml and locomotion.json here.")] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the robot in the cut-away tube and its advance and roll to this PNG.")
    ] = None,
    animation: Annotated[Path | None, typer.Option(
        help="Write a short animation of the run to this GIF.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Simulate the helical rolling gait in a tube (MuJoCo) and report the outcome, advance,
    slip, grip, tendon tensions and whether the servos can do it."""
    from ..dynamics.tube import Tube
    from ..io.description import load

    inputs = [robot] + [p for p in (amplitude_from, gait_from) if p is not None]
    _check_outputs(out_dir, plot, animation, inputs)
    if gait_from is not None:
        amplitude, frequency, cycles = _gait_from(gait_from, amplitude, amplitude_from,
                                                  frequency, cycles)
    amplitude = _amplitude(amplitude, amplitude_from)
    cycles = 3.0 if cycles is None else cycles
    tube = Tube(tube_inner_diameter, slope, tube_material, wall_friction)
    desc = load(robot)
    if pull_out or pull_out_measured is not None:
        _pull_out(desc, robot, tube, amplitude, pull_out_measured, json_out,
                  [None if gait_from else frequency, out_dir, plot, animation,
                   max_slope or check_numerics or None])
        return
    from ..dynamics.locomote import GaitRequest, Options, check_request

    if gait != "helical-roll":
        raise InputError(f"--gait: must be helical-roll, got {gait!r}")
    if frequency is None:
        raise InputError("--frequency HZ is needed (unless --pull-out)")
    request = GaitRequest(frequency, amplitude, cycles, reverse)
    check_request(desc, tube, request)  # every refusal, before the parts are built
    run = _simulate(desc, robot, tube, request, Options(tether=not no_tether,
                                                        frames=80 if animation else 0),
                    max_slope, check_numerics)
    _write(run, out_dir, plot, animation)
    if json_out:
        print_json(run.to_json())
        return
    _print(run, out_dir, plot, animation)


def _check_outputs(out_dir: Path | None, plot: Path | None, animation: Path | None,
                   inputs: list[Path]) -> None:
    from ..io.files import check_output_dir, check_output_file

    if out_dir is not None:
        check_output_dir(out_dir, "--out", inputs, force=True)
    check_picture(plot, "--plot", inputs)
    if animation is not None:
        check_output_file(animation, "--animation", inputs, suffixes=(".gif",))


def _gait_from(path: Path, amplitude: float | None, amplitude_from: Path | None,
               frequency: float | None, cycles: float | None
               ) -> tuple[float, float, float | None]:
    """The gait file's amplitude, frequency and cycles (``--cycles`` over the file's)."""
    from ._app import gait_file

    gait = gait_file(path, {"--amplitude": amplitude, "--amplitude-from": amplitude_from,
                            "--frequency": frequency})
    return gait.amplitude_mm, gait.frequency_hz, cycles if cycles is not None else gait.cycles


def _amplitude(amplitude: float | None, amplitude_from: Path | None) -> float:
    if amplitude_from is not None:
        if amplitude is not None:
            raise InputError("give --amplitude or --amplitude-from, not both")
        from ..design.routing_output import gait_amplitude_of

        return gait_amplitude_of(amplitude_from)
    if amplitude is None:
        raise InputError("--gait helical-roll needs --amplitude MM (or --amplitude-from "
                         "routing.json)")
    return amplitude


def _simulate(desc: Any, source: Path, tube: Any, request: Any, options: Any,
              max_slope: bool, check_numerics: bool) -> Any:
    from dataclasses import replace

    from ..dynamics.locomote import check_numerics as halve
    from ..dynamics.locomote import locomote
    from ..dynamics.locomote import max_slope as find_slope
    from ..dynamics.report import warnings_of
    from ..dynamics.robot import physical_robot

    with Status("locomote", every=10.0) as status:
        status.update("building parts")
        phys = physical_robot(desc, str(source))

        def progress(done: float, total: float) -> None:
            status.count(round(done, 1), round(total, 1), "s simulated", stage="simulating")

        run = locomote(phys, tube, request, options, progress=progress)
        if check_numerics:
            status.update("the same run at half the time step", "check numerics")
            run = halve(phys, tube, request, run, options)
        if max_slope:
            steepest = find_slope(phys, tube, request, options,
                                  say=lambda text: status.update(text, "max slope"))
            run = replace(run, max_slope_deg=steepest)
    run.warnings[:] = warnings_of(run)
    return run


def _write(run: Any, out_dir: Path | None, plot: Path | None, animation: Path | None) -> None:
    from ..dynamics.report import write_run
    from ..io.files import output_folder

    if out_dir is not None:
        with output_folder(out_dir) as tmp:
            write_run(run, tmp)
    if plot is not None:
        from ..plots.locomotion import plot_locomotion

        plot_locomotion(run, plot)
    if animation is not None:
        from ..plots.locomotion import animate_locomotion

        animate_locomotion(run, animation)


def _pull_out(desc: Any, source: Path, tube: Any, amplitude: float, measured: float | None,
              json_out: bool, unused: list[Any]) -> None:
    from ..dynamics.pullout import fit_wall_friction, pull_out
    from ..dynamics.robot import physical_robot

    if any(v not in (None, False) for v in unused):
        raise InputError("--pull-out holds the gait's pose: it takes no --frequency, --out, "
                         "--plot, --animation, --max-slope or --check-numerics")
    from ..dynamics.locomote import check_amplitude

    tube.check_fits(desc.outer_diameter)
    check_amplitude(desc, amplitude)
    if measured is not None and not (math.isfinite(measured) and measured > 0):
        raise InputError(f"--pull-out-measured: must be a force > 0 N, got {measured:g}")
    with Status("locomote --pull-out", every=10.0) as status:
        status.update("building parts")
        phys = physical_robot(desc, str(source))
        status.update("pulling", "pull-out")
        if measured is None:
            test, fit = pull_out(phys, tube, amplitude), None
        else:
            fit = fit_wall_friction(phys, tube, amplitude, measured,
                                    say=lambda text: status.update(text, "fitting friction"))
            test = fit.run
    report = test.to_json() | ({} if fit is None else {"friction_fit": fit.to_json()})
    if json_out:
        print_json(report)
        return
    t = tube
    out.print(f"{desc.name} in a {t.inner_diameter:g} mm {t.material} tube at "
              f"{t.slope_deg:g} deg, wall friction {test.tube.friction:.3g}: pull-out test, the "
              f"gait's pose at {amplitude:g} mm")
    if test.slid:
        out.print(f"pull-out force {test.force_n:.2f} N while it slides (peak {test.peak_n:.2f}"
                  f" N to break it loose) against a wall normal force of "
                  f"{test.normal_force_n:.2f} N")
    else:
        out.print(f"it did not slide: the scale reached {test.peak_n:.2f} N")
    if fit is not None:
        out.print(f"the wall friction that reproduces {fit.measured_n:g} N: "
                  f"{fit.wall_friction:.3f} (simulated {fit.run.force_n:.2f} N); pass "
                  f"--wall-friction {fit.wall_friction:.3f} to locomote")


def _print(run: Any, out_dir: Path | None, plot: Path | None, animation: Path | None) -> None:
    r = run.to_json()

    def f(v: float | None, digits: int = 1) -> str:
        return "n/a" if v is None else f"{v:.{digits}f}"

    t = r["tube"]
    out.print(f"outcome: {r['outcome']}")
    out.print(f"{r['robot']} in a {t['inner_diameter_mm']:g} mm {t['material']} tube at "
              f"{t['slope_deg']:g} deg, wall friction {t['wall_friction']:g}; helical-roll "
              f"{r['gait']['frequency_hz']:g} Hz, amplitude {r['gait']['amplitude_mm']:g} mm"
              + (", reversed" if r["gait"]["reverse"] else "")
              + ("" if r["tether"] is None else
                 f"; tether {r['tether']['length_mm']:.0f} mm, {r['tether']['weight_n']:.3f} N"))
    if run.instability is not None:
        out.print(f"UNSTABLE simulation ({run.instability}): no result (docs/locomote.md, "
                  "Numerics)" if r["outcome"] == "unstable" else
                  f"the robot left the tube ({f(r['advance_mm'])} mm from its start)")
    if r["outcome"] != "unstable":
        out.print(f"advance {f(r['advance_mm'])} mm in all, {f(r['advance_per_cycle_mm'])} mm "
                  f"per cycle ({f(r['speed_mm_s'], 2)} mm/s); no slip "
                  f"{f(r['no_slip_advance_per_cycle_mm'])} mm per cycle: slip ratio "
                  f"{f(r['slip_ratio'], 2)}")
        out.print(f"the base rolls {f(r['roll_deg_per_cycle'], 0)} deg per cycle (no slip "
                  f"{f(r['no_slip_roll_deg_per_cycle'], 0)}); helix pitch in the tube "
                  f"{f(r['helix_pitch_deg'])} deg; wall normal force {f(r['wall_normal_force_n'])}"
                  f" N (peak {f(r['wall_normal_force_peak_n'])}) for a weight of "
                  f"{f(r['weight_n'], 2)} N, the wall indented {f(r['wall_indentation_mm'], 3)} mm"
                  f"; grip margin {f(r['grip_margin'])}")
        if r["tether"] is not None:
            out.print(f"tether drag {f(r['tether_drag_n'], 3)} N, twisted "
                      f"{f(r['tether_twist_turns'], 2)} turns")
    feasible = "yes" if r["servo_feasible"] else "NO"
    out.print(f"tendon tension up to {f(r['max_tendon_tension_n'])} N, servo torque up to "
              f"{f(r['max_servo_torque_nm'], 2)} of {f(r['servo_torque_limit_nm'], 2)} N m, "
              f"spools up to {f(r['servo_speed_mm_s'], 0)} of {f(r['servo_speed_limit_mm_s'], 0)}"
              f" mm/s: the servos can do it: {feasible}")
    source = ("calibrated: physics.joint_stiffness" if r["joint_stiffness_source"] == "calibrated"
              else "the default guess, a 1 mm NiTi backbone: the grip rests on it")
    out.print(f"joint stiffness {f(r['joint_stiffness_nmm_per_rad'], 0)} N mm/rad ({source})")
    if r["numerics_check"] is not None:
        c = r["numerics_check"]
        out.print(f"numerics: at half the time step {f(c['advance_per_cycle_mm'], 2)} mm per "
                  f"cycle ({c['change_pct']:+.1f} %): "
                  + ("converged" if c["converged"] else "NOT converged"))
    if r["max_slope_deg"] is not None:
        out.print(f"steepest slope it climbs: {r['max_slope_deg']:g} deg")
    for w in r["warnings"]:
        out.print(f"warning: {w}")
    out.print(f"{f(r['contacts_mean'])} contacts on average; about {f(r['realtime_factor'])}x "
              f"real time at a {r['numerics']['timestep_s'] * 1e3:g} ms step (MuJoCo "
              f"{r['mujoco_version']})")
    if out_dir is not None:
        out.print(f"wrote {out_dir}/trajectory.csv, scene.xml, locomotion.json")
    if plot is not None:
        out.print(f"wrote {plot}")
    if animation is not None:
        out.print(f"wrote {animation}")
