"""`ujtool locomote`: the README's run (the bundled rolling robot routed for the 75 deg helix
in the 21 mm tube, helical-roll at 0.33 Hz, amplitude 30 mm, wall friction 0.8, 3 cycles)
and its `--max-slope`; then the numerics' effect on the answer (docs/locomote.md,
"Numerics"): the same run at the default numerics and with the robot's real inertia, a
finer time step and stiffer contacts.

Run by hand: ``.venv/bin/python benchmarks/bench_locomote.py``. Target: the run at least 2x
faster than real time on one core; `--max-slope` reported with its time.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pathlib import Path  # noqa: E402

import ujtool  # noqa: E402
from ujtool.design.routing import Request, design_routing  # noqa: E402
from ujtool.dynamics.locomote import GaitRequest, locomote, max_slope, tube_for  # noqa: E402
from ujtool.dynamics.mjcf import Numerics  # noqa: E402
from ujtool.dynamics.robot import physical_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    robot = ujtool.load(ROOT / "designs" / "locomotion-helix.yaml")
    routed = design_routing(robot, Request(75.0, 21.0)).robot
    phys = physical_robot(routed)
    gait = GaitRequest(0.33, 30.0, 3.0)
    tube = tube_for(routed, 21.0, 0.0, 0.8, gait)
    run = locomote(phys, tube, gait)
    print(f"- README run: {run.time_s[-1]:.1f} s of gait simulated at "
          f"{run.realtime_factor:.2f}x real time on one core (target >= 2x: "
          f"{'met' if run.realtime_factor >= 2 else 'MISSED'}); "
          f"{run.advance_per_cycle_mm:.2f} mm per cycle, slip ratio {run.slip_ratio:.3f}")
    t0 = time.perf_counter()
    steepest = max_slope(phys, 21.0, 0.8, gait)
    print(f"- `--max-slope`: {steepest:g} deg, found in {time.perf_counter() - t0:.1f} s")
    print("\n| numerics | advance per cycle (mm) | slip ratio | wall force (N) | real time |")
    print("|---|---|---|---|---|")
    for label, num in (("default: inertia x100, 0.5 ms step, 2 ms contacts", Numerics()),
                       ("real inertia, 0.1 ms step, 0.5 ms contacts",
                        Numerics(timestep=1e-4, contact_timeconst=5e-4, inertia_scale=1.0))):
        r = locomote(phys, tube, gait, num, snapshots=0)
        print(f"| {label} | {r.advance_per_cycle_mm:.2f} | {r.slip_ratio:.3f} | "
              f"{r.wall_normal_force_n:.1f} | {r.realtime_factor:.2f}x |")


if __name__ == "__main__":
    main()
