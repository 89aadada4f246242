"""``ujtool diagnose``: name the effect the model lacks, add it, show the error shrink."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.table import Table

from ..api import load
from ..calibrate import BASE_GROUPS
from ..diagnose import DiagnoseReport, diagnose
from ..errors import InputError
from ._app import check_outcome, command, err, out, print_json, write_outcome


def _fmt(value: object) -> str:
    """A residual-summary value for the report: numbers to 3 digits, mappings as k v."""
    if isinstance(value, dict):
        return ", ".join(f"{k} {_fmt(v)}" for k, v in value.items())
    if isinstance(value, list):
        return " ".join(_fmt(v) for v in value)
    if isinstance(value, float):
        return f"{value:.3g}"
    return "-" if value is None else str(value)


@command("diagnose")
def diagnose_cmd(
    robot: Path = typer.Argument(..., help="Robot description (YAML)."),
    dataset: Path = typer.Argument(..., help="Dataset folder (actuation.csv + fbg.csv/tip.csv)."),
    out_yaml: Path = typer.Option(..., "--out", help="Augmented description to write."),
    report: Path | None = typer.Option(None, help="Folder for a Markdown report with plots."),
    test_fraction: float = typer.Option(0.3, help="Share of contiguous blocks held out."),
    seed: int = typer.Option(0, help="Seed of the block split."),
    without: list[str] = typer.Option([], help="Base parameters to leave out of the base "
                                      "calibration (friction, stretch, sensor_pose): they "
                                      "become candidates."),
    json_out: bool = typer.Option(False, "--json", help="Print the SPEC JSON object."),
) -> None:
    """Find where model and measurements disagree, name the missing effect, add it."""
    check_outcome(robot, dataset, out_yaml, report)
    desc = load(robot)
    for group in without:
        if group not in BASE_GROUPS:
            raise InputError(f"--without {group}: expected one of {', '.join(BASE_GROUPS)}")
    from ..data import read_dataset

    data = read_dataset(dataset, desc.tendon_names)
    with err.status("diagnosing") as status:
        result = diagnose(desc, data, test_fraction=test_fraction, seed=seed,
                          without=tuple(without),
                          progress=lambda msg: status.update(f"diagnosing: {msg}"))
    write_outcome(robot, result.updates(), out_yaml, result.split.describe(data.samples),
                  report, lambda folder: write_report(folder, result, robot, dataset))
    if json_out:
        print_json(result.to_json())
    else:
        print_steps(result)


def print_steps(result: DiagnoseReport) -> None:
    for j, step in enumerate(result.steps):
        table = Table(title=f"round {j + 1}: " + (f"{step.accepted.name} added" if step.accepted
                                                  else "nothing passes"), title_justify="left")
        for col in ("candidate", "score", "held-out tip (mm)", "paired t", "delta BIC",
                    "signature", "verdict"):
            table.add_column(col, justify="right")
        for c in step.candidates:
            table.add_row(c.name, f"{c.score:.3g}", f"{c.test_before:.2f} -> {c.test_after:.2f}",
                          f"{c.paired_t:.1f}", f"{c.delta_bic:.0f}", f"{c.signature:.2f}",
                          "accepted" if c is step.accepted else
                          ("passes" if c.accepted else "rejected"))
        out.print(table)
        if step.alike:
            out.print(f"  {step.accepted.name if step.accepted else ''} is not told apart from "
                      f"{', '.join(step.alike)} by this data: both explain it about as well")
    named = ", ".join(result.named) or "nothing missing"
    out.print(f"named: {named}; held-out tip error {result.test_before:.2f} -> "
              f"{result.test_after:.2f} mm")
    for name, params in result.model_effects().items():
        out.print(f"  model.effects.{name}: {params}")


def write_report(folder: Path, result: DiagnoseReport, robot: Path, dataset: Path) -> None:
    from ..plots import plot_diagnose

    pictures = plot_diagnose(folder, result)
    lines = [f"# Diagnosis of {result.robot.name}", "",
             f"Robot `{robot}`, dataset `{dataset}`; "
             f"{result.split.describe(result.final.dataset.samples)}.", "",
             f"**Named:** {', '.join(result.named) or 'nothing missing'}. Held-out tip error "
             f"{result.test_before:.2f} mm -> {result.test_after:.2f} mm.", ""]
    for j, step in enumerate(result.steps):
        lines += [f"## Round {j + 1}: " + (f"{step.accepted.name} added" if step.accepted
                                          else "nothing passes"), "",
                  "Where the residuals were (held-out samples, mean point error in mm "
                  "unless a correlation):", "",
                  *[f"- {k}: {_fmt(v)}" for k, v in step.residuals.items()], "",
                  "| candidate | screening score | held-out tip (mm) | paired t | delta BIC | "
                  "signature | verdict |", "|---|---|---|---|---|---|---|"]
        for c in step.candidates:
            lines.append(f"| {c.name} | {c.score:.3g} | {c.test_before:.2f} -> "
                         f"{c.test_after:.2f} | {c.paired_t:.1f} | {c.delta_bic:.0f} | "
                         f"{c.signature:.2f} | {c.reason} |")
        if step.alike:
            chosen = step.accepted.name if step.accepted else ""
            lines += ["", f"Not told apart by this data: {chosen}"
                      f" and {', '.join(step.alike)} explain it about as well; more varied "
                      "shapes (another base orientation, full-fibre data) would separate them."]
        lines.append("")
    lines += ["## Pictures", ""] + [f"![{p.stem}]({p.name})" for p in pictures]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
