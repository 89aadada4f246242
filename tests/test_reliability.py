"""Bad input and faults, as an adversarial user would try them: a table of cases.

Every case asserts what the user is promised: its exit code, no traceback, one line on
stderr (two at most), every input byte-for-byte as it was, and no output left behind
(not even a temporary file). Cases are grouped by command; each row names what it tries.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.truth.simulator import Truth, simulate, write_dataset

ROOT = Path(__file__).resolve().parents[1]
PROTOTYPE = ROOT / "designs" / "ujtdcr-170.yaml"
FAB = ROOT / "designs" / "ujtdcr-170-fab.yaml"


@dataclass(frozen=True)
class Case:
    """argv: the command line, given the case's folder (robot.yaml, ds/, act.csv in it);
    edit: changes the folder before the run (the broken input); words: a regex that
    stderr must contain."""

    argv: Callable[[Path], list[str]]
    code: int
    words: str
    edit: Callable[[Path], None] | None = None


def _csv(path: Path, transform: Callable[[pd.DataFrame], pd.DataFrame]) -> None:
    transform(pd.read_csv(path)).to_csv(path, index=False)


def _set(path: Path, column: str, row: int, value: object) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        def change(frame: pd.DataFrame) -> pd.DataFrame:
            frame[column] = frame[column].astype(object)
            frame.loc[row, column] = value
            return frame
        _csv(folder / path, change)
    return edit


def _write(name: str, data: bytes | str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        target = folder / name
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(data, bytes):
            target.write_bytes(data)
        else:
            target.write_text(data)
    return edit


def _both(*edits: Callable[[Path], None]) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        for e in edits:
            e(folder)
    return edit


def _seq(text: str = "time,p0,h1,h2\n0,0,0,0\n1,1,0,0\n") -> Callable[[Path], None]:
    return _write("seq.csv", text)


def _held_run() -> str:
    """An actuate log of three 0.4 s holds (p0 at 0, 1 and 2 mm), 50 Hz."""
    rows = [(k, k / 50, min(k // 20, 2)) for k in range(60)]
    return "sample,time,p0,h1,h2\n" + "".join(f"{k},{t},{d},0,0\n" for k, t, d in rows)


def _edit_robot(old: str, new: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        text = (folder / "robot.yaml").read_text()
        assert old in text, old
        (folder / "robot.yaml").write_text(text.replace(old, new, 1))
    return edit


def _symlink(name: str, target: str) -> Callable[[Path], None]:
    return lambda f: (f / name).symlink_to(f / target)


def _est(*args: str) -> Callable[[Path], list[str]]:
    return lambda f: ["estimate", str(f / "robot.yaml"), *[a.format(f=f) for a in args]]


def _cal(*args: str, command: str = "calibrate") -> Callable[[Path], list[str]]:
    return lambda f: [command, str(f / "robot.yaml"), str(f / "ds"),
                      *[a.format(f=f) for a in args]]


def _cmd(*args: str) -> Callable[[Path], list[str]]:
    return lambda f: [a.format(f=f) for a in args]


def _one_command(pick: str) -> Callable[[Path], None]:
    """Every sample of ds/ the command and the measured shape of one sample: the first
    (straight) or the most bent."""
    def edit(folder: Path) -> None:
        act, fbg = pd.read_csv(folder / "ds/actuation.csv"), pd.read_csv(folder / "ds/fbg.csv")
        pulls = act[["p0", "h1", "h2"]]
        row = 0 if pick == "first" else int(pulls.abs().sum(axis=1).idxmax())
        k = act.loc[row, "sample"]
        act[["p0", "h1", "h2"]] = pulls.loc[row].to_numpy()
        act.to_csv(folder / "ds/actuation.csv", index=False)
        one = fbg[fbg["sample"] == k]
        pd.concat([one.assign(sample=s) for s in act["sample"]]).to_csv(
            folder / "ds/fbg.csv", index=False)
    return edit


def _coincident_fibre(folder: Path) -> None:
    _csv(folder / "ds/fbg.csv", lambda d: d.assign(x=0.0, y=0.0, z=0.0))


def _identical_tips(folder: Path) -> None:
    (folder / "ds/fbg.csv").unlink()
    act = pd.read_csv(folder / "ds/actuation.csv")
    pd.DataFrame({"sample": act["sample"], "x": 1.0, "y": 2.0, "z": 160.0}).to_csv(
        folder / "ds/tip.csv", index=False)


def _sweep(body: str) -> Callable[[Path], None]:
    return _write("s.yaml", "base: robot.yaml\n" + body)


def _sw(*args: str) -> Callable[[Path], list[str]]:
    return _cmd("sweep", "{f}/s.yaml", "--out", "{f}/r.parquet", "--workers", "0", *args)


def _tip_log(back: bool = False, untracked: int = 0) -> str:
    """A plain motion-capture CSV of the tip over _held_run's 1.2 s: its clock running
    back at one line, or its first frames without a position."""
    rows = [f"{k / 50},0,0,{160 + k // 20}" for k in range(60)]
    if back:
        rows[25] = f"0.1,0,0,{160 + 25 // 20}"
    for k in range(untracked):
        rows[k] = f"{k / 50},,,"
    return "time,x,y,z\n" + "\n".join(rows) + "\n"


def _dataset(*extra: str) -> Callable[[Path], list[str]]:
    return _cmd("dataset", "{f}/robot.yaml", "--run", "{f}/run", "--mocap", "{f}/tip.csv",
                "--out", "{f}/new", *extra)


def _wallclock_back(folder: Path) -> None:
    rows = [(k, k / 50, min(k // 20, 2)) for k in range(60)]
    text = "sample,time,p0,h1,h2,wallclock\n" + "".join(
        f"{k},{t},{d},0,0,{1.7e9 + t - (0.5 if k == 30 else 0.0)}\n" for k, t, d in rows)
    _write("run/actuation.csv", text)(folder)


CASES: dict[str, Case] = {
    # -- estimate: command line -------------------------------------------------------
    "estimate without a tendon": Case(_est(), 2, "give at least one --tendon"),
    "estimate an unknown tendon": Case(_est("-t", "q9=3"), 2, r"--tendon q9: unknown tendon"),
    "estimate a tendon name that is rich markup": Case(
        _est("-t", "[/x]=3"), 2, r"--tendon \[/x\]: unknown tendon"),
    "estimate a displacement of 1e300": Case(_est("-t", "p0=1e300"), 2,
                                             r"--tendon p0: expected a finite displacement"),
    "estimate a displacement of nan": Case(_est("-t", "p0=nan"), 2, r"--tendon p0: expected"),
    "estimate an unknown solver": Case(_est("-t", "p0=1", "--solver", "magic"), 2,
                                       "--solver must be 'fast' or 'paper'"),
    "estimate an unknown release": Case(_est("-t", "p0=1", "--release", "zz"), 2,
                                        "--release zz: unknown tendon"),
    "estimate a pull beyond the joint limits": Case(
        _est("-t", "p0=60"), 2, r"cannot all be reached .* where p0 reaches"),
    "estimate a description that does not exist": Case(
        _cmd("estimate", "{f}/none.yaml", "-t", "p0=1"), 2, "none.yaml"),
    "estimate a description whose name is rich markup": Case(
        _cmd("estimate", "{f}/[bold]x.yaml", "-t", "p0=1"), 2, r"\[bold\]x\.yaml"),
    "estimate --out without --input": Case(_est("-t", "p0=1", "--out", "{f}/o.csv"), 2,
                                           "--out goes with --input"),
    # -- the robot description ----------------------------------------------------------
    "description with a duplicate key": Case(
        _est("-t", "p0=1"), 2, r"duplicate key.*line", _edit_robot(
            "  friction: 0.0 ", "  friction: 0.1\n  friction: 0.0 ")),
    "description with an alias bomb": Case(
        _est("-t", "p0=1"), 2, r"alias|anchor", _write("robot.yaml",
                                        "a: &a [1, 1]\nb: &b [*a, *a]\nc: [*b, *b]\n")),
    "description with half_gap 0": Case(_est("-t", "p0=1"), 2, r"joint\.half_gap",
                                         _edit_robot("half_gap: 1.5", "half_gap: 0")),
    "description with a NaN effect": Case(
        _est("-t", "p0=1"), 2, r"model\.effects",
        _edit_robot("effects: {} ", "effects: {backlash: {width: .nan}} ")),
    "description that is not UTF-8": Case(_est("-t", "p0=1"), 2, "UTF-8",
                                          _write("robot.yaml", b"name: \xff\xfe\n")),
    "description nested 10000 deep": Case(_est("-t", "p0=1"), 2, r"deep|nest",
                                          _write("robot.yaml", "a: " + "[" * 10000 + "]" * 10000)),
    "description of 2 MB": Case(_est("-t", "p0=1"), 2, r"MiB|large|size",
                                _write("robot.yaml", "# " + "x" * 2_000_000 + "\n")),
    "description with 1e8 links": Case(_est("-t", "p0=1"), 2, r"links\.count",
                                       _edit_robot("count: 10", "count: 100000000")),
    "description with a misspelt key": Case(_est("-t", "p0=1"), 2, r"bend_limt.*bend_limit",
                                            _edit_robot("bend_limit:", "bend_limt:")),
    "description with a position of 1e300": Case(
        _est("-t", "p0=1"), 2, r"sensor\.position",
        _edit_robot("position: [0.0, 0.0, 0.0]", "position: [1e300, 0.0, 0.0]")),
    "description with a tendon radius of 0": Case(
        _est("-t", "p0=1"), 2, r"tendons", _edit_robot("radius: 6.0", "radius: 0.0")),
    # -- actuate (checked before any port opens) --------------------------------------------
    "actuate a baud rate no servo has": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--dry-run"), 2, "baudrate",
        _both(_seq(), _edit_robot("baudrate: 57600", "baudrate: 12345"))),
    "actuate two servos on one tendon": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--dry-run"), 2, "servos",
        _both(_seq(), _edit_robot("{tendon: h1, id: 2", "{tendon: p0, id: 2"))),
    "actuate a zero_file outside the description's folder": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--dry-run"), 2, "zero_file",
        _both(_seq(), _edit_robot("  baudrate: 57600",
                                  "  baudrate: 57600\n  zero_file: ../../x.yaml"))),
    "actuate --cycles 1e9": Case(
        _cmd("actuate", "{f}/robot.yaml", "--gait", "helical-roll", "--amplitude", "1",
             "--cycles", "1e9", "--dry-run"), 2, "cycles"),
    "actuate --frequency 1e-9": Case(
        _cmd("actuate", "{f}/robot.yaml", "--gait", "helical-roll", "--amplitude", "1",
             "--frequency", "1e-9", "--dry-run"), 2, "24 h|frequency"),
    "actuate a sequence that ends at 1e7 s": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--dry-run"), 2, "seq.csv",
        _seq("time,p0,h1,h2\n0,0,0,0\n10000000,1,0,0\n")),
    "actuate a sequence with inf": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--dry-run"), 2, "inf",
        _seq("time,p0,h1,h2\n0,0,0,0\n1,inf,0,0\n")),
    "actuate --log a file": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--log", "{f}/act.csv"), 2,
        "is a file|not a folder", _seq()),
    "actuate --log a folder that is not empty": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--log", "{f}/ds"), 2,
        "not empty.*--force", _seq()),
    "actuate --json without --dry-run": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--json"), 2, "--json goes with",
        _seq()),
    # -- estimate: outputs ----------------------------------------------------------------
    "estimate --out onto its --input": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/act.csv"), 2, "input of this command"),
    "estimate --out a symlink to its --input": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/link.csv"), 2, "input of this command",
        _symlink("link.csv", "act.csv")),
    "estimate --out onto the description": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/robot.yaml"), 2, r"--out .*\.csv"),
    "estimate --out a folder": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/ds"), 2, r"ending in \.csv|is a folder"),
    "estimate --out under a file": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/act.csv/o.csv"), 2, "is a file"),
    "estimate --plot in a format that is not a picture": Case(
        _est("-t", "p0=1", "--plot", "{f}/x.docx"), 2, r"--plot .*\.png"),
    # -- estimate: the actuation file ---------------------------------------------------------
    "actuation.csv that does not exist": Case(
        _est("--input", "{f}/nope.csv", "--out", "{f}/o.csv"), 2, "file not found"),
    "actuation.csv with inf": Case(_est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2,
                                   r"column 'p0' line 4: expected a finite number",
                                   _set(Path("act.csv"), "p0", 2, "inf")),
    "actuation.csv with 1e300": Case(_est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2,
                                     r"column 'h1' line 3", _set(Path("act.csv"), "h1", 1,
                                                                 "1e300")),
    "actuation.csv that is not UTF-8": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2, "not UTF-8",
        _write("act.csv", b"sample,time,p0,h1,h2\n0,0,\xff\xfe,0,0\n")),
    "actuation.csv with a fractional sample": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2,
        r"column 'sample' line 3: expected a whole number", _set(Path("act.csv"), "sample", 1,
                                                                 "1.5")),
    "actuation.csv with a duplicate sample": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2, "appears twice",
        _set(Path("act.csv"), "sample", 1, 0)),
    "actuation.csv with an unknown column": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2, "unknown column 'extra'",
        lambda f: _csv(f / "act.csv", lambda d: d.assign(extra=1))),
    "actuation.csv that is empty": Case(
        _est("--input", "{f}/act.csv", "--out", "{f}/o.csv"), 2, "not a readable CSV",
        _write("act.csv", "")),
    # -- calibrate: outputs ---------------------------------------------------------------
    "calibrate --out onto a dataset file": Case(
        _cal("--out", "{f}/ds/actuation.csv"), 2, r"--out"),
    "calibrate --out onto the description": Case(
        _cal("--out", "{f}/robot.yaml"), 2, "input of this command"),
    "calibrate --out a folder": Case(_cal("--out", "{f}/ds"), 2, "--out"),
    "calibrate --out under a file": Case(_cal("--out", "{f}/act.csv/x.yaml"), 2, "is a file"),
    "calibrate --report onto a file": Case(
        _cal("--out", "{f}/c.yaml", "--report", "{f}/act.csv"), 2, "--report .*is a file"),
    "calibrate --report inside the dataset": Case(
        _cal("--out", "{f}/c.yaml", "--report", "{f}/ds/rep"), 2, "--report .*input"),
    "calibrate --loss that does not exist": Case(
        _cal("--out", "{f}/c.yaml", "--loss", "magic"), 2, "loss"),
    "calibrate --test-fraction 2": Case(
        _cal("--out", "{f}/c.yaml", "--test-fraction", "2"), 2, "between 0 and 1"),
    # -- calibrate: the dataset -----------------------------------------------------------
    "calibrate a dataset folder that does not exist": Case(
        _cmd("calibrate", "{f}/robot.yaml", "{f}/none", "--out", "{f}/c.yaml"), 2,
        "not a dataset folder"),
    "fbg.csv with inf": Case(_cal("--out", "{f}/c.yaml"), 2, r"fbg\.csv: column 'x' line 5",
                             _set(Path("ds/fbg.csv"), "x", 3, "-inf")),
    "fbg.csv with a position of 1e300": Case(_cal("--out", "{f}/c.yaml"), 2,
                                             r"fbg\.csv: column 'z' line 2",
                                             _set(Path("ds/fbg.csv"), "z", 0, "1e300")),
    "fbg.csv with a fractional sample": Case(
        _cal("--out", "{f}/c.yaml"), 2, r"fbg\.csv: column 'sample' line 3: expected a whole",
        _set(Path("ds/fbg.csv"), "sample", 1, "0.5")),
    "fbg.csv missing a column": Case(_cal("--out", "{f}/c.yaml"), 2, "missing column 's'",
                                     lambda f: _csv(f / "ds/fbg.csv",
                                                    lambda d: d.drop(columns=["s"]))),
    "meta.yaml gravity .nan": Case(_cal("--out", "{f}/c.yaml"), 2, "gravity: expected",
                                   _write("ds/meta.yaml", "gravity: [.nan, 0, 1]\n")),
    "meta.yaml gravity zero": Case(_cal("--out", "{f}/c.yaml"), 2, "gravity: expected",
                                   _write("ds/meta.yaml", "gravity: [0, 0, 0]\n")),
    "meta.yaml not UTF-8": Case(_cal("--out", "{f}/c.yaml"), 2, "not UTF-8",
                                _write("ds/meta.yaml", b"notes: \xff\n")),
    "meta.yaml with an unknown key": Case(_cal("--out", "{f}/c.yaml"), 2,
                                          "grav: unknown key",
                                          _write("ds/meta.yaml", "grav: [0, 0, 1]\n")),
    "meta.yaml that is not YAML": Case(_cal("--out", "{f}/c.yaml"), 2, "not valid YAML",
                                       _write("ds/meta.yaml", "a: [1, 2\n")),
    "a dataset without shapes": Case(_cal("--out", "{f}/c.yaml"), 2, "needs fbg.csv",
                                     lambda f: (f / "ds/fbg.csv").unlink()),
    # -- diagnose ---------------------------------------------------------------------
    "diagnose --without an unknown group": Case(
        _cal("--out", "{f}/d.yaml", "--without", "gravity", command="diagnose"), 2,
        "--without gravity: expected one of"),
    "diagnose --out onto the description": Case(
        _cal("--out", "{f}/robot.yaml", command="diagnose"), 2, "input of this command"),
    # -- simulate ---------------------------------------------------------------------
    "simulate --out a measured dataset": Case(
        _cmd("simulate", "{f}/robot.yaml", "--out", "{f}/ds"), 2, "not empty.*--force"),
    "simulate --out a file": Case(_cmd("simulate", "{f}/robot.yaml", "--out", "{f}/act.csv"),
                                  2, "is a file"),
    "simulate --out the folder holding the description": Case(
        _cmd("simulate", "{f}/robot.yaml", "--out", "{f}", "--force"), 2, "input"),
    "simulate --peak nan": Case(_cmd("simulate", "{f}/robot.yaml", "--out", "{f}/new",
                                     "--peak", "nan"), 2, "--peak"),
    "simulate --steps 1": Case(_cmd("simulate", "{f}/robot.yaml", "--out", "{f}/new",
                                    "--steps", "1"), 2, "--steps"),
    "simulate --gravity 0,0,0": Case(_cmd("simulate", "{f}/robot.yaml", "--out", "{f}/new",
                                          "--gravity", "0,0,0"), 2, "--gravity"),
    "simulate --effect that does not exist": Case(
        _cmd("simulate", "{f}/robot.yaml", "--out", "{f}/new", "--effect", "magic=1"), 2,
        "--effect magic: unknown effect"),
    "simulate a trajectory with inf": Case(
        _cmd("simulate", "{f}/robot.yaml", "--out", "{f}/new", "--trajectory", "{f}/act.csv"),
        2, "expected a finite number", _set(Path("act.csv"), "h2", 0, "inf")),
    # -- dataset ------------------------------------------------------------------------
    "dataset of a log without holds": Case(
        _cmd("dataset", "{f}/robot.yaml", "--run", "{f}/ds", "--mocap", "{f}/tip.csv",
             "--out", "{f}/new"), 2, "no held pose", _write(
            "tip.csv", "time,x,y,z\n" + "".join(f"{k / 10},0,0,{k}\n" for k in range(40)))),
    "dataset --out into the run folder": Case(
        _cmd("dataset", "{f}/robot.yaml", "--run", "{f}/ds", "--mocap", "{f}/act.csv",
             "--out", "{f}/ds/out"), 2, "input"),
    "dataset of a motion capture in inches": Case(
        _cmd("dataset", "{f}/robot.yaml", "--run", "{f}/run", "--mocap", "{f}/take.csv",
             "--out", "{f}/new"), 2, r"take\.csv.*Length Units 'Inches'", _both(_write(
            "run/actuation.csv", _held_run()), _write(
                "take.csv", "Format Version,1.23,Take Name,t,Capture Frame Rate,120,Export Frame "
            "Rate,120,Length Units,Inches\n\n,Type,Marker,Marker,Marker\n,Name,tip,tip,tip\n"
            ",ID,1,1,1\n,,Position,Position,Position\nFrame,Time (Seconds),X,Y,Z\n"
            "0,0.0,1,2,3\n1,0.00833,1,2,3\n"))),
    "dataset of motion capture that does not overlap the run": Case(
        _cmd("dataset", "{f}/robot.yaml", "--run", "{f}/run", "--mocap", "{f}/tip.csv",
             "--out", "{f}/new"), 2, r"tip\.csv: does not overlap the run in time", _both(
            _write("run/actuation.csv", _held_run()), _write(
                "tip.csv", "time,x,y,z\n" + "".join(f"{k / 100},0,0,1\n" for k in range(5))))),
    # -- design -------------------------------------------------------------------------
    "design parts --out a file": Case(
        _cmd("design", "parts", str(FAB), "--out", "{f}/act.csv"), 2, "is a file"),
    "design parts --out the folder holding the description": Case(
        _cmd("design", "parts", "{f}/robot.yaml", "--out", "{f}"), 2, "input"),
    "design parts of a model-only description": Case(
        _cmd("design", "parts", "{f}/robot.yaml", "--out", "{f}/parts"), 2, "half_gap"),
    "design parts posed by an unknown tendon": Case(
        _cmd("design", "parts", str(FAB), "--out", "{f}/parts", "--tendon", "[/x]=1"), 2,
        r"--tendon \[/x\]: unknown tendon"),
    "design routing --out onto the description": Case(
        _cmd("design", "routing", "{f}/robot.yaml", "--helix-pitch", "75",
             "--tube-inner-diameter", "21", "--out", "{f}/robot.yaml"), 2, "input"),
    "design routing --report onto a file": Case(
        _cmd("design", "routing", "{f}/robot.yaml", "--helix-pitch", "75",
             "--tube-inner-diameter", "21", "--out", "{f}/r.yaml", "--report", "{f}/act.csv"),
        2, "is a file"),
    # -- refused before the work: sizes, seeds, limits (issue 26) -------------------------
    "inverse --tolerance 1e308": Case(
        _cmd("inverse", "{f}/robot.yaml", "--tip", "0,0,200", "--tolerance", "1e308"), 2,
        "--tolerance: must be a positive distance"),
    "workspace --seed -1": Case(_cmd("workspace", "{f}/robot.yaml", "--seed", "-1"), 2,
                                r"--seed: expected a whole number 0\.\."),
    "workspace --seed beyond 64 bits": Case(
        _cmd("workspace", "{f}/robot.yaml", "--seed", "9" * 25), 2, "--seed: expected"),
    "workspace of a 500-link robot beyond --max-minutes": Case(
        _cmd("workspace", "{f}/robot.yaml", "--samples", "50", "--max-minutes", "0.001"), 2,
        r"--max-minutes: sampling 50 shapes of a 500-joint robot .* would take about",
        _edit_robot("count: 10", "count: 500")),
    "calibrate beyond --max-minutes": Case(
        _cal("--out", "{f}/c.yaml", "--max-minutes", "0.0001"), 2,
        r"--max-minutes: calibrating \d+ training samples .* could take up to about"),
    "diagnose beyond --max-minutes": Case(
        _cal("--out", "{f}/d.yaml", "--max-minutes", "0.0001", command="diagnose"), 2,
        r"--max-minutes: diagnosing .* could take up to about"),
    "sweep a range of 1e9 steps": Case(
        _sw(), 2, r"vary\.joint\.bend_limit\.range: 1,000,000,000 designs",
        _sweep("vary:\n  joint.bend_limit: {range: [10, 40, 1e9]}\nmeasure: buildable\n")),
    "sweep a range of 2e6 steps": Case(
        _sw(), 2, r"2,000,000 designs, more than the 100,000 allowed.*--max-designs 2000000",
        _sweep("vary:\n  joint.bend_limit: {range: [10, 40, 2000000]}\nmeasure: buildable\n")),
    "sweep a grid of a million designs": Case(
        _sw(), 2, r"vary: 1,000,000 designs.*--max-designs", _sweep(
            "vary:\n  joint.bend_limit: {range: [10, 40, 1000]}\n"
            "  model.friction: {range: [0, 0.2, 1000]}\nmeasure: buildable\n")),
    "sweep --out whose parts folder is a file": Case(
        _sw(), 2, r"r\.parquet\.parts: is a file", _both(
            _sweep("vary:\n  links.count: [8]\nmeasure: buildable\n"),
            _write("r.parquet.parts", "not a folder"))),
    "sweep a key varied by a wildcard and by name": Case(
        _sw(), 2, r"vary\.tendons\.p0\.radius: is varied by vary\.tendons\.\*\.radius",
        _sweep("vary:\n  tendons.*.radius: [5, 6]\n  tendons.p0.radius: [5]\n"
               "measure: buildable\n")),
    "sweep workspace.samples 1e9": Case(
        _sw(), 2, r"workspace\.samples: expected a whole number 1\.\.", _sweep(
            "vary:\n  links.count: [8]\nmeasure: workspace\nworkspace: {samples: 1e9}\n")),
    "calibrate on one command and its shape, straight": Case(
        _cal("--out", "{f}/c.yaml"), 2, r"of 1 distinct command: one command shows one shape",
        _one_command("first")),
    "calibrate on one command and its shape, bent": Case(
        _cal("--out", "{f}/c.yaml"), 2, r"of 1 distinct command: one command shows one shape",
        _one_command("bent")),
    "calibrate on a fibre whose points coincide": Case(
        _cal("--out", "{f}/c.yaml"), 2, r"cannot identify sensor\.rotation.*rank \d+ for \d+",
        _coincident_fibre),
    "calibrate on identical tips": Case(
        _cal("--out", "{f}/c.yaml"), 2, r"cannot identify .*--force", _identical_tips),
    "dataset of motion capture whose clock runs back": Case(
        _dataset(), 2, r"tip\.csv: line 27: the time 0\.1 s is before line 26's",
        _both(_write("run/actuation.csv", _held_run()), _write("tip.csv", _tip_log(True)))),
    "dataset of an actuate log whose wallclock runs back": Case(
        _dataset(), 2, r"actuation\.csv: column 'wallclock': sample 30's .* run back",
        _both(_wallclock_back, _write("tip.csv", _tip_log()))),
    "dataset of motion capture mostly without a position": Case(
        _dataset(), 2, r"tip\.csv: 55 of 60 rows have no position",
        _both(_write("run/actuation.csv", _held_run()), _write("tip.csv", _tip_log(
            untracked=55)))),
    "actuate --log where nothing can be created": Case(
        _cmd("actuate", "{f}/robot.yaml", "{f}/seq.csv", "--log", "/proc/ujtool/run"), 2,
        r"--log /proc/ujtool/run: cannot create", _seq()),
}


@pytest.fixture(scope="session")
def dataset(tmp_path_factory) -> Path:
    """A small simulated dataset, made once."""
    robot = ujtool.load(PROTOTYPE)
    table = trajectory_preset("single", robot.tendon_names, 3.0, steps=3)
    return write_dataset(simulate(robot, table, Truth(seed=1)),
                         tmp_path_factory.mktemp("base") / "ds", PROTOTYPE)


def _folder(root: Path, dataset: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    shutil.copy(PROTOTYPE, root / "robot.yaml")
    shutil.copytree(dataset, root / "ds")
    shutil.copy(dataset / "actuation.csv", root / "act.csv")
    return root


def _snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest()
                                         if p.is_file() else "dir")
            for p in sorted(folder.rglob("*")) if not p.is_symlink()}


def _check_one_line(stderr: str, output: str) -> None:
    assert "Traceback" not in output, output
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert 1 <= len(lines) <= 2, stderr


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_and_changes_nothing(tmp_path, dataset, name):
    case = CASES[name]
    folder = _folder(tmp_path / "case", dataset)
    if case.edit is not None:
        case.edit(folder)
    before = _snapshot(folder)
    result = CliRunner().invoke(app, case.argv(folder))
    assert result.exit_code == case.code, (name, result.output)
    _check_one_line(result.stderr, result.output)
    import re
    assert re.search(case.words, result.stderr), (case.words, result.stderr)
    assert _snapshot(folder) == before, "an input changed or an output was left behind"


def test_the_table_covers_at_least_sixty_cases():
    assert len(CASES) >= 60


def _ujtool(*args: str, env: dict[str, str] | None = None, **kw) -> subprocess.CompletedProcess:
    full = {**os.environ, "CI": "1", **(env or {})}
    return subprocess.run([sys.executable, "-c", "from ujtool.cli import main; main()", *args],
                          capture_output=True, text=True, env=full, timeout=120, **kw)


@pytest.mark.parametrize("args,words", [
    (["estimate", str(PROTOTYPE), "--bogus"], "No such option: --bogus"),
    (["nosuchcommand"], "No such command"),
    (["estimate"], "Missing argument"),
    (["estimate", str(PROTOTYPE), "-t", "p0=1", "--solver"], "requires an argument"),
])
def test_usage_errors_are_one_line_off_a_terminal(args, words):
    result = _ujtool(*args)
    assert result.returncode == 2, result.stderr
    _check_one_line(result.stderr, result.stdout + result.stderr)
    assert words in result.stderr


@pytest.mark.slow
def test_sigterm_while_writing_parts_leaves_no_folder(tmp_path):
    """`design parts` stopped by SIGTERM while it writes: a message, a non-zero exit, and
    neither the parts folder nor a temporary one left."""
    import signal
    import time

    out = tmp_path / "parts"
    proc = subprocess.Popen([sys.executable, "-c", "from ujtool.cli import main; main()",
                             "design", "parts", str(FAB), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "CI": "1"})
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(p.name.startswith(".parts.")
                                                  for p in tmp_path.iterdir()):
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the parts were finished before the signal arrived")
    assert proc.returncode == 128 + signal.SIGTERM
    assert "interrupted (SIGTERM)" in stderr and "Traceback" not in stderr
    assert list(tmp_path.iterdir()) == []


def test_json_is_strict_where_values_are_undefined(tmp_path, dataset):
    """No NaN or Infinity in --json output: calibrate without a baseline on a tip-only
    dataset reports undefined figures as null."""
    import json

    folder = _folder(tmp_path / "case", dataset)
    (folder / "ds" / "fbg.csv").unlink()
    robot = ujtool.load(PROTOTYPE)
    rows = []
    for s in pd.read_csv(folder / "ds" / "actuation.csv")["sample"]:
        rows.append({"sample": s, "x": 0.0, "y": 0.0, "z": robot.length_mm})
    pd.DataFrame(rows).to_csv(folder / "ds" / "tip.csv", index=False)
    result = CliRunner().invoke(app, ["calibrate", str(folder / "robot.yaml"),
                                      str(folder / "ds"), "--out", str(folder / "c.yaml"),
                                      "--no-baseline", "--force", "--json"])
    assert result.exit_code == 0, result.output

    def refuse(token: str) -> None:
        raise AssertionError(f"non-strict JSON token {token}")

    data = json.loads(result.stdout, parse_constant=refuse)
    assert data["test"]["tip_error_mm"]["mean"] >= 0
    assert np.isfinite(data["test"]["tip_error_mm"]["mean"])
