"""``ujtool actuate``: run a sequence or a gait on the servos, safely, and log it.

How every way a run can end is handled is written up in docs/actuate.md.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ..errors import InputError, UjtoolError
from ._app import command, err, out, print_error, print_json, user_message

if TYPE_CHECKING:  # the servo stack is imported by the command, not by every ujtool call
    import numpy as np

    from ..actuate.plan import Plan, PlanCheck


@command()
def actuate(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT",
                                          help="Robot description (YAML) with actuators.")],
    sequence: Annotated[Path | None, typer.Argument(
        help="CSV: time (s) and one displacement column (mm) per servo tendon.")] = None,
    port: Annotated[str | None, typer.Option(help="Serial port (default: actuators.port).")] = None,
    rate: Annotated[float, typer.Option(help="Control rate, Hz.")] = 50.0,
    log: Annotated[Path | None, typer.Option(
        help="Dataset folder to write (actuation.csv, meta.yaml); new or empty (see "
             "--force), created when the run starts; default runs/actuate-<date-time>.")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Write into a --log folder that is not empty (its actuation.csv and "
                        "meta.yaml are replaced).")] = False,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="Check and print the plan; open no port.")] = False,
    gait: Annotated[str | None, typer.Option(
        help="Run a gait instead of a sequence: helical-roll.")] = None,
    frequency: Annotated[float | None, typer.Option(
        help="Gait frequency, Hz (default 0.33).")] = None,
    amplitude: Annotated[float | None, typer.Option(help="Gait amplitude, mm.")] = None,
    amplitude_from: Annotated[Path | None, typer.Option(
        help="Take the gait amplitude from a `design routing` result (routing.json of its "
             "--report folder, or its --json output saved to a file).")] = None,
    gait_from: Annotated[Path | None, typer.Option(
        help="Run the gait of a gait file (its amplitude and frequency): the gait.json "
             "`design for-tube` writes.")] = None,
    cycles: Annotated[float, typer.Option(
        help="Gait cycles at full amplitude (plus half a cycle of ramp in and out).")] = 1.0,
    offset: Annotated[float, typer.Option(
        help="Gait: displacement every tendon oscillates about, mm.")] = 0.0,
    trajectory: Annotated[str | None, typer.Option(
        help="Run a calibration preset instead of a sequence: single, combined, mixed, pull "
             "or segments (as `simulate`), every pose held --hold seconds.")] = None,
    peak: Annotated[float, typer.Option(help="--trajectory: largest pull, mm.")] = 4.0,
    hold: Annotated[float, typer.Option(
        help="--trajectory: seconds every pose is held (`dataset` makes one sample of "
             "each hold).")] = 2.0,
    steps: Annotated[int, typer.Option(help="--trajectory: poses per ramp.")] = 8,
    tip_path: Annotated[Path | None, typer.Option(
        "--tip-path", help="Follow a tip path instead of a sequence: targets.csv (sample, "
                           "time, x, y, z; mm, base frame), solved by `ujtool inverse`.")
    ] = None,
    plot: Annotated[Path | None, typer.Option(
        help="Draw the planned displacement over time (PNG).")] = None,
    zero: Annotated[bool, typer.Option(
        "--zero", help="Record the servos' present positions as every tendon's zero.")] = False,
    take_up_slack: Annotated[float | None, typer.Option(
        metavar="MA", help="With --zero: first reel each tendon in at this current limit "
                           "(mA).")] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="With --dry-run: print the plan and its checks as one JSON object.")
    ] = False,
) -> None:
    """Drive the tendons with Dynamixel servos: a sequence, a gait, a calibration preset
    with holds, or recording the zero."""
    from ..actuate import check_plan, execute, gait_plan, load_zeros, read_sequence
    from ..actuate.plan import actuators_of, hold_plan, tip_path_plan
    from ..actuate.run import check_log_folder
    from ..io.description import load

    if json_out and not dry_run:
        raise InputError("--json goes with --dry-run (a run prints its progress and summary)")
    desc = load(robot)
    act = actuators_of(desc, str(robot))
    if sum([sequence is not None, gait is not None or gait_from is not None,
            trajectory is not None, tip_path is not None, zero]) != 1:
        raise InputError("give exactly one of SEQUENCE.csv, --gait helical-roll (or "
                         "--gait-from gait.json), --trajectory PRESET, --tip-path PATH.csv or "
                         "--zero")
    if zero:
        _zero(desc, robot, port, take_up_slack, dry_run)
        return
    if take_up_slack is not None:
        raise InputError("--take-up-slack goes with --zero")
    folder = log or Path("runs") / time.strftime("actuate-%Y%m%d-%H%M%S")
    if log is not None or not dry_run:  # refused before anything is computed or opened
        check_log_folder(folder, force=force, label="--log", force_flag="--force",
                         inputs=[robot, *(p for p in (sequence, tip_path) if p is not None)])
    if gait_from is not None:
        gait, amplitude, frequency = _gait_from(gait_from, gait, amplitude, amplitude_from,
                                                frequency)
    if gait is not None:
        if amplitude_from is not None:
            if amplitude is not None:
                raise InputError("give --amplitude or --amplitude-from, not both")
            from ..design.routing_output import gait_amplitude_of

            amplitude = gait_amplitude_of(amplitude_from)
        if amplitude is None:
            raise InputError("--gait needs --amplitude MM (or --amplitude-from routing.json)")
        plan = gait_plan(desc, gait, frequency_hz=0.33 if frequency is None else frequency,
                         amplitude_mm=amplitude,
                         cycles=cycles, rate_hz=rate, offset_mm=offset)
    elif trajectory is not None:
        plan = hold_plan(desc, trajectory, peak_mm=peak, hold_s=hold, rate_hz=rate,
                         steps=steps)
    elif tip_path is not None:
        plan = tip_path_plan(desc, tip_path, rate)
    else:
        assert sequence is not None
        plan = read_sequence(sequence, desc, rate)
    zeros = load_zeros(desc, robot)
    if plot is not None:
        from ..plots import plot_plan

        plot_plan(plot, plan.time, plan.displacement, plan.tendons, title=plan.source,
                  limits_mm=[s.max_displacement for s in act.servos])
        err.print(f"wrote {plot}")
    report = check_plan(desc, plan, zeros)
    if json_out:
        print_json(_plan_json(plan, report, desc))
        return
    _print_plan(plan, report, desc, zeros)
    if dry_run:
        out.print("dry run: every check passed; no port opened, nothing sent")
        return
    zero_text = ", ".join(f"{k}={v}" for k, v in zeros.items())
    notes = (f"ujtool actuate: {plan.source}; {plan.rate_hz:g} Hz; mode {act.mode}; port "
             f"{port or act.port}; zeros (ticks) {zero_text}")
    from rich.progress import BarColumn, Progress, TextColumn

    with _on_the_servos():
        with Progress(TextColumn("{task.description}"), BarColumn(), console=err,
                      transient=True) as bar:
            task = bar.add_task("starting", total=1)

            def show(k: int, n: int, t: float, pos: np.ndarray, cur: np.ndarray) -> None:
                parts = "  ".join(f"{name} {p:6.2f} mm {c:4.0f} mA"
                                  for name, p, c in zip(plan.tendons, pos, cur, strict=True))
                bar.update(task, completed=(k + 1) / n, description=f"t={t:6.2f} s  {parts}")

            result = execute(desc, plan, zeros, robot_path=robot, port=port, log_dir=folder,
                             notes=notes, progress=show, force=force)
        peaks = ", ".join(f"{k} {v:.0f} mA" for k, v in result.max_current_ma.items())
        out.print(f"done: {result.cycles} cycles in {result.duration_s:.2f} s "
                  f"({result.rate_hz:.1f} Hz achieved, {result.late_cycles} late); peak current "
                  f"{peaks}; torque off")
        out.print(f"log: {result.log_dir}/actuation.csv, meta.yaml")


@contextlib.contextmanager
def _on_the_servos() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP are recorded from here until the outcome is printed: the
    run stops on the first (at its next bus exchange), and none can cut short the torque-off,
    the log or the one-line message. So the error is printed here, not by the command
    wrapper, which would print it after the signal handlers are restored; and after a
    stopped run they stay ignored until the process has exited, so its exit code holds."""
    from ..actuate.stopping import ignore_until_exit, stop_signals

    with stop_signals():
        try:
            yield
        except UjtoolError as exc:
            ignore_until_exit()
            with contextlib.suppress(OSError):  # stderr may be gone (SIGHUP: terminal closed)
                print_error(user_message(exc))
            raise typer.Exit(exc.exit_code) from None


def _gait_from(path: Path, gait: str | None, amplitude: float | None,
               amplitude_from: Path | None, frequency: float | None
               ) -> tuple[str, float, float]:
    """The gait file's gait, amplitude and frequency; given twice is refused."""
    from ._app import gait_file

    file = gait_file(path, {"--amplitude": amplitude, "--amplitude-from": amplitude_from,
                            "--frequency": frequency})
    if gait is not None and gait != file.name:
        raise InputError(f"--gait {gait}: --gait-from {path} is a {file.name} gait")
    return file.name, file.amplitude_mm, file.frequency_hz


def _zero(desc, robot: Path, port: str | None, take_up: float | None, dry_run: bool) -> None:  # noqa: ANN001
    from ..actuate import record_zero, store_zeros

    if dry_run:
        raise InputError("--zero reads the servos; it has no --dry-run")
    with _on_the_servos():
        zeros = record_zero(desc, port=port, take_up_ma=take_up)
        written = store_zeros(desc, robot, zeros)
        out.print("zero recorded (ticks): " + ", ".join(f"{k}={v}" for k, v in zeros.items()))
        out.print(f"stored in {written}")


def _plan_json(plan: Plan, report: PlanCheck, desc) -> dict:  # noqa: ANN001
    from ..actuate.plan import actuators_of

    servos = actuators_of(desc).servos
    return {"source": plan.source, "rate_hz": plan.rate_hz, "cycles": len(plan.time),
            "duration_s": plan.duration_s,
            "tendons": {s.tendon: {"id": s.id, "min_mm": report.min_mm[s.tendon],
                                   "max_mm": report.max_mm[s.tendon],
                                   "limit_mm": s.max_displacement,
                                   "max_speed_mm_s": report.max_speed_mm_s[s.tendon],
                                   "speed_limit_mm_s": report.speed_limit_mm_s[s.tendon]}
                        for s in servos},
            "model": {"samples_checked": report.model_checks,
                      "max_joint_angle_deg": report.max_joint_angle_deg,
                      "max_axes_at_stop": report.max_axes_at_stop,
                      "max_tip_error_mm": plan.tip_error_mm},
            "checks_passed": True}


def _print_plan(plan: Plan, report: PlanCheck, desc, zeros: dict[str, int]) -> None:  # noqa: ANN001
    from rich.table import Table

    from ..actuate.plan import actuators_of
    from ..actuate.units import mm_to_ticks

    servos = actuators_of(desc).servos
    table = Table(title=f"plan: {plan.source}", title_justify="left")
    for col in ("tendon", "id", "min mm", "max mm", "limit", "mm/s", "max mm/s", "goal ticks"):
        table.add_column(col, justify="right")
    for j, s in enumerate(servos):
        name = s.tendon
        ticks = mm_to_ticks(plan.displacement[:, j], s.spool_radius, s.direction, zeros[name])
        table.add_row(name, str(s.id), f"{report.min_mm[name]:.2f}", f"{report.max_mm[name]:.2f}",
                      f"±{s.max_displacement:g}", f"{report.max_speed_mm_s[name]:.2f}",
                      f"{report.speed_limit_mm_s[name]:.1f}", f"{ticks.min()}..{ticks.max()}")
    out.print(table)
    out.print(f"{len(plan.time)} cycles at {plan.rate_hz:g} Hz over {plan.duration_s:.2f} s; "
              f"model: {report.model_checks} samples checked, largest joint angle "
              f"{report.max_joint_angle_deg:.1f} deg of {desc.joint.bend_limit:g}, at most "
              f"{report.max_axes_at_stop} axes on a stop (allowed "
              f"{actuators_of(desc).max_axes_at_stop})"
              + ("" if plan.tip_error_mm is None else
                 f"; tip path: largest model tip error {plan.tip_error_mm:.4f} mm"))
