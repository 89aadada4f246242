"""Time `inverse` along a tip path (warm) and `workspace`, against an SLSQP-over-estimate
baseline on the same targets.

Run: .venv/bin/python benchmarks/bench_inverse.py

- 10 joints / 3 tendons (designs/ujtdcr-170.yaml): 60 targets along a sweep of shapes
  (p0 pulled 0..4 mm, h1 at 1 mm), each from the previous solution. Baseline: scipy's
  SLSQP minimizing the squared tip error over the three displacements, the estimator in the
  loop (warm), from the previous target's answer (the first from the inverse's, the start
  the inverse has too). Times: the best of five runs along the path (three for the
  baseline), timeit's convention: a slower run measures the machine's other load.
- 30 joints / 9 tendons (designs/tdcr-3seg.yaml): a 30 mm circle 15 mm below the straight
  tip, 60 targets.
- `workspace` of 10,000 samples of the prototype.
- Round trips: 500 random reachable displacement sets per bundled design (and with friction
  0.1 on the single segments) -> the tip estimated cold -> inverse from the straight robot
  -> the displacements found estimated cold: how many come back within 0.01 mm, and how
  many the inverse itself reached (its answer an equilibrium of the model).
Targets: at most 1 ms per target (10/3) and 5 ms (30/9) warm; 10,000 workspace samples in
under 10 s.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import ujtool
from ujtool.shapes.workspace import reachable_displacements

ROOT = Path(__file__).resolve().parents[1]


def _warm(robot: ujtool.Robot, targets: np.ndarray, repeats: int = 5
          ) -> tuple[float, float, int]:
    """Per-target time along the path (the best of ``repeats`` runs, each from the same
    first solution: timeit's convention, a slower run measures the machine's other load),
    the largest tip error and the reachable count."""
    solver = ujtool.InverseSolver(robot)
    solver.solve(targets[0])  # set-up (the seed shapes) outside the timing
    times = []
    for _ in range(repeats):
        solver.reset()
        solver.solve(targets[0])
        t0 = time.perf_counter()
        sols = [solver.solve(x) for x in targets[1:]]
        times.append((time.perf_counter() - t0) / len(sols))
    return min(times), max(s.tip_error_mm for s in sols), sum(
        s.reachable for s in sols)


def _slsqp(robot: ujtool.Robot, targets: np.ndarray, repeats: int = 3
           ) -> tuple[float, float]:
    """SLSQP over the displacements, the estimator in the loop, from the inverse's answer
    to the first target (the same start the inverse has), then each from the last; the
    best of ``repeats`` runs."""
    names = robot.tendon_names
    first = ujtool.inverse(robot, targets[0])
    times, worst = [], 0.0
    for _ in range(repeats):
        est = ujtool.Estimator(robot)
        x = np.array([first.displacements.get(k, 0.0) for k in names])
        t0 = time.perf_counter()
        for target in targets[1:]:
            def cost(d: np.ndarray, target: np.ndarray = target,
                     est: ujtool.Estimator = est) -> float:
                tip = est.estimate(dict(zip(names, map(float, d), strict=True))).tip_mm
                return float(np.sum((tip - target) ** 2))
            res = minimize(cost, x, method="SLSQP", bounds=[(-20, 20)] * len(names),
                           options={"ftol": 1e-14, "maxiter": 200, "eps": 1e-6})
            x = res.x
            worst = max(worst, float(np.sqrt(res.fun)))
        times.append((time.perf_counter() - t0) / (len(targets) - 1))
    return min(times), worst


def _round_trips(robot: ujtool.Robot, count: int) -> tuple[int, int, int, float]:
    """(tried, reached by the inverse, back within 0.01 mm through the cold estimate, ms
    per inverse)."""
    est, solver = ujtool.Estimator(robot), ujtool.InverseSolver(robot)
    names = robot.tendon_names
    tried = reached = back = 0
    spent = 0.0
    for d in reachable_displacements(robot, count, seed=3):
        releasing = [k for k, v in zip(names, d, strict=True) if v < 0]
        target = est.estimate(d, releasing=releasing, warm=False)
        if not target.feasible:
            continue
        tried += 1
        solver.reset()
        t0 = time.perf_counter()
        sol = solver.solve(target.tip_mm)
        spent += time.perf_counter() - t0
        found = [sol.displacements[k] for k in names]
        again = est.estimate(sol.displacements, releasing=[k for k, v in zip(names, found,
                                                                          strict=True)
                                                           if v < 0], warm=False)
        reached += sol.reachable
        back += bool(sol.reachable and np.linalg.norm(again.tip_mm - target.tip_mm) < 0.01)
    return tried, reached, back, 1e3 * spent / max(tried, 1)


def main() -> None:
    proto = ujtool.load(ROOT / "designs/ujtdcr-170.yaml")
    est = ujtool.Estimator(proto)
    sweep = np.array([est.estimate({"p0": float(v), "h1": 1.0}).tip_mm
                      for v in np.linspace(0.0, 4.0, 61)])
    per, worst, ok = _warm(proto, sweep)
    base, base_worst = _slsqp(proto, sweep)
    print("inverse along a path, warm, per target:")
    print(f"  10 joints, 3 tendons:  {per * 1e3:7.2f} ms (target <= 1 ms), largest tip error "
          f"{worst:.1e} mm, {ok}/{len(sweep) - 1} reachable")
    print(f"  SLSQP over estimate:   {base * 1e3:7.2f} ms, largest tip error {base_worst:.1e} mm"
          f"  (ratio {base / per:.1f}x)")
    three = ujtool.load(ROOT / "designs/tdcr-3seg.yaml")
    ring = np.linspace(0, 2 * np.pi, 61)
    circle = np.column_stack([30 * np.cos(ring), 30 * np.sin(ring),
                              np.full(61, three.length_mm - 15.0)])
    per9, worst9, ok9 = _warm(three, circle)
    print(f"  30 joints, 9 tendons:  {per9 * 1e3:7.2f} ms (target <= 5 ms), largest tip error "
          f"{worst9:.1e} mm, {ok9}/{len(circle) - 1} reachable")
    t0 = time.perf_counter()
    ws = ujtool.workspace(proto, 10_000)
    dt = time.perf_counter() - t0
    print(f"workspace, 10,000 samples of the prototype: {dt:.2f} s (target < 10 s); reach "
          f"{ws.reach_mm:.1f} mm, lateral {ws.lateral_reach_mm:.1f} mm, hull "
          f"{ws.volume_mm3 / 1000:.0f} cm^3, on a stop {100 * ws.on_stop_fraction:.0f}%")
    print("round trips, 500 random reachable displacement sets each (cold both ways):")
    # the single segments without and with friction; the three-segment ones as they are
    for name, frictions in (("ujtdcr-170", (0.0, 0.1)), ("ujtdcr-170-fab", (0.0, 0.1)),
                            ("locomotion-helix", (0.0, 0.1)), ("tdcr-3seg", (None,)),
                            ("multisegment-30", (None,))):
        robot = ujtool.load(ROOT / f"designs/{name}.yaml")
        for mu in frictions:
            case = robot if mu is None else robot.with_updates({"model.friction": mu})
            tried, reached, back, ms = _round_trips(case, 500)
            label = f"{name}" + ("" if mu is None else f", friction {mu:g}")
            print(f"  {label:32s} {back}/{tried} within 0.01 mm, {reached} reached by the "
                  f"inverse; {ms:.1f} ms per cold target")


if __name__ == "__main__":
    main()
