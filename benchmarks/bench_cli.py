"""Command-line overhead: one `ujtool estimate` call, and the per-sample cost of
`estimate --input` against the same estimates in-process.

Run by hand: ``.venv/bin/python benchmarks/bench_cli.py [--samples 1000] [--repeat 7]``.
Targets: a single call under 0.6 s wall; `--input` within 2x of the in-process per-sample
cost (the file read, the estimates, the backbone CSV written).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import ujtool

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"
UJTOOL = [sys.executable, "-c", "from ujtool.cli import main; main()"]


def wall(args: list[str], repeat: int) -> float:
    """Median wall time (s) of a command over ``repeat`` runs."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def random_table(robot: ujtool.Robot, samples: int, seed: int = 0) -> pd.DataFrame:
    """Random pulls of 0-4 mm on every tendon (independent samples, not a trajectory)."""
    rng = np.random.default_rng(seed)
    frame = pd.DataFrame(rng.uniform(0.0, 4.0, (samples, len(robot.tendon_names))),
                         columns=robot.tendon_names)
    frame.insert(0, "time", np.arange(samples) * 0.1)
    frame.insert(0, "sample", np.arange(samples))
    return frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    robot = ujtool.load(ROBOT)
    version = wall([*UJTOOL, "--version"], args.repeat)
    single = wall([*UJTOOL, "estimate", str(ROBOT), "-t", "h1=3", "-t", "h2=3"], args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        table = random_table(robot, args.samples)
        src, out = Path(tmp) / "actuation.csv", Path(tmp) / "shapes.csv"
        table.to_csv(src, index=False)
        batch = wall([*UJTOOL, "estimate", str(ROBOT), "--input", str(src), "--out",
                      str(out)], max(3, args.repeat // 2))
    est = ujtool.Estimator(robot)
    t0 = time.perf_counter()
    for _ in est.estimate_sequence(table[robot.tendon_names].to_numpy()):
        pass
    inproc = (time.perf_counter() - t0) / args.samples
    per_sample = (batch - single) / args.samples
    model = wall([sys.executable, "-c", "import ujtool.shapes.forward"], args.repeat)
    ratio = per_sample / inproc
    print(f"`ujtool --version` (start-up floor):           {version:6.3f} s")
    print(f"loading the model (numpy, scipy, numba):        {model:6.3f} s")
    print(f"`ujtool estimate` one shape (target < 0.6 s):   {single:6.3f} s  "
          f"{verdict(single < 0.6)}")
    print(f"`estimate --input` {args.samples} random samples:    {batch:6.3f} s")
    print(f"  per sample through the CLI:                   {1e3 * per_sample:6.3f} ms")
    print(f"  per sample in-process (Estimator):            {1e3 * inproc:6.3f} ms")
    print(f"  ratio (target <= 2):                          {ratio:6.2f}  {verdict(ratio <= 2)}")
    if single >= 0.6:
        print(f"one shape: {model:.2f} s of its {single:.2f} s is loading the model's "
              "libraries and its compiled kernels' cache, before any estimate")
    if ratio > 2:
        print("--input: the CLI's per-sample cost includes reading the file and writing "
              "every backbone point as CSV, which the in-process loop does not")


def verdict(met: bool) -> str:
    return "met" if met else "MISSED"


if __name__ == "__main__":
    main()
