"""``ujtool calibrate``: friction, tendon stretch and sensor pose from logged shapes."""

from __future__ import annotations

from pathlib import Path

import typer

from ..fit.calibrate import FIT_EVALUATIONS, LOSSES, CalibrationResult, calibrate
from ..io.description import load
from ..work import NO_LIMIT_MINUTES
from ._app import Status, check_outcome, command, out, print_json, write_outcome


@command("calibrate")
def calibrate_cmd(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    dataset: Path = typer.Argument(..., metavar="DATASET",
                                   help="Dataset folder (actuation.csv + fbg.csv/tip.csv)."),
    out_yaml: Path = typer.Option(..., "--out", help="Calibrated description to write."),
    report: Path | None = typer.Option(None, help="Folder for a Markdown report with plots."),
    test_fraction: float = typer.Option(0.3, help="Share of contiguous blocks held out."),
    seed: int = typer.Option(0, help="Seed of the block split."),
    loss: str = typer.Option("soft_l1", help=f"Robust loss: {', '.join(LOSSES)}."),
    baseline: bool = typer.Option(True, help="Also fit the frictionless baseline."),
    force: bool = typer.Option(False, "--force", help="Write the description even when the "
                               "data cannot identify some parameters (a warning then)."),
    max_minutes: float = typer.Option(NO_LIMIT_MINUTES, "--max-minutes", metavar="MIN",
                                      help="Refuse a calibration that could take longer, "
                                           "before it starts (default: no limit; the "
                                           "most it could take is said as it starts)."),
    refit: bool = typer.Option(False, "--refit",
                               help="Write the model fitted again on every sample (the "
                                    "held-out figures stay the training blocks' fit)."),
    json_out: bool = typer.Option(False, "--json",
                                   help="Print one JSON object on stdout (docs/cli.md)."),
) -> None:
    """Calibrate model.friction, model.stretch and the sensor registration."""
    check_outcome(robot, dataset, out_yaml, report)
    from ..io.dataset import read_dataset

    desc = load(robot)
    data = read_dataset(dataset, desc.tendon_names)
    with Status("calibrating", after=2.0) as status:
        def progress(stage: str, k: int, cost: float) -> None:
            status.count(k, FIT_EVALUATIONS, "evaluations", f"calibrating ({stage})",
                         most=True, note=f"cost {cost:.4g} mm^2")

        result = calibrate(desc, data, test_fraction=test_fraction, seed=seed, loss=loss,
                           baseline=baseline, force=force, max_minutes=max_minutes,
                           refit=refit, progress=progress, say=status.update)
    write_outcome(robot, result.updates, out_yaml, result.split.describe(data.samples),
                  report, lambda folder: write_report(folder, result, robot, dataset))
    if json_out:
        print_json(result.to_json())
    else:
        print_tables(result)


def print_tables(result: CalibrationResult) -> None:
    from ..fit.tables import calibration_tables, refit_line, repeatability_line

    for table in calibration_tables(result):
        out.print(table.rich())
    line = refit_line(result.refit, "refitted",
                      "the table's values and figures are the training fit's")
    if line:
        out.print(line)
    if result.repeatability is not None:
        out.print(repeatability_line(result.repeatability))
    for part in ("train", "test"):
        out.print(f"{part} " + result.after[part].history.line())
    k = result.stiffness
    if k is not None:
        out.print(f"joint stiffness from the servos' currents: {k.joint_stiffness_nmm:.1f} ± "
                  f"{k.std_nmm:.1f} N mm/rad ({k.samples} taut tendon samples of "
                  f"{', '.join(k.tendons)}), written as physics.joint_stiffness")


def write_report(folder: Path, result: CalibrationResult, robot: Path, dataset: Path) -> None:
    from ..fit.tables import calibration_markdown
    from ..plots import plot_calibration

    pictures = plot_calibration(folder, result)
    (folder / "report.md").write_text(calibration_markdown(result, robot, dataset, pictures))
