"""``ujtool inverse`` and ``ujtool workspace``: tip targets to displacements, and the tips
the tendons reach. Thin commands over ``ujtool.inverse``."""
# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from ..errors import InfeasibleError, InputError
from ..io.dataset import read_targets
from ..io.description import load
from ..io.files import check_output_file
from ._app import Status, check_picture, command, err, out, print_json, print_warning
from .estimate import parse_displacements


def parse_tip(text: str) -> np.ndarray:
    """``"20,5,165"`` -> array; one line naming --tip otherwise."""
    parts = [p.strip() for p in text.replace(";", ",").split(",")]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        values = np.array([])
    if values.shape != (3,) or not np.isfinite(values).all():
        raise InputError(f"--tip: expected three numbers X,Y,Z in mm (e.g. 20,5,165), got "
                         f"{text!r}")
    return values


@command()
def inverse(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    tip: str | None = typer.Option(None, "--tip", metavar="X,Y,Z",
                                   help="Target tip position, mm in the base frame."),
    start: list[str] = typer.Option([], "--from", metavar="NAME=MM",
                                    help="Present displacement of a tendon (repeatable; the "
                                         "others at 0): friction acts against the motion "
                                         "from here."),
    input_csv: Path | None = typer.Option(None, "--input",
                                          help="targets.csv: sample, time, x, y, z (mm) to "
                                               "solve in order."),
    out_csv: Path | None = typer.Option(None, "--out",
                                        help="With --input: write displacements.csv (an "
                                             "actuation file) here."),
    tolerance: float = typer.Option(0.01, "--tolerance", metavar="MM",
                                    help="A target is reachable when the model's tip comes "
                                         "this close."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    plot: Path | None = typer.Option(None, help="Draw the shape (or the path) to this PNG."),
) -> None:
    """The tendon displacements that put the tip at a target (or along a path of them),
    with friction, slack tendons and the joint and servo limits."""
    from ..shapes.inverse import InverseSolver

    check_picture(plot, "--plot", [robot, input_csv])
    if (tip is None) == (input_csv is None):
        raise InputError("give --tip X,Y,Z or --input targets.csv")
    if out_csv is not None:
        if input_csv is None:
            raise InputError("--out goes with --input targets.csv")
        check_output_file(out_csv, "--out", [robot, input_csv], suffixes=(".csv",))
    desc = load(robot)
    solver = InverseSolver(desc, tolerance_mm=tolerance)
    solver.start_from(parse_displacements(start, "--from"))
    if tip is not None:
        _one(solver, desc, parse_tip(tip), json_out, plot)
        return
    assert input_csv is not None
    if out_csv is None and not json_out:
        raise InputError("--input needs --out displacements.csv (or --json)")
    _path(solver, desc, input_csv, out_csv, json_out, plot)


def _one(solver, desc, target: np.ndarray, json_out: bool, plot: Path | None) -> None:  # noqa: ANN001
    sol = solver.solve(target, sample=0)
    if json_out:
        print_json({"samples": [sol.to_json()]})
    else:
        _print_solution(sol)
    if plot is not None:
        from ..plots import plot_shape

        plot_shape(plot, [sol.shape], title=f"{desc.name}: tip target "
                   f"({', '.join(f'{v:g}' for v in target)}) mm, error "
                   f"{sol.tip_error_mm:.3g} mm", tube_radius=desc.outer_diameter / 2,
                   targets=target[None, :])
        err.print(f"wrote {plot}")
    if not sol.reachable:
        x, y, z = sol.tip_mm
        raise InfeasibleError(f"--tip {','.join(f'{v:g}' for v in target)}: out of reach "
                              f"({sol.binding.replace('_', ' ')}); the closest reachable tip "
                              f"is ({x:.3f}, {y:.3f}, {z:.3f}) mm, {sol.tip_error_mm:.3f} mm "
                              "away")


def _print_solution(sol) -> None:  # noqa: ANN001
    from rich.table import Table

    table = Table(title="displacements", title_justify="left")
    for col in ("tendon", "displacement (mm)", "rel. tension", "state"):
        table.add_column(col, justify="right")
    for name, value in sol.displacements.items():
        table.add_row(name, f"{value:.4f}", f"{sol.shape.tensions[name]:.3f}",
                      "slack" if name in sol.shape.slack else "taut")
    out.print(table)
    x, y, z = sol.tip_mm
    tx, ty, tz = sol.target_mm
    worst = float(np.abs(sol.shape.joint_angles_deg).max())
    out.print(f"target (mm): x={tx:.3f}  y={ty:.3f}  z={tz:.3f}")
    out.print(f"tip (mm):    x={x:.3f}  y={y:.3f}  z={z:.3f}   error {sol.tip_error_mm:.4f} mm"
              f"   largest joint angle {worst:.2f} deg"
              + ("" if sol.reachable else f"   OUT OF REACH ({sol.binding})"))


def _path(solver, desc, path: Path, out_csv: Path | None, json_out: bool,  # noqa: ANN001
          plot: Path | None) -> None:
    import pandas as pd
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from ..io.dataset import write_csv

    samples, time, targets = read_targets(path)
    with Progress("solving", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=len(samples) < 200) as bar:
        task = bar.add_task("", total=len(samples))
        sols = solver.solve_path(targets, samples=samples, progress=lambda: bar.advance(task))
    if out_csv is not None:
        frame = pd.DataFrame({"sample": samples, "time": time})
        for name in desc.tendon_names:  # every tendon, as an actuation file has them
            frame[name] = [s.displacements.get(name, s.shape.reached_mm[name]) for s in sols]
        write_csv(frame, out_csv)
        err.print(f"wrote {out_csv}: {len(sols)} samples")
    unreachable = [s for s in sols if not s.reachable]
    if json_out:
        print_json({"samples": [s.to_json() for s in sols]})
    else:
        errors = np.array([s.tip_error_mm for s in sols])
        out.print(f"{len(sols)} targets from {path}: tip error (model) mean {errors.mean():.4f}"
                  f" mm, largest {errors.max():.4f} mm; {len(sols) - len(unreachable)} "
                  "reachable")
    if plot is not None:
        from ..plots import plot_shape

        pick = [sols[i].shape for i in np.linspace(0, len(sols) - 1,
                                                   min(6, len(sols))).astype(int)]
        plot_shape(plot, pick, title=f"{path.name}: {len(pick)} of {len(sols)} targets",
                   tube_radius=desc.outer_diameter / 2, targets=targets)
        err.print(f"wrote {plot}")
    if unreachable:
        named = ", ".join(f"{s.sample} ({s.binding})" for s in unreachable[:10])
        print_warning(f"{len(unreachable)} of {len(sols)} targets out of reach (the closest "
                      f"reachable tip is used): samples {named}"
                      + (" ..." if len(unreachable) > 10 else ""))


@command()
def workspace(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    samples: int = typer.Option(10_000, "--samples", metavar="N",
                                help="Shapes to sample."),
    seed: int = typer.Option(0, "--seed", help="Random seed of the sample."),
    max_minutes: float = typer.Option(30.0, "--max-minutes", metavar="MIN",
                                      help="Refuse a sample that would take longer (told "
                                           "after its first shapes)."),
    out_csv: Path | None = typer.Option(None, "--out", help="Write the reachable tips and "
                                        "their displacements here (CSV)."),
    plot: Path | None = typer.Option(None, help="Draw the reachable tips in three views "
                                     "(PNG)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
) -> None:
    """Sample the shapes the tendons can hold within their and the joints' limits: reach,
    lateral reach, workspace volume and how often a joint is on its stop."""
    from ..shapes.workspace import workspace as sample_workspace

    check_picture(plot, "--plot", [robot])
    if out_csv is not None:
        check_output_file(out_csv, "--out", [robot], suffixes=(".csv",))
    desc = load(robot)
    with Status("sampling the workspace", after=5.0) as status:
        ws = sample_workspace(desc, samples, seed=seed, max_minutes=max_minutes,
                              progress=lambda k: status.count(k, samples, "shapes"))
    if ws.samples == 0:  # before anything is written
        raise InputError(f"{robot}: no sampled shape stays within the servos' range")
    if out_csv is not None:
        import pandas as pd

        from ..io.dataset import write_csv

        frame = pd.DataFrame({"sample": np.arange(ws.samples), "x": ws.tips[:, 0],
                              "y": ws.tips[:, 1], "z": ws.tips[:, 2],
                              "on_stop": ws.on_stop.astype(int)})
        for j, name in enumerate(ws.tendons):
            frame[name] = ws.displacements[:, j]
        write_csv(frame, out_csv)
        err.print(f"wrote {out_csv}: {ws.samples} reachable tips")
    if json_out:
        print_json(ws.to_json())
    else:
        out.print(f"{ws.samples} shapes ({ws.rejected} beyond the servos' range left out): "
                  f"reach {ws.reach_mm:.2f} mm, lateral reach {ws.lateral_reach_mm:.2f} mm "
                  f"({100 * ws.lateral_reach_mm / desc.length_mm:.1f}% of length), volume "
                  f"{ws.volume_mm3 / 1000:.1f} cm^3 (convex hull), a joint on its stop in "
                  f"{100 * ws.on_stop_fraction:.1f}%")
    if plot is not None:
        from ..plots import plot_workspace

        plot_workspace(plot, ws, title=f"{desc.name}: {ws.samples} reachable tips")
        err.print(f"wrote {plot}")
