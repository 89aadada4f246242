"""`ujtool sweep` on local Dask clusters of 1 and 2 workers: designs per second, the cost
of a design, and the estimator's speed inside a worker against the same estimates in this
process.

Run: .venv/bin/python benchmarks/bench_sweep.py

- The study: the prototype (designs/ujtdcr-170.yaml) with its tendon radius on a grid of 96
  values (5.5..6.5 mm), each design's tip estimated for 40 commands along a smooth random
  trajectory of all three tendons (`bench_estimate.trajectory`), each command warm from
  the last (the `tip_spread` measure).
- A heavier study as well: the fab robot (designs/ujtdcr-170-fab.yaml), link count 8..14
  by bend limit 15..28 deg (16 designs), each measured `buildable` and `workspace` (300
  samples): about half a second a design, where the scheduling's cost is small.
- Each cluster is started, and each study run once on one design, outside the timing; the
  sweep's wall time includes scheduling, moving the rows back and writing the Parquet
  parts.
- The estimate rate inside a worker: the same loop of warm estimates (the prototype along
  the 40 commands, bench_estimate's way: the median of five passes) in this process before
  any cluster starts (a local cluster's scheduler runs in this process), and in a worker
  of the 2-worker cluster while the other is idle; the best of nine each. Target: within 20%. Also
  the `tip_spread` measure's own cost per estimate (its `tip_spread.seconds` column: the
  estimator's set-up, one cold estimate and 39 warm ones).
"""

from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

import ujtool
from ujtool.study import local_client

ROOT = Path(__file__).resolve().parents[1]
DESIGNS, COMMANDS = 96, 40


def _study(folder: Path, commands: list[dict[str, float]]) -> Path:
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump({
        "base": str(ROOT / "designs/ujtdcr-170.yaml"),
        "vary": {"tendons.*.radius": {"range": [5.5, 6.5, DESIGNS]}},
        "measure": ["tip_spread"], "tip_spread": {"commands": commands}}))
    return path


def _first(study: Path, folder: Path) -> Path:
    """The study cut to its first grid value of every key (a warm-up of one design)."""
    data = yaml.safe_load(study.read_text())
    data["vary"] = {k: (v[:1] if isinstance(v, list) else [v["range"][0]])
                    for k, v in data["vary"].items()}
    path = folder / f"first-{study.name}"
    path.write_text(yaml.safe_dump(data))
    return path


def _heavy(folder: Path) -> Path:
    path = folder / "heavy.yaml"
    path.write_text(yaml.safe_dump({
        "base": str(ROOT / "designs/ujtdcr-170-fab.yaml"),
        "vary": {"links.count": [8, 10, 12, 14], "joint.bend_limit": [15.0, 20.0, 25.0, 28.0]},
        "measure": ["workspace", "buildable"], "workspace": {"samples": 300}}))
    return path


def _commands() -> list[dict[str, float]]:
    from bench_estimate import trajectory

    table = np.nan_to_num(trajectory(3, COMMANDS, 3.0, seed=5), neginf=0.0)
    return [{k: float(v) for k, v in zip(("p0", "h1", "h2"), row, strict=True)}
            for row in table]


def _in_process(commands: list[dict[str, float]]) -> float:
    """Seconds per warm estimate along the commands (the median of 5 passes)."""
    est = ujtool.Estimator(ujtool.load(ROOT / "designs/ujtdcr-170.yaml"))
    runs = []
    for _ in range(5):
        est.estimate(commands[0], warm=False)
        t0 = time.perf_counter()
        for cmd in commands[1:]:
            est.estimate(cmd)
        runs.append((time.perf_counter() - t0) / (len(commands) - 1))
    return float(np.median(runs))


def main() -> None:
    logging.getLogger("distributed").setLevel(logging.ERROR)
    commands = _commands()
    # before any cluster runs: a LocalCluster's scheduler shares this process (its thread
    # would take the interpreter from the loop); the best of nine
    reference = min(_in_process(commands) for _ in range(9))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        study = _study(folder, commands)
        ujtool.sweep(study)  # imports and caches warm in this process too
        heavy = _heavy(folder)
        rates, in_worker, inside = {}, 0.0, 0.0
        heavy_rates = {}
        print(f"sweep of {DESIGNS} designs x {COMMANDS} estimates (tip_spread), local cluster:")
        for workers in (1, 2):
            client = local_client(workers)
            try:
                # warm-up outside the timing: every worker imports and runs each measure
                ujtool.sweep(_first(study, folder), client=client)
                ujtool.sweep(_first(heavy, folder), client=client)
                t0 = time.perf_counter()
                frame = ujtool.sweep(study, client=client, out=folder / f"r{workers}.parquet").frame
                wall = time.perf_counter() - t0
                t0 = time.perf_counter()
                big = ujtool.sweep(heavy, client=client, out=folder / f"h{workers}.parquet").frame
                heavy_rates[workers] = (len(big) / (time.perf_counter() - t0),
                                        float(big["seconds"].mean()))
                if workers == 2:  # the best of nine
                    in_worker = min(client.submit(_in_process, commands, pure=False).result()
                                    for _ in range(9))
            finally:
                cluster = client.cluster
                client.close()
                cluster.close()
            assert frame["error"].isna().all() and len(frame) == DESIGNS
            rates[workers] = DESIGNS / wall
            inside = float(frame["tip_spread.seconds"].sum()) / (DESIGNS * COMMANDS)
            print(f"  {workers} worker{'s' if workers > 1 else ' '}: {rates[workers]:6.2f} "
                  f"designs/s ({wall:.2f} s), {1e3 * frame['seconds'].mean():.1f} ms per "
                  f"design; the measure {1e3 * inside:.3f} ms per estimate")
        print(f"  scaling 2 workers / 1: {rates[2] / rates[1]:.2f}x")
        print("heavier designs (16, buildable + workspace of 300 samples):")
        for workers, (rate, cost) in heavy_rates.items():
            print(f"  {workers} worker{'s' if workers > 1 else ' '}: {rate:6.2f} designs/s, "
                  f"{cost:.2f} s per design")
        print(f"  scaling 2 workers / 1: {heavy_rates[2][0] / heavy_rates[1][0]:.2f}x")
        print(f"warm estimate, bench_estimate's loop: {1e3 * reference:.3f} ms in this "
              f"process, {1e3 * in_worker:.3f} ms in a worker ({in_worker / reference:.2f}x; "
              f"target within 1.2x)")


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
