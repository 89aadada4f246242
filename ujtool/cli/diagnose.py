"""``ujtool diagnose``: name the effect the model lacks, add it, show the error shrink."""

from __future__ import annotations

from pathlib import Path

import typer

from ..errors import InputError
from ..fit.diagnose import LEFT_OUT, DiagnoseResult, diagnose
from ..io.description import load
from ..work import NO_LIMIT_MINUTES
from ._app import Status, check_outcome, command, out, print_json, write_outcome


@command("diagnose")
def diagnose_cmd(
    robot: Path = typer.Argument(..., metavar="ROBOT", help="Robot description (YAML)."),
    dataset: Path = typer.Argument(..., metavar="DATASET",
                                   help="Dataset folder (actuation.csv + fbg.csv/tip.csv)."),
    out_yaml: Path = typer.Option(..., "--out", help="Augmented description to write."),
    report: Path | None = typer.Option(None, help="Folder for a Markdown report with plots."),
    test_fraction: float = typer.Option(0.3, help="Share of contiguous blocks held out."),
    seed: int = typer.Option(0, help="Seed of the block split."),
    without: list[str] = typer.Option([], help="Base parameters to leave out of the base "
                                      "calibration (friction, stretch, sensor_pose, "
                                      "tip_marker): they become candidates."),
    max_minutes: float = typer.Option(NO_LIMIT_MINUTES, "--max-minutes", metavar="MIN",
                                      help="Refuse a diagnosis that could take longer, "
                                           "before it starts (default: no limit; the "
                                           "most it could take is said as it starts)."),
    refit: bool = typer.Option(True, "--refit/--no-refit",
                               help="Fit the chosen model again on every sample and write "
                                    "that (default); --no-refit writes the training "
                                    "blocks' fit, the one the held-out figures score."),
    json_out: bool = typer.Option(False, "--json",
                                   help="Print one JSON object on stdout (docs/cli.md)."),
) -> None:
    """Find where model and measurements disagree, name the missing effect, add it."""
    check_outcome(robot, dataset, out_yaml, report)
    desc = load(robot)
    for group in without:
        if group not in LEFT_OUT:
            raise InputError(f"--without {group}: expected one of {', '.join(LEFT_OUT)}")
    from ..io.dataset import read_dataset

    data = read_dataset(dataset, desc.tendon_names)
    with Status("diagnosing", after=2.0) as status:
        result = diagnose(desc, data, test_fraction=test_fraction, seed=seed,
                          without=tuple(without), max_minutes=max_minutes, refit=refit,
                          progress=lambda msg: status.update(f"diagnosing: {msg}"))
    write_outcome(robot, result.updates, out_yaml, result.split.describe(data.samples),
                  report, lambda folder: write_report(folder, result, robot, dataset))
    if json_out:
        print_json(result.to_json())
    else:
        print_steps(result)


def print_steps(result: DiagnoseResult) -> None:
    from ..fit.tables import diagnose_summary, diagnose_tables, look_alike

    for step, table in zip(result.steps, diagnose_tables(result), strict=True):
        out.print(table.rich())
        sentence = look_alike(step)
        if sentence:
            out.print(f"  {sentence}")
    for line in diagnose_summary(result):
        out.print(line)


def write_report(folder: Path, result: DiagnoseResult, robot: Path, dataset: Path) -> None:
    from ..fit.tables import diagnose_markdown
    from ..plots import plot_diagnose

    pictures = plot_diagnose(folder, result)
    (folder / "report.md").write_text(diagnose_markdown(result, robot, dataset, pictures))
