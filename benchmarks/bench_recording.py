"""A real robot's recording: ftdcr-v6, 510 shapes, 38 joints, 9 tendons (diagnose < 3 min).

Run by hand: ``.venv/bin/python benchmarks/bench_recording.py``. The recording is
`calibration/ftdcr-v6/` (another lab's hardware, MIT; see calibration/README.md): a
three-segment robot tracked at the tip by motion capture. `calibrate` and `diagnose` fit
on `train` alone, each from the nominal description, with their defaults; `calibrate`
once more with `--refit` (the fit written as refitted on all of train, as `diagnose` does
by default). `val` (patterns train never shows: all three segments moving together) only
judges, with the description each wrote: tip RMSE raw and with the mean offset removed,
in mm and in % of the 230 mm length, against the source lab's bar (its calibrated
simulator's 5.03 %, 11.17 mm here) and the repeatability floor of a model without
history. Nothing here is chosen by val.
"""

from __future__ import annotations

import time
from pathlib import Path

import ujtool
from ujtool.cli.evaluate import score_dataset
from ujtool.fit.calibrate import calibrate
from ujtool.fit.diagnose import diagnose
from ujtool.fit.repeatability import repeatability
from ujtool.io.dataset import read_dataset

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "calibration" / "ftdcr-v6"
BAR_MM = 11.17  # the source lab's 5.03 % of length, on this robot (its README)


def _val(robot: ujtool.Robot, label: str) -> None:
    s, _ = score_dataset(robot, FOLDER / "val")  # what `ujtool evaluate` says
    centred = float(s["tip_rmse_offset_removed_mm"])  # type: ignore[arg-type]
    print(f"  val with {label}: tip RMSE {s['tip_rmse_mm']:.2f} mm ({s['tip_rmse_pct']:.2f} %), "
          f"mean offset removed {centred:.2f} mm "
          f"({s['tip_rmse_offset_removed_pct']:.2f} %; bar {BAR_MM} mm: "
          f"{'met' if centred <= BAR_MM else 'not met'})", flush=True)


def main() -> None:
    robot = ujtool.load(FOLDER / "robot.yaml")
    train = read_dataset(FOLDER / "train", robot.tendon_names)
    rep = {name: repeatability(read_dataset(FOLDER / name, robot.tendon_names))
           for name in ("train", "val")}
    print("repeatability floor (RMS, a model without history): "
          + ", ".join(f"{k} {v.floor_mm:.2f} mm ({v.all.pairs} pairs)" for k, v in rep.items()))
    t0 = time.perf_counter()
    cal = calibrate(robot, train)
    took = time.perf_counter() - t0
    print(f"calibrate train: {took:5.1f} s for {len(train.samples)} shapes, "
          f"{robot.n_joints} joints, {len(robot.tendons)} tendons", flush=True)
    _val(robot.with_updates(cal.updates), "the calibrated description")
    t0 = time.perf_counter()
    refitted = calibrate(robot, train, refit=True)
    took = time.perf_counter() - t0
    print(f"calibrate --refit train: {took:5.1f} s", flush=True)
    _val(robot.with_updates(refitted.updates), "the calibrated description, refitted")
    t0 = time.perf_counter()
    report = diagnose(robot, train)
    took = time.perf_counter() - t0
    print(f"diagnose train: {took:5.1f} s ({len(report.steps)} rounds and the refit); named "
          f"{', '.join(report.named) or 'nothing'}; held-out tip RMSE "
          f"{report.final_scores.tip_rmse_mm:.2f} mm", flush=True)
    last = report.steps[-1]
    print("  last round's candidates: " + "; ".join(
        f"{c.name} {c.test_before:.2f} -> {c.test_after:.2f} mm" for c in last.candidates))
    _val(robot.with_updates(report.updates), "the augmented description")


if __name__ == "__main__":
    main()
