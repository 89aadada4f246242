"""Helpers for the `actuate` tests: a description on the emulator's port, CLI runs (in
process, or as a real process to send signals to), CSVs."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from typer.testing import CliRunner

from tests.support.processes import like_a_terminal
from ujtool.cli import app

ROOT = Path(__file__).resolve().parents[2]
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


def ujtool_streams(*args: object) -> tuple[int, str, str]:
    """Run the CLI in-process; (exit code, stdout, stderr)."""
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


def error_lines(stderr: str) -> list[str]:
    """The non-blank lines of stderr."""
    return [line for line in stderr.splitlines() if line.strip()]


# -- the CLI as a process of its own ------------------------------------------------------------
CLI = [sys.executable, "-c",
       "import sys; from ujtool.cli import main; sys.argv[0] = 'ujtool'; main()"]


def start_ujtool(*args: object, cwd: Path) -> subprocess.Popen[str]:
    """``ujtool ARGS...`` as a separate process (stdout, stderr piped)."""
    return subprocess.Popen([*CLI, *(str(a) for a in args)], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=like_a_terminal)


def wait_until(done: Callable[[], bool], proc: subprocess.Popen[str], what: str,
               timeout: float = 60.0) -> None:
    """Poll ``done`` every few ms; fail (with the process's output) if the process ends
    first or ``timeout`` passes."""
    end = time.monotonic() + timeout
    while not done():
        if proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"ujtool ended (exit {proc.returncode}) before {what}:\n"
                                 f"{out}\n{err}")
        if time.monotonic() > end:
            proc.kill()
            raise AssertionError(f"no {what} after {timeout:g} s")
        time.sleep(0.005)


def logged_rows(csv: Path) -> int:
    """Data rows in an actuation.csv being written (0 while it does not exist)."""
    try:
        return max(0, csv.read_text().count("\n") - 1)
    except FileNotFoundError:
        return 0
