"""Helpers for the `actuate` tests: a description on the emulator's port, CLI runs, CSVs."""

from __future__ import annotations

from pathlib import Path

import yaml
from typer.testing import CliRunner

from ujtool.cli import app

ROOT = Path(__file__).resolve().parents[1]
PROTOTYPE = ROOT / "designs" / "ujtdcr-170.yaml"
RATE = "200"


def robot_file(folder: Path, port: str = "/dev/null-port", **actuators: object) -> Path:
    """The prototype description with its actuators on ``port`` (and extra actuator keys);
    servos[] entries can be replaced with ``servos=[...]``."""
    data = yaml.safe_load(PROTOTYPE.read_text())
    data["actuators"]["port"] = port
    data["actuators"].update(actuators)
    path = folder / "robot.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def sequence_file(folder: Path, rows: list[tuple[float, float, float, float]],
                  name: str = "seq.csv") -> Path:
    path = folder / name
    path.write_text("time,p0,h1,h2\n" + "".join(f"{t},{a},{b},{c}\n" for t, a, b, c in rows))
    return path


def ujtool(*args: object) -> tuple[int, str]:
    """Run the CLI in-process; (exit code, stdout and stderr as printed)."""
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.output
