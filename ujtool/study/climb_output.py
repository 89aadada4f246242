"""What `design for-tube` writes: the trials' table, and for the chosen design its routed
description, its gait, its parts and its `locomote` report, all in one staged folder."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..actuate.gaits import GaitFile
from ..io.description import Robot
from .climb_search import Done
from .climb_trial import CHECKS, COLUMNS, Built, ClimbTrial

GAIT_FILE = "gait.json"


def trials_table(done: list[Done], keys: list[str]) -> Any:
    """trials.parquet's table: per trial its number, whether it is one of the base design's
    trials, its values (``keys``), its measures (``trial.COLUMNS``) and each check's
    violation (``check.<name>``: positive fails; empty when not reached)."""
    import pandas as pd

    rows = []
    for d in done:
        row: dict[str, Any] = {"trial": d.number, "base_design": d.base}
        row.update({k: d.values.get(k) for k in keys})
        row.update(d.result.row())
        row.update({f"check.{c}": d.result.violations.get(c) for c in CHECKS})
        rows.append(row)
    frame = pd.DataFrame(rows, columns=["trial", "base_design", *keys, *COLUMNS,
                                        *(f"check.{c}" for c in CHECKS)])
    floats = [c for c, kind in COLUMNS.items() if kind == "float"]
    for col in [*floats, *(f"check.{c}" for c in CHECKS)]:
        frame[col] = pd.to_numeric(frame[col], errors="coerce").astype(float)
    frame["feasible"] = frame["feasible"].astype(bool)
    return frame


def gait_of(built: Built, trial: ClimbTrial) -> GaitFile:
    """gait.json: what `locomote --gait-from` and `actuate --gait-from` read (the amplitude
    and frequency to 6 decimals: the trial's run within 1e-6)."""
    return GaitFile("helical-roll", round(built.amplitude_mm, 6), round(built.frequency_hz, 6),
                    trial.cycles)


@dataclass
class Written:
    """The chosen design as written: its description, gait, and `locomote` report."""

    robot: Robot
    gait: GaitFile
    locomotion: dict[str, Any]
    parts: list[Path]


def description_head(command: str, number: int, total: int, speed: float,
                     slope: float) -> str:
    return "\n".join([
        f"# Designed by `{command}`:",
        f"# trial {number} of {total}, which climbs {slope:g} deg at {speed:.3f} mm/s in "
        "the simulation (locomotion.json).",
        "# Its gait is gait.json beside this file: ujtool locomote THIS.yaml --gait-from "
        "gait.json ...",
    ]) + "\n"


def write_chosen(folder: Path, trial: ClimbTrial, done: Done, *, head: str) -> Written:
    """robot.yaml, gait.json, parts/ and locomotion.json of the chosen trial into
    ``folder`` (staged by the caller). The design is rebuilt from the trial's values (the
    routing is deterministic), written, and read back; `locomote` runs on what was read."""
    from ..design.parts_output import write_parts
    from ..dynamics.locomote import GaitRequest, Options, locomote
    from ..dynamics.robot import physical_robot
    from ..io.description import parse_description
    from ..io.description_text import dump_description
    from ..io.yamlio import load_yaml_text

    built = trial.build(done.values)
    text = head + dump_description(built.robot)
    (folder / "robot.yaml").write_text(text)
    robot = parse_description(load_yaml_text(text, "robot.yaml"), source="robot.yaml")
    gait = gait_of(built, trial)
    (folder / GAIT_FILE).write_text(json.dumps(gait.to_json(), indent=2) + "\n")
    written, _notes = write_parts(robot, folder / "parts", source="robot.yaml")
    run = locomote(physical_robot(robot, "robot.yaml"), trial.tube,
                   GaitRequest(gait.frequency_hz, gait.amplitude_mm, trial.cycles),
                   Options(tether=True, snapshots=5))
    report = run.to_json()
    (folder / "locomotion.json").write_text(json.dumps(report, indent=2) + "\n")
    return Written(robot, gait, report, [p for p, _ in written])


def reproduction_pct(reported: float, again: float | None) -> float:
    """The change (%) of the written design's speed from the trial's."""
    if again is None or not math.isfinite(reported) or reported == 0:
        return math.nan
    return 100.0 * (again - reported) / abs(reported)
