"""``ujtool estimate``: shapes from tendon displacements."""

from __future__ import annotations

from pathlib import Path
from typing import cast

import numpy as np
import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn
from rich.table import Table

from ..errors import ConvergenceError, InfeasibleError, InputError
from ..io.description import Robot, load
from ..io.files import check_output_file
from ..model.commands import MAX_DISPLACEMENT_MM
from ..model.solve import SOLVERS
from ..shapes.forward import Estimator, Shape
from ._app import check_picture, command, err, out, print_json, print_warning


def parse_displacements(items: list[str], flag: str = "--tendon") -> dict[str, float]:
    """``["h1=3", "h2=2.5"]`` -> {"h1": 3.0, "h2": 2.5}; one-line errors naming the option
    (``flag``) otherwise (unknown names are the estimator's to refuse)."""
    result: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise InputError(f"{flag}: expected NAME=MM (e.g. h1=3.0), got {item!r}")
        try:
            result[name] = float(value)
        except ValueError:
            raise InputError(f"{flag} {name}: expected a displacement in mm, got "
                             f"{value!r}") from None
        if not abs(result[name]) <= MAX_DISPLACEMENT_MM:
            raise InputError(f"{flag} {name}: expected a finite displacement within "
                             f"+-{MAX_DISPLACEMENT_MM:g} mm, got {value!r}")
    return result


@command()
def estimate(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    tendon: list[str] = typer.Option([], "--tendon", "-t", metavar="NAME=MM",
                                     help="Tendon displacement in mm (>= 0 pulls). Tendons "
                                          "not named are loose."),
    release: list[str] = typer.Option([], "--release", metavar="NAME",
                                      help="Tendon being released (Capstan gamma = -1)."),
    solver: str = typer.Option("fast", help="'fast' (Newton) or 'paper' (SLSQP as published)."),
    json_out: bool = typer.Option(False, "--json",
                                   help="Print one JSON object on stdout (docs/cli.md)."),
    plot: Path | None = typer.Option(None, help="Draw the shape to this PNG."),
    input_csv: Path | None = typer.Option(None, "--input", help="actuation.csv (docs/formats.md) "
                                          "to estimate sample by sample."),
    out_csv: Path | None = typer.Option(None, "--out", help="With --input: write backbone "
                                        "points per sample here (CSV)."),
) -> None:
    """Estimate the robot's shape from tendon displacements."""
    if solver not in SOLVERS:
        raise InputError(f"--solver must be 'fast' or 'paper', got {solver!r}")
    check_picture(plot, "--plot", [robot, input_csv])
    if out_csv is not None:
        check_output_file(out_csv, "--out", [p for p in (robot, input_csv) if p],
                          suffixes=(".csv",))
    desc = load(robot)
    est = Estimator(desc, solver=solver)
    if input_csv is not None:
        if tendon or release:
            raise InputError("--input takes displacements from the file; drop --tendon/--release")
        if out_csv is None and not json_out:
            raise InputError("--input needs --out shapes.csv (or --json)")
        _estimate_file(est, input_csv, out_csv, json_out, plot, desc)
        return
    if out_csv is not None:
        raise InputError("--out goes with --input actuation.csv")
    if not tendon:
        raise InputError(f"give at least one --tendon NAME=MM; tendons: "
                         f"{', '.join(desc.tendon_names)}")
    shape = est.estimate(parse_displacements(tendon), releasing=release, sample=0)
    if json_out:
        print_json({"samples": [shape.to_json()]})
    else:
        _print_shape(shape, desc.length_mm)
    if plot is not None:
        from ..plots import plot_shape
        plot_shape(plot, [shape], title=f"{desc.name}: " + ", ".join(tendon),
                   tube_radius=desc.tube.outer_diameter / 2)
        err.print(f"wrote {plot}")
    if not shape.equilibrium.converged:
        raise ConvergenceError(f"{robot}: the {solver} solver did not converge (residual "
                               f"{shape.equilibrium.residual:.2g}); the shape shown is not an "
                               "equilibrium" + ("; --solver fast is more robust"
                                                if solver == "paper" else ""))
    if not shape.feasible:
        short = {k: v for k, v in shape.reached_mm.items()
                 if shape.equilibrium.commanded[shape.names.index(k)] > v + 1e-6}
        reach = (", where " + ", ".join(f"{k} reaches {v:.2f} mm" for k, v in short.items())
                 if short else "")
        raise InfeasibleError(f"{robot}: the commanded displacements cannot all be reached "
                              f"within the joint limits (bend_limit {desc.joint.bend_limit:g} "
                              f"deg) and the other tendons' lengths; shown: the closest "
                              f"feasible shape{reach}")


def _print_shape(shape: Shape, length: float) -> None:
    eq = shape.equilibrium
    joints = Table(title="joint angles (deg)", title_justify="left")
    stops = np.asarray(eq.at_limit.reshape(-1, 2).any(axis=1), dtype=bool)
    flagged = bool(stops.any())  # a stop column only when some joint is on its stop
    for col in ["joint", "alpha", "beta"] + (["stop"] if flagged else []):
        joints.add_column(col, justify="right")
    for k, (a, b) in enumerate(shape.joint_angles_deg.reshape(-1, 2)):
        row = [str(k + 1), f"{a + 0.0:8.3f}".replace("-0.000", " 0.000"),
               f"{b + 0.0:8.3f}".replace("-0.000", " 0.000")]
        if flagged:
            row.append("at stop" if stops[k] else "")
        joints.add_row(*row)
    out.print(joints)
    tens = Table(title="tendons", title_justify="left")
    for col in ("tendon", "commanded (mm)", "taken up (mm)", "rel. tension", "state"):
        tens.add_column(col, justify="right")
    for i, name in enumerate(shape.names):
        cmd = eq.commanded[i]
        tens.add_row(name, "loose" if not np.isfinite(cmd) else f"{cmd:.3f}",
                     f"{eq.reached[i]:.3f}", f"{shape.tensions[name]:.3f}",
                     "slack" if eq.slack[i] else ("released" if eq.gamma[i] < 0 else "taut"))
    out.print(tens)
    x, y, z = shape.tip_mm
    flag = "" if shape.feasible else "   [bold red]INFEASIBLE: closest feasible shape[/]"
    if not eq.converged:
        flag += "   [bold red]NOT CONVERGED[/]"
    out.print(f"tip (mm): x={x:.3f}  y={y:.3f}  z={z:.3f}   deflection "
              f"{np.hypot(x, y):.2f} mm ({100 * np.hypot(x, y) / length:.1f}% of length)"
              f"   solver={eq.solver}{flag}", markup=True)


def _estimate_file(est: Estimator, path: Path, out_csv: Path | None, json_out: bool,
                   plot: Path | None, description: Robot | None = None) -> None:
    from ..io.dataset import read_actuation, write_backbones
    from .evaluate import measured_beside, score_dataset

    table = read_actuation(path, est.names)
    shapes: list[Shape] = []
    with Progress("estimating", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=err, transient=True, disable=len(table.samples) < 50) as bar:
        task = bar.add_task("", total=len(table.samples))
        for shape in est.estimate_sequence(table.displacement, table.samples,
                                           progress=lambda: bar.advance(task)):
            shapes.append(shape)
    if out_csv is not None:
        # estimate_sequence numbers every shape, so no sample is None here
        write_backbones(out_csv, [cast(int, s.sample) for s in shapes], shapes[0].arc_lengths_mm,
                        [s.backbone_mm for s in shapes])
        err.print(f"wrote {out_csv}: {len(shapes)} samples x {len(shapes[0].arc_lengths_mm)} "
                  "backbone points")
    bad = [s.sample for s in shapes if not s.feasible]
    unconverged = [s.sample for s in shapes if not s.equilibrium.converged]
    # An actuation.csv of a dataset (tip.csv or fbg.csv beside it): both published figures
    # against what was measured, as `ujtool evaluate` gives them.
    folder = measured_beside(path) if description is not None else None
    scored = score_dataset(description, folder) if description and folder else None
    if json_out:
        print_json({"samples": [s.to_json() for s in shapes],
                    **({"measured": scored[0]} if scored else {})})
    else:
        tips = np.array([s.tip_mm for s in shapes])
        out.print(f"{len(shapes)} samples from {path}; tip range x [{tips[:, 0].min():.1f}, "
                  f"{tips[:, 0].max():.1f}] y [{tips[:, 1].min():.1f}, {tips[:, 1].max():.1f}] "
                  f"z [{tips[:, 2].min():.1f}, {tips[:, 2].max():.1f}] mm")
        for line in scored[1] if scored else []:
            out.print(line)
    if plot is not None:
        from ..plots import plot_shape
        pick = [shapes[i] for i in np.linspace(0, len(shapes) - 1, min(6, len(shapes))).astype(int)]
        plot_shape(plot, pick, title=f"{path.name}: {len(pick)} of {len(shapes)} samples")
        err.print(f"wrote {plot}")
    if bad:
        print_warning(f"samples beyond the joint limits (closest feasible shape used): "
                      f"{', '.join(map(str, bad[:20]))}{' ...' if len(bad) > 20 else ''}")
    if unconverged:
        raise ConvergenceError(f"{path}: the solver did not converge at samples "
                               f"{', '.join(map(str, unconverged[:20]))}"
                               f"{' ...' if len(unconverged) > 20 else ''} (results written, "
                               "flagged converged: false in the JSON)")
