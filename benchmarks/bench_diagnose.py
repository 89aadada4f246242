"""A whole `diagnose`: 85 samples, 10 joints, 3 tendons (the target: within 5 minutes).

Run by hand: ``.venv/bin/python benchmarks/bench_diagnose.py``. The data come from the truth
simulator with the base effects and a hidden gravity load (robot horizontal), and, for
comparison, with the base effects only (where the workflow must name nothing).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.diagnose import diagnose
from ujtool.io.dataset import read_dataset
from ujtool.truth.simulator import Truth, simulate, truth_with, write_dataset

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    robot = ujtool.load(ROOT / "designs/ujtdcr-170.yaml")
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps=6)
    table = table[np.linspace(0, len(table) - 1, 85).astype(int)]
    for label, effects in (("hidden gravity", {"gravity": "1.0"}), ("base effects only", {})):
        truth = truth_with(effects, Truth(seed=3, gravity_direction=(1.0, 0.0, 0.0)))
        with tempfile.TemporaryDirectory() as tmp:
            data = read_dataset(write_dataset(simulate(robot, table, truth), tmp, None),
                                robot.tendon_names)
            data.meta["gravity"] = [1.0, 0.0, 0.0] if effects else None
            if not effects:
                data.meta.pop("gravity")
            t0 = time.perf_counter()
            report = diagnose(robot, data)
            elapsed = time.perf_counter() - t0
        print(f"{label:18s} {len(table)} samples, {robot.n_joints} joints, "
              f"{len(robot.tendons)} tendons: {elapsed:5.1f} s; named "
              f"{', '.join(report.named) or 'nothing'}; held-out tip {report.test_before:.2f} -> "
              f"{report.test_after:.2f} mm", flush=True)


if __name__ == "__main__":
    main()
