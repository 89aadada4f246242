"""``ujtool evaluate``: how far a description's shapes are from a dataset's measurements."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ._app import command, out, print_json

if TYPE_CHECKING:
    from ..io.description import Robot


@command()
def evaluate(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="Robot description (YAML).")],
    dataset: Annotated[Path, typer.Argument(metavar="DATASET", help="Dataset folder.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Score a description against a dataset's measurements, its sensor pose applied: the
    tip RMSE raw and with the mean offset removed, in mm and % of length."""
    from ..io.description import load

    desc = load(robot)
    report, lines = score_dataset(desc, dataset)
    if json_out:
        print_json({"robot": desc.name, **report})
        return
    for line in lines:
        out.print(line)


def score_dataset(desc: Robot, dataset: Path) -> tuple[dict[str, object], list[str]]:
    """A description's shapes against a dataset's measurements, its sensor pose applied:
    the JSON summary (both published figures) and the lines that say it."""
    import numpy as np

    from ..fit.problem import CalibrationProblem
    from ..io.dataset import read_dataset

    data = read_dataset(dataset, desc.tendon_names)
    problem = CalibrationProblem(desc, data)
    scores = problem.score(problem.initial, np.arange(len(data.samples)))
    length = problem.length
    report = {"dataset": str(dataset), "measured": "tip" if problem.tip_only else "fbg",
              "length_mm": length, **scores.summary(length)}
    off = scores.mean_offset_mm
    return report, [
        f"{desc.name} against {dataset} ({len(scores.samples)} samples, {report['measured']}; "
        "sensor pose from the description)",
        f"tip RMSE {scores.tip_rmse_mm:.2f} mm ({100 * scores.tip_rmse_mm / length:.2f} % of "
        f"{length:g} mm); with the mean offset removed {scores.tip_rmse_centred_mm:.2f} mm "
        f"({100 * scores.tip_rmse_centred_mm / length:.2f} %)",
        f"mean offset ({off[0]:.2f}, {off[1]:.2f}, {off[2]:.2f}) mm; tip error mean "
        f"{scores.tip_mm.mean():.2f}, max {scores.tip_mm.max():.2f} mm",
        scores.history.line()]


def measured_beside(actuation: Path) -> Path | None:
    """The dataset folder an actuation.csv is part of (tip.csv or fbg.csv beside it)."""
    folder = actuation.parent
    if actuation.name == "actuation.csv" and any(
            (folder / name).is_file() for name in ("tip.csv", "fbg.csv")):
        return folder
    return None
