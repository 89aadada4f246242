"""`ujtool dataset` on a 10-minute run: a 100 Hz FBGS log of 60,000 lines of ~2,400 fields.

Run by hand: ``.venv/bin/python benchmarks/bench_dataset.py [--minutes 10]``. The bench
simulator (``ujtool.truth.bench``) runs the prototype through the `mixed` preset with
2 s holds for about ten minutes; the FBGS log has 4 channels of 25 gratings and 700 shape
points per sample (a 70 cm fibre: a straight lead of 53 cm ahead of the robot's base, as
fibres are longer than the robots they are glued into), a cut last line and flagged
samples. Target: the whole command (start-up, reading the log, the clock's estimate,
every hold's median, writing the dataset) in under 30 s, and the clock found within one
FBGS sample (10 ms).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import ujtool
from ujtool.actuate.plan import distinct_poses, hold_breakpoints
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.instruments.fbgs import write_fbgs
from ujtool.truth.bench import RunSettings, simulate_run
from ujtool.truth.simulator import Truth

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"
UJTOOL = [sys.executable, "-c", "from ujtool.cli import main; main()"]
POINTS = 700  # shape points per sample: a 70 cm fibre at 1 mm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args()
    robot = ujtool.load(ROBOT)
    # the mixed preset's poses, repeated at a growing peak until the run lasts long enough
    blocks, peak = [], 2.0
    settings = RunSettings(hold_s=2.0)
    def minutes() -> float:
        if not blocks:
            return 0.0
        t, _ = hold_breakpoints(distinct_poses(np.vstack(blocks)), settings.hold_s,
                                settings.move_speed_mm_s, settings.rate_hz)
        return float(t[-1]) / 60

    while minutes() < args.minutes:
        blocks.append(trajectory_preset("mixed", list(robot.tendon_names), peak, 8))
        peak = 2.0 + (peak + 0.7) % 3.0
    poses = distinct_poses(np.vstack(blocks))
    per_pose = 60 * minutes() / len(poses)
    poses = poses[: int(round(60 * args.minutes / per_pose))]
    t0 = time.perf_counter()
    run = simulate_run(robot, poses, Truth(), settings)
    simulated = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "run").mkdir()
        run.log.to_csv(folder / "run" / "actuation.csv", index=False, float_format="%.6f")
        (folder / "run" / "meta.yaml").write_text(
            "robot: designs/ujtdcr-170.yaml\nstart_utc: '2026-12-16T10:00:00.000000Z'\n")
        fibre = run.fbgs_points_mm
        lead = POINTS - fibre.shape[1]
        # the lead: straight on, behind the fibre's first point on the robot
        axis = fibre[0, -1] - fibre[0, 0]
        axis = axis / np.linalg.norm(axis)
        behind = fibre[:, :1, :] - (np.arange(lead, 0, -1.0)[None, :, None]
                                    * axis[None, None, :]).astype(np.float32)
        points = np.concatenate([behind, fibre], axis=1)
        t0 = time.perf_counter()
        write_fbgs(folder / "shapes.txt", run.fbgs_time_utc, points,
                   utc_offset_h=settings.fbgs_utc_offset_h, errors=run.fbgs_errors,
                   gratings=25, cut_last=True)
        written = time.perf_counter() - t0
        lines = len(run.fbgs_time_utc)
        with open(folder / "shapes.txt", "rb") as f:
            fields = f.readline().count(b"\t") + 1
        size = (folder / "shapes.txt").stat().st_size
        t0 = time.perf_counter()
        done = subprocess.run([*UJTOOL, "dataset", str(ROBOT), "--run", str(folder / "run"),
                               "--fbgs", str(folder / "shapes.txt"), "--fbgs-utc-offset",
                               str(settings.fbgs_utc_offset_h), "--out", str(folder / "ds"),
                               "--json"], capture_output=True, text=True, check=True)
        took = time.perf_counter() - t0
    import json

    summary = json.loads(done.stdout)
    offset = summary["alignment"][0]["offset_s"]
    print(f"run: {run.log['time'].iloc[-1] / 60:.1f} min, {len(run.hold_commands)} holds "
          f"(simulated in {simulated:.0f} s)")
    print(f"FBGS log: {lines:,} lines of {fields:,} fields, {size / 1e9:.2f} GB (written in "
          f"{written:.0f} s)")
    import resource

    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # MB (Linux: kB)
    print(f"ujtool dataset: {took:.1f} s wall (target < 30 s), peak memory {peak:,.0f} MB, "
          f"{summary['samples']} samples, {summary['fbg_points']:,} FBG points")
    print(f"clock offset: {offset:.4f} s found, {settings.clock_offset_s:.4f} s true, error "
          f"{1000 * abs(offset - settings.clock_offset_s):.1f} ms (target < 10 ms)")


if __name__ == "__main__":
    main()
