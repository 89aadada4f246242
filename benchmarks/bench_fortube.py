"""`ujtool design for-tube`: the search's trials per minute on local Dask clusters of 1 and
2 workers, and what a trial costs.

Run: .venv/bin/python benchmarks/bench_fortube.py

- The search: the bundled rolling robot (designs/locomotion-helix.yaml) in the 21 mm rubber
  tube at 30 deg, the default bounds, seed 0, 16 trials (four batches of four, the first
  four the base design's), in a new folder each time: a trial is routed, checked and, when
  it passes the first five checks, simulated in MuJoCo with its tether, and a feasible one
  again at half the time step.
- Each cluster is started outside the timing; the time is the search's, from its first
  trial asked to its last told (the chosen design's files are not written).
- The cost of a trial by how far it got: the median of its own seconds (the trial's
  `seconds` column) for those stopped before the simulation, those simulated once and the
  feasible ones (simulated twice).
"""

from __future__ import annotations

import logging
import tempfile
import time
from pathlib import Path

import numpy as np

import ujtool
from ujtool.dynamics.tube import Tube
from ujtool.study import local_client
from ujtool.study.climb import run_search
from ujtool.study.climb_space import default_space
from ujtool.study.run import end_children

ROOT = Path(__file__).resolve().parents[1]
TRIALS = 16


def _search(client, folder: Path):
    base = ujtool.load(ROOT / "designs" / "locomotion-helix.yaml")
    tube = Tube(21.0, 30.0, "rubber", None)
    started = time.perf_counter()
    result = run_search(base, tube, default_space(base), folder, trials=TRIALS, seed=0,
                        request={"bench": True}, client=client)
    return result, time.perf_counter() - started


def main() -> None:
    logging.getLogger("distributed").setLevel(logging.ERROR)
    rates = {}
    costs: dict[str, list[float]] = {"stopped before the simulation": [],
                                     "simulated once": [], "feasible (simulated twice)": []}
    print(f"{TRIALS} trials, the bundled robot in a 21 mm rubber tube at 30 deg, seed 0:")
    for workers in (1, 2):
        client = local_client(workers)
        try:
            with tempfile.TemporaryDirectory() as tmp:
                result, seconds = _search(client, Path(tmp) / "search")
        finally:
            client.close()
            client.cluster.close()
            end_children()
        rates[workers] = 60 * TRIALS / seconds
        feasible = sum(d.result.feasible for d in result.done)
        best = result.chosen
        print(f"  {workers} worker{'s' if workers > 1 else ' '}: {rates[workers]:5.2f} trials "
              f"per minute ({seconds:.0f} s), {feasible} feasible, best "
              + ("none" if best is None else f"{best.result.speed_mm_s:.2f} mm/s"))
        if workers == 2:
            for d in result.done:
                m = d.result.measures
                kind = ("feasible (simulated twice)" if d.result.feasible else
                        "simulated once" if m.get("speed_mm_s") is not None else
                        "stopped before the simulation")
                costs[kind].append(float(m["seconds"]))
    print(f"  scaling 2 workers / 1: {rates[2] / rates[1]:.2f}x")
    print("a trial's own time (2 workers), median:")
    for kind, values in costs.items():
        if values:
            print(f"  {kind}: {np.median(values):5.1f} s ({len(values)} trials)")


if __name__ == "__main__":
    main()
