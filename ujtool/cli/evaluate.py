"""``ujtool evaluate``: how far a description's shapes are from a dataset's measurements."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import command, out, print_json


@command()
def evaluate(
    robot: Annotated[Path, typer.Argument(metavar="ROBOT", help="Robot description (YAML).")],
    dataset: Annotated[Path, typer.Argument(metavar="DATASET", help="Dataset folder.")],
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Score a description against a dataset's measurements, its sensor pose applied: the
    tip RMSE raw and with the mean offset removed, in mm and % of length."""
    import numpy as np

    from ..fit.problem import CalibrationProblem
    from ..io.dataset import read_dataset
    from ..io.description import load

    desc = load(robot)
    data = read_dataset(dataset, desc.tendon_names)
    problem = CalibrationProblem(desc, data)
    scores = problem.score(problem.initial, np.arange(len(data.samples)))
    report = {"robot": desc.name, "dataset": str(dataset),
              "measured": "tip" if problem.tip_only else "fbg",
              "length_mm": problem.length, **scores.summary(problem.length)}
    if json_out:
        print_json(report)
        return
    length = problem.length
    out.print(f"{desc.name} against {dataset} ({len(scores.samples)} samples, "
              f"{report['measured']}; sensor pose from the description)")
    out.print(f"tip RMSE {scores.tip_rmse_mm:.2f} mm ({100 * scores.tip_rmse_mm / length:.2f} % "
              f"of {length:g} mm); with the mean offset removed {scores.tip_rmse_centred_mm:.2f} "
              f"mm ({100 * scores.tip_rmse_centred_mm / length:.2f} %)")
    off = scores.mean_offset_mm
    out.print(f"mean offset ({off[0]:.2f}, {off[1]:.2f}, {off[2]:.2f}) mm; tip error mean "
              f"{scores.tip_mm.mean():.2f}, max {scores.tip_mm.max():.2f} mm")
