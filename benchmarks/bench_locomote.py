"""`ujtool locomote`: the README's run (the bundled rolling robot routed for the 75 deg helix
in the 21 mm rubber tube, helical-roll at 0.33 Hz, amplitude 30 mm, its tether, 3 cycles),
its speed and what `--check-numerics`, `--max-slope` and `--pull-out` cost; then the default
numerics' convergence on every case the defaults are chosen for (docs/locomote.md,
"Numerics").

Run by hand: ``.venv/bin/python benchmarks/bench_locomote.py``.

- Targets: the README's run at least 2x faster than real time on one core (physics steps
  and everything measured at each); halving the time step changes the advance per cycle by
  at most 5 % on the README's run, the routed pull (23.39 mm) and every design of the
  bundled locomotion study (studies/loco-climb.yaml: twist 36 and 42 deg per link, 18 and
  20 links, each at its helix's lead pull times 1.28, as the sweep runs them, its single
  cycle), each on a slope of 0 and of 30 deg.
- The convergence table runs each case at the default step and at half of it: its
  `--check-numerics`.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pathlib import Path  # noqa: E402

import ujtool  # noqa: E402
from ujtool.design.routing import Request, design_routing  # noqa: E402
from ujtool.dynamics.locomote import (  # noqa: E402
    GaitRequest,
    Options,
    check_numerics,
    locomote,
    max_slope,
)
from ujtool.dynamics.pullout import pull_out  # noqa: E402
from ujtool.dynamics.robot import physical_robot  # noqa: E402
from ujtool.dynamics.tube import Tube  # noqa: E402
from ujtool.study.measures import measure  # noqa: E402
from ujtool.study.spec import SweepSpec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _timed(f, *args, **kwargs):
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t0


def main() -> None:
    robot = ujtool.load(ROOT / "designs" / "locomotion-helix.yaml")
    routed = design_routing(robot, Request(75.0, 21.0)).robot
    phys = physical_robot(routed)
    gait = GaitRequest(0.33, 30.0, 3.0)
    tube = Tube(21.0)
    run = locomote(phys, tube, gait)
    print(f"- README run: {run.outcome}, {run.advance_per_cycle_mm:.2f} mm per cycle, slip "
          f"ratio {run.slip_ratio:.3f}, wall force {run.wall_normal_force_n:.1f} N; "
          f"{run.time_s[-1]:.1f} s of gait at {run.realtime_factor:.2f}x real time on one "
          f"core (target >= 2x: {'met' if run.realtime_factor >= 2 else 'MISSED'})")
    checked, took = _timed(check_numerics, phys, tube, gait, run)
    c = checked.numerics_check
    print(f"- `--check-numerics`: {took:.1f} s more; half the step gives "
          f"{c.advance_per_cycle_mm:.2f} mm per cycle ({c.change_pct:+.2f} %)")
    steepest, took = _timed(max_slope, phys, tube, gait)
    print(f"- `--max-slope`: {steepest:g} deg, found in {took:.1f} s")
    test, took = _timed(pull_out, phys, tube, 30.0)
    print(f"- `--pull-out`: {test.force_n:.2f} N (wall force {test.normal_force_n:.2f} N) in "
          f"{took:.1f} s")
    print("\n| case | slope (deg) | outcome | advance per cycle (mm) | at half the step | "
          "change | converged |")
    print("|---|---|---|---|---|---|---|")
    for label, p, g in _cases(phys, routed):
        for slope in (0.0, 30.0):
            t = Tube(21.0, slope)
            r = check_numerics(p, t, g, locomote(p, t, g, Options(snapshots=0)))
            c = r.numerics_check
            print(f"| {label} | {slope:g} | {r.outcome} | {r.advance_per_cycle_mm:.2f} | "
                  f"{c.advance_per_cycle_mm:.2f} | {c.change_pct:+.1f} % | "
                  f"{'yes' if c.converged else 'NO'} |", flush=True)


def _cases(phys, routed):
    yield "README: 30 mm, 3 cycles", phys, GaitRequest(0.33, 30.0, 3.0)
    yield "routed pull: 23.39 mm, 3 cycles", phys, GaitRequest(0.33, 23.3876, 3.0)
    spec = SweepSpec.from_file(ROOT / "studies" / "loco-climb.yaml")
    settings = spec.settings["locomotion"]
    for design in spec.designs():
        robot = spec.robot(design.updates)
        helix = measure("helix", robot, {"tube": float(settings["tube"])})
        amplitude = float(settings["amplitude_scale"]) * helix["helix.lead_mm"]
        label = ", ".join(f"{k.split('.')[-2] if k.endswith('count') else 'twist'} {v:g}"
                          for k, v in design.updates.items())
        yield (f"loco-climb {label}: {amplitude:.1f} mm", physical_robot(robot),
               GaitRequest(float(settings["frequency"]), amplitude, float(settings["cycles"])))


if __name__ == "__main__":
    main()
