"""Estimator speed: `paper` (SLSQP) vs `fast` (Newton), side by side, with tip agreement.

Run by hand: ``.venv/bin/python benchmarks/bench_estimate.py [--count 200]``.
Each case estimates ``count`` shapes along a smooth random trajectory of displacements.
`fast` is timed warm-started along the trajectory (how `estimate --input` and a real-time
loop use it) and cold (from the linearized guess); `paper` as published, cold.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import ujtool
from ujtool.model import solve

ROOT = Path(__file__).resolve().parents[1]


def _subset(robot: ujtool.Robot, names: list[str]) -> ujtool.Robot:
    return robot.model_copy(update={
        "tendons": [t for t in robot.tendons if t.name in names], "actuators": None})


def cases() -> list[tuple[str, ujtool.Robot, float]]:
    proto = ujtool.load(ROOT / "designs/ujtdcr-170.yaml")
    loco = ujtool.load(ROOT / "designs/locomotion-helix.yaml")
    multi = ujtool.load(ROOT / "designs/multisegment-30.yaml")
    return [
        ("10 joints, 1 tendon", _subset(proto, ["p0"]), 5.0),
        ("10 joints, 2 helical tendons", _subset(proto, ["h1", "h2"]), 3.0),
        ("20 joints, 3 tendons", loco, 3.0),
        ("30 joints, 9 tendons", multi, 2.0),
    ]


def trajectory(m: int, count: int, peak: float, seed: int) -> np.ndarray:
    """Smooth pulls: each tendon a sum of slow sines, clipped at zero (others loose)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, count)[:, None]
    phase, freq = rng.uniform(0, 2 * np.pi, (2, m)), rng.uniform(0.5, 2.0, m)
    table = peak * 0.5 * (1 + np.sin(2 * np.pi * freq * t + phase[0]))
    # Keep at most two tendons pulled at a time so every command is reachable.
    rank = np.argsort(-table, axis=1)
    table[np.arange(count)[:, None], rank[:, 2:]] = -np.inf
    return table


def timed(fn, items) -> tuple[np.ndarray, list]:
    times, results = [], []
    for item in items:
        t0 = time.perf_counter()
        results.append(fn(item))
        times.append(time.perf_counter() - t0)
    return np.array(times), results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--paper-count", type=int, default=None,
                        help="estimates for `paper` (default: --count)")
    args = parser.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, estimates per case: {args.count}")
    header = (f"{'case':30s} {'fast warm':>10s} {'fast cold':>10s} {'paper':>10s} "
              f"{'speed-up':>9s} {'tip gap max':>12s} {'feasible':>9s}")
    print(header)
    print("-" * len(header))
    for name, robot, peak in cases():
        chain = robot.to_model()
        table = trajectory(chain.n_tendons, args.count, peak, seed=len(name))
        est = ujtool.Estimator(robot)
        solve(chain, table[0])  # warm caches (scales, masks)
        warm_t, warm = timed(est.estimate, table)
        cold_t, _ = timed(lambda d, c=chain: solve(c, d), table)
        pc = args.paper_count or args.count
        paper_t, paper = timed(lambda d, c=chain: solve(c, d, solver="paper"), table[:pc])
        gaps = [np.linalg.norm(w.tip_mm - p.tip) for w, p in zip(warm, paper, strict=False)
                if w.feasible and p.feasible]
        ok = sum(w.feasible for w in warm)
        med = lambda x: 1e3 * float(np.median(x))  # noqa: E731
        print(f"{name:30s} {med(warm_t):8.3f}ms {med(cold_t):8.3f}ms {med(paper_t):8.1f}ms "
              f"{np.median(paper_t) / np.median(warm_t):8.0f}x {max(gaps):10.5f}mm "
              f"{ok:>5d}/{len(warm)}")


if __name__ == "__main__":
    main()
