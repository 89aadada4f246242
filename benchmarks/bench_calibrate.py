"""Calibration time: 100 samples, 10 joints, 3 tendons (the target: under 60 s), and how it
grows with the number of samples and of joints.

Run by hand: ``.venv/bin/python benchmarks/bench_calibrate.py``. Datasets come from the
truth simulator (`mixed` preset, default base effects); the time is the full-model fit on
the training blocks (70% of the samples), without the frictionless baseline.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.calibrate import Calibrator, block_split
from ujtool.io.dataset import read_dataset
from ujtool.truth.simulator import Truth, simulate, write_dataset

ROOT = Path(__file__).resolve().parents[1]


def robot_with(joints: int) -> ujtool.Robot:
    base = ujtool.load(ROOT / "designs/ujtdcr-170.yaml")
    return base.with_updates({"links": {"count": joints, "length": 170.0 / joints},
                              "joint.half_gap": min(1.5, 170.0 / joints / 3)})


def run(joints: int, samples: int) -> tuple[float, int, float]:
    robot = robot_with(joints)
    steps = max(2, int(round(samples / (2 * 7))))
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps)
    table = table[np.linspace(0, len(table) - 1, samples).astype(int)]
    with tempfile.TemporaryDirectory() as tmp:
        sim = simulate(robot, table, Truth(seed=1))
        data = read_dataset(write_dataset(sim, tmp, None), robot.tendon_names)
        split = block_split(len(data.samples), 0.3)
        t0 = time.perf_counter()
        cal = Calibrator().fit(robot, data, split.train)
        elapsed = time.perf_counter() - t0
        test = cal.score(split.test).tip_mm.mean()
    return elapsed, int(cal.result_.nfev), float(test)


def main() -> None:
    print(f"{'joints':>6s} {'samples':>8s} {'fit time':>9s} {'evaluations':>12s} "
          f"{'test tip error':>15s}")
    for joints, samples in [(10, 100), (10, 50), (10, 200), (20, 100), (30, 100)]:
        elapsed, nfev, test = run(joints, samples)
        print(f"{joints:6d} {samples:8d} {elapsed:8.1f}s {nfev:12d} {test:13.2f}mm", flush=True)


if __name__ == "__main__":
    main()
