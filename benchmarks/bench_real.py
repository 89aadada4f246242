"""Real-robot scale: 30 joints, 9 tendons, 396 tracked tips (calibrate < 5, diagnose < 15 min).

Run by hand: ``.venv/bin/python benchmarks/bench_real.py``. The recording is
`calibration/tdcr-3seg/` (simulated, see calibration/README.md): pretension, stiffness and
tendon compliance that change from segment to segment, the links' weight with the robot
horizontal, a marker on a stalk, 0.3 mm tracker noise. `calibrate` is the whole command
(the full model and the frictionless baseline); `diagnose` starts from the same
description. The held-out tip error is in mm and in % of the 186 mm length; the noise
floor is the diagnosis's own estimate (the true tracker noise gives 0.48 mm).
"""

from __future__ import annotations

import time
from pathlib import Path

import yaml

import ujtool
from ujtool.fit.calibrate import calibrate
from ujtool.fit.diagnose import diagnose
from ujtool.io.dataset import read_dataset

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    robot = ujtool.load(ROOT / "designs/tdcr-3seg.yaml")
    folder = ROOT / "calibration/tdcr-3seg"
    data = read_dataset(folder, robot.tendon_names)
    length = robot.length_mm
    t0 = time.perf_counter()
    cal = calibrate(robot, data)
    took = time.perf_counter() - t0
    test = cal.after["test"].tip_mm.mean()
    print(f"calibrate: {took:6.1f} s for {len(data.samples)} shapes; held-out tip "
          f"{cal.before['test'].tip_mm.mean():.2f} -> {test:.2f} mm ({100 * test / length:.1f}%), "
          f"frictionless baseline {cal.baseline['test'].tip_mm.mean():.2f} mm", flush=True)
    t0 = time.perf_counter()
    report = diagnose(robot, data)
    took = time.perf_counter() - t0
    print(f"diagnose:  {took:6.1f} s; named {', '.join(report.named) or 'nothing'}; held-out "
          f"tip {report.test_before:.2f} -> {report.test_after:.2f} mm "
          f"({100 * report.test_after / length:.2f}%), noise floor "
          f"{report.noise_floor_mm:.2f} mm", flush=True)
    truth = yaml.safe_load((folder / "truth.yaml").read_text())["estimator_equivalent"]
    true_effects = truth["model.effects"]
    fitted = report.model_effects
    print("fitted model.effects (the truth in the same keys):")
    for name, values in fitted.items():
        true = true_effects.get(name)
        print(f"  {name}: {_round(values)}" + (f"  (true {_round(true)})" if true else ""))
    missed = [name for name in true_effects if name not in fitted]
    print(f"  true effects not named: {', '.join(missed) or 'none'}")


def _round(values: dict[str, float]) -> dict[str, float]:
    return {k: float(f"{v:.3g}") for k, v in values.items()}


if __name__ == "__main__":
    main()
