"""``ujtool simulate``: realistic datasets from the truth simulator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

from ..actuate.trajectories import MAX_STEPS, PRESETS, trajectory_preset
from ..errors import InputError
from ..io.description import load
from ..io.files import check_output_dir
from ..truth.simulator import (
    EFFECTS,
    Truth,
    segment_bends,
    segment_values,
    simulate,
    truth_with,
    write_dataset,
)
from ._app import command, err, out, print_json

MAX_PEAK_MM = 100.0  # presets' largest pull; beyond it every shape is on the stops


def parse_effects(items: list[str]) -> dict[str, str]:
    result = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--effect: expected NAME=VALUE (e.g. gravity=3.0), got {item!r}; "
                             f"effects: {', '.join(EFFECTS)}")
        result[name.strip()] = value.strip()
    return result


@command("simulate")
def simulate_cmd(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    out_dir: Path = typer.Option(..., "--out", help="Dataset folder to write."),
    effect: list[str] = typer.Option([], "--effect", metavar="NAME=VALUE",
                                     help="Switch an effect on or set it (docs/simulate.md)."),
    trajectory: str = typer.Option("mixed", help=f"Preset ({', '.join(PRESETS)}) or an "
                                   "actuation CSV (sample, time, one column per tendon)."),
    peak: float = typer.Option(4.0, help="Largest pull of the presets, mm."),
    steps: int = typer.Option(8, help="Samples per ramp of the presets."),
    gravity: str = typer.Option("0,-1,0", help="Gravity direction in the base frame."),
    seed: int = typer.Option(0, help="Random seed (noise, stiffness scatter)."),
    tip_only: bool = typer.Option(False, "--tip-only", help="Record a tracked tip marker "
                                  "(tip.csv, tracker frame) instead of the FBG fibre."),
    instruments: bool = typer.Option(
        False, "--instruments", help="Write the run as the bench records it instead of a "
        "dataset: run/ (an actuate log with holds), shapes.txt (FBGS log), take.csv (Motive "
        "export), truth.yaml; the input of `ujtool dataset`."),
    hold: float = typer.Option(2.0, help="--instruments: seconds every pose is held."),
    run: Path | None = typer.Option(
        None, help="--instruments for a run `ujtool actuate` logged (its log folder): only "
        "what the instruments recorded meanwhile (shapes.txt, take.csv, truth.yaml)."),
    clock_offset: float = typer.Option(3.217, help="--instruments: the FBGS clock minus the "
                                       "host's, s."),
    fbgs_rate: float = typer.Option(100.0, help="--instruments: the FBGS log's rate, Hz."),
    mocap_rate: float = typer.Option(120.0, help="--instruments: the Motive take's rate, Hz."),
    force: bool = typer.Option(False, "--force", help="Write into a non-empty --out folder "
                               "(files of the same name are replaced)."),
    json_out: bool = typer.Option(False, "--json",
                                  help="Print a summary as one JSON object on stdout."),
) -> None:
    """Simulate a realistic dataset (actuation.csv, fbg.csv or tip.csv, meta.yaml,
    truth.yaml)."""
    inputs = [robot] + ([Path(trajectory)] if Path(trajectory).is_file() else []) + \
        ([run] if run is not None else [])
    if run is not None and not instruments:
        raise InputError("--run goes with --instruments (what the instruments recorded "
                         "during a logged run)")
    check_output_dir(out_dir, "--out", inputs, force=force, force_flag="--force")
    if not (math.isfinite(peak) and 0 < abs(peak) <= MAX_PEAK_MM):
        raise InputError(f"--peak: expected a pull in mm, 0 < |peak| <= {MAX_PEAK_MM:g}, "
                         f"got {peak:g}")
    if not 2 <= steps <= MAX_STEPS:
        raise InputError(f"--steps: expected 2 to {MAX_STEPS} samples per ramp, got {steps}")
    desc = load(robot)
    try:
        g = tuple(float(v) for v in gravity.split(","))
    except ValueError:
        g = ()
    if len(g) != 3 or not np.all(np.isfinite(g)) or not np.linalg.norm(g) > 0:
        raise InputError(f"--gravity: expected three numbers gx,gy,gz (not all 0), got {gravity!r}")
    truth = truth_with(parse_effects(effect), Truth(seed=seed, gravity_direction=g,
                                                    tip_only=tip_only))
    segment_values(truth, desc)  # a per-segment effect's count, before any work
    if Path(trajectory).suffix == ".csv" or Path(trajectory).is_file():
        from ..io.dataset import read_actuation

        table = read_actuation(Path(trajectory), desc.tendon_names).displacement
    else:
        table = trajectory_preset(trajectory, desc.tendon_names, peak, steps,
                                  [members for _, members in desc.segments])
    if instruments:
        _instruments(desc, robot, table, truth, out_dir, hold, clock_offset, json_out, run,
                     fbgs_rate, mocap_rate)
        return
    with Progress("simulating", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True) as bar:
        task = bar.add_task("", total=len(table))
        sim = simulate(desc, table, truth, progress=lambda: bar.advance(task))
    write_dataset(sim, out_dir, robot)
    tip = np.abs(sim.joint_angles).max()
    bends = np.degrees(segment_bends(desc, sim.joint_angles).max(axis=0))
    fbg_points = 0 if sim.fbg is None else len(sim.fbg)
    tip_points = 0 if sim.tip is None else len(sim.tip)
    on = {k: v for k, v in truth.__dict__.items() if k != "seed"}
    if json_out:
        print_json({"dataset": str(out_dir), "samples": len(table), "trajectory": trajectory,
                    "fbg_points": fbg_points, "tip_points": tip_points,
                    "max_joint_angle_deg": float(np.degrees(tip)),
                    "max_segment_bend_deg": [float(b) for b in bends],
                    "max_tension_n": float(sim.tensions_n.max()), "seed": seed,
                    "truth": {k: list(v) if isinstance(v, tuple) else v
                              for k, v in on.items()}})
        return
    measured = f"{tip_points} tracked tips" if sim.tip is not None else f"{fbg_points} FBG points"
    segments = (f"; largest segment bends {', '.join(f'{b:.0f}' for b in bends)} deg"
                if len(bends) > 1 else "")
    out.print(f"wrote {out_dir}: {len(table)} samples ({trajectory}), "
              f"{measured}; largest joint angle {np.degrees(tip):.1f} deg{segments}, "
              f"largest tendon tension {sim.tensions_n.max():.2f} N")
    out.print("truth: " + ", ".join(f"{k}={v}" for k, v in on.items()))


def _instruments(desc, robot: Path, table: np.ndarray, truth: Truth, out_dir: Path,  # noqa: ANN001
                 hold: float, clock_offset: float, json_out: bool, log: Path | None,
                 fbgs_rate: float, mocap_rate: float) -> None:
    """``--instruments``: the run as actuate, the FBGS software and Motive record it (or,
    with ``log``, what they recorded during a run actuate logged)."""
    from ..truth.bench import RunSettings, instruments_for_log, simulate_run, write_run

    if not (math.isfinite(hold) and 0 < hold <= 600):
        raise InputError(f"--hold: expected seconds, 0 < hold <= 600, got {hold:g}")
    if not (math.isfinite(clock_offset) and abs(clock_offset) <= 3600):
        raise InputError(f"--clock-offset: expected seconds within +-3600, got "
                         f"{clock_offset:g}")
    for flag, rate in (("--fbgs-rate", fbgs_rate), ("--mocap-rate", mocap_rate)):
        if not (math.isfinite(rate) and 1 <= rate <= 5000):
            raise InputError(f"{flag}: expected 1 to 5000 Hz, got {rate:g}")
    err.print("simulating the run and its instruments")
    settings = RunSettings(hold_s=hold, clock_offset_s=clock_offset, fbgs_rate_hz=fbgs_rate,
                           mocap_rate_hz=mocap_rate)
    if log is not None:
        run = instruments_for_log(desc, log, truth, settings)
    else:
        run = simulate_run(desc, table, truth, settings)
    write_run(run, out_dir, robot)
    cycles = len(run.log) if run.log is not None else 0
    duration = float(run.log["time"].iloc[-1]) if run.log is not None else math.nan
    summary = {"folder": str(out_dir), "holds": int(len(run.hold_commands)),
               "run_s": duration, "log_cycles": cycles,
               "fbgs_samples": int(len(run.fbgs_time_utc)),
               "mocap_frames": int(len(run.mocap_time_s)),
               "clock_offset_s": clock_offset,
               "mocap_clock_offset_s": settings.mocap_clock_offset_s}
    if json_out:
        print_json(summary)
        return
    logged = (f"run/ ({summary['holds']} holds, {duration:.0f} s, {cycles} cycles), "
              if run.log is not None else f"for the {summary['holds']} holds of {log}: ")
    out.print(f"wrote {out_dir}: {logged}shapes.txt ({summary['fbgs_samples']} FBGS "
              f"samples, clock {clock_offset:+g} s), take.csv ({summary['mocap_frames']} "
              f"frames, clock {settings.mocap_clock_offset_s:+g} s), truth.yaml")
