"""``ujtool calibrate``: friction, tendon stretch and sensor pose from logged shapes."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ..api import load
from ..calibrate import LOSSES, NAMES, CalibrationReport, calibrate
from ._app import check_outcome, command, err, out, print_json, write_outcome


@command("calibrate")
def calibrate_cmd(
    robot: Path = typer.Argument(..., help="Robot description (YAML)."),
    dataset: Path = typer.Argument(..., help="Dataset folder (actuation.csv + fbg.csv/tip.csv)."),
    out_yaml: Path = typer.Option(..., "--out", help="Calibrated description to write."),
    report: Path | None = typer.Option(None, help="Folder for a Markdown report with plots."),
    test_fraction: float = typer.Option(0.3, help="Share of contiguous blocks held out."),
    seed: int = typer.Option(0, help="Seed of the block split."),
    loss: str = typer.Option("soft_l1", help=f"Robust loss: {', '.join(LOSSES)}."),
    baseline: bool = typer.Option(True, help="Also fit the frictionless baseline."),
    json_out: bool = typer.Option(False, "--json", help="Print the SPEC JSON object."),
) -> None:
    """Calibrate model.friction, model.stretch and the sensor registration."""
    check_outcome(robot, dataset, out_yaml, report)
    from ..data import read_dataset

    desc = load(robot)
    data = read_dataset(dataset, desc.tendon_names)
    with err.status("calibrating") as status:
        def progress(stage: str, k: int, cost: float) -> None:
            status.update(f"calibrating ({stage}): evaluation {k}, cost {cost:.4g} mm^2")

        result = calibrate(desc, data, test_fraction=test_fraction, seed=seed, loss=loss,
                           baseline=baseline, progress=progress)
    write_outcome(robot, result.updates(), out_yaml, result.split.describe(data.samples),
                  report, lambda folder: write_report(folder, result, robot, dataset))
    if json_out:
        print_json(result.to_json())
    else:
        print_tables(result)


def _why(result: CalibrationReport, name: str) -> str:
    """Why a parameter was not fitted."""
    tied = result.calibrator.fibre_end is not None and name == "sensor.arc_offset"
    return "fibre end" if tied else "fixed"


def print_tables(result: CalibrationReport) -> None:
    params = Table(title="parameters", title_justify="left")
    for col in ("parameter", "before", "after", "± 1 sigma"):
        params.add_column(col, justify="right")
    init = result.calibrator.initial
    for name, a, b, s, free in zip(NAMES, init, result.params, result.std, result.free,
                                   strict=True):
        params.add_row(name, f"{a:.4g}", f"{b:.4g}", f"{s:.2g}" if free else _why(result, name))
    out.print(params)
    length = result.calibrator.length
    table = Table(title="tip error (mm, % of length) and RMS shape error along the fibre (mm)",
                  title_justify="left")
    for col in ("model", "train tip", "test tip", "test tip %", "test RMS shape"):
        table.add_column(col, justify="right")
    rows = [("before", result.before), ("calibrated", result.after)]
    if result.baseline:
        rows.append(("frictionless baseline", result.baseline))
    for name, sc in rows:
        tr, te = sc["train"], sc["test"]
        table.add_row(name, f"{tr.tip_mm.mean():.2f} ± {tr.tip_mm.std():.2f}",
                      f"{te.tip_mm.mean():.2f} ± {te.tip_mm.std():.2f}",
                      f"{100 * te.tip_mm.mean() / length:.2f} ± "
                      f"{100 * te.tip_mm.std() / length:.2f}",
                      f"{te.shape_rms_mm:.2f}")
    out.print(table)


def write_report(folder: Path, result: CalibrationReport, robot: Path, dataset: Path) -> None:
    from ..plots import plot_calibration

    pictures = plot_calibration(folder, result)
    js = result.to_json()
    length = result.calibrator.length
    split = result.split.describe(result.calibrator.dataset.samples)
    lines = [f"# Calibration of {result.robot.name}", "",
             f"Robot `{robot}`, dataset `{dataset}`; {split}.", "", "## Parameters", "",
             "| parameter | before | after | ± 1 sigma |", "|---|---|---|---|"]
    for name, a, b, s, free in zip(NAMES, result.calibrator.initial, result.params, result.std,
                                   result.free, strict=True):
        sigma = f"{s:.2g}" if free else _why(result, name)
        lines.append(f"| {name} | {a:.4g} | {b:.4g} | {sigma} |")
    lines += ["", "## Errors on the same held-out samples", "",
              "| model | train tip (mm) | test tip (mm) | test tip (% of length) "
              "| test RMS shape (mm) |",
              "|---|---|---|---|---|"]
    rows = [("before", result.before), ("calibrated", result.after)]
    if result.baseline:
        rows.append(("frictionless baseline (friction fixed at 0)", result.baseline))
    for name, sc in rows:
        tr, te = sc["train"], sc["test"]
        lines.append(f"| {name} | {tr.tip_mm.mean():.2f} ± {tr.tip_mm.std():.2f} | "
                     f"{te.tip_mm.mean():.2f} ± {te.tip_mm.std():.2f} | "
                     f"{100 * te.tip_mm.mean() / length:.2f} | {te.shape_rms_mm:.2f} |")
    if js["warnings"]:
        lines += ["", "## Warnings", ""] + [f"- {w}" for w in js["warnings"]]  # type: ignore
    lines += ["", "## Pictures", ""] + [f"![{p.stem}]({p.name})" for p in pictures]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
