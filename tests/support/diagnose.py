"""The discrepancy confusion matrix's cases, shared by test_diagnose and conftest.

conftest starts the whole diagnoses in two low-priority worker processes at the
beginning of the session, so that they run while the other tests do; test_diagnose
collects their results. The data come from the truth simulator (never from the
estimation model with the effect switched on).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.diagnose import diagnose
from ujtool.io.dataset import read_dataset
from ujtool.truth.simulator import G, Truth, simulate, truth_with, write_dataset

ROBOT = "designs/ujtdcr-170.yaml"
K = Truth().joint_stiffness_nmm_per_rad  # N mm/rad
DOWN = (1.0, 0.0, 0.0)                     # gravity in the base frame (robot horizontal)

# effect -> (simulator setting, the model parameter it should come out as, its true value)
LIBRARY = {
    "gravity": ("1.0", lambda fx: np.linalg.norm([fx["wx"], fx["wy"], fx["wz"]]),
                1.0 * G / K),
    "payload": ("0.03", lambda fx: np.linalg.norm([fx["px"], fx["py"], fx["pz"]]), 0.03 / K),
    "dead_band": ("0.5", lambda fx: np.mean(list(fx.values())), 0.5),
    "backlash": ("0.6", lambda fx: fx["width"], 0.6),
    "stiffness_gradient": ("0.8", lambda fx: fx["g"], 0.8),
    # 15 %: the fitted sensor pose hides part of a length error by sliding the fibre along
    # the robot, so a smaller one barely stands above the noise at the tip.
    "link_length": ("0.15", lambda fx: fx["e"], 0.15),
    # a 4 deg set bend of the whole robot: 0.4 deg per joint of the ten
    "rest_bend": ("4", lambda fx: 10 * np.hypot(fx["x"], fx["y"]), 4.0),
    # 4 N mm of Coulomb friction in every joint: a 0.57 deg lag at 400 N mm/rad
    "joint_friction": ("4", lambda fx: fx["lag"], float(np.degrees(4.0 / K))),
}
NEGATIVE_SEEDS = (7, 8, 9)


#: The multi-segment robot's cases: a 3 x 4-link robot tracked at the tip by motion capture
#: (tip.csv, 0.3 mm noise), pretensioned or not, moved antagonistically (`segments`).
SEGMENTED = "tests/data/tdcr-3x4.yaml"
SEGMENTED_TRUTH = {"stiffness": "500", "stretch": "0.15"}   # N mm/rad, mm/N
# case -> (hidden effects, left out of the base calibration, parameter check)
# parameter check: effect -> (the fitted value, its true estimator value, tolerance share)
STIFF = (1.0, 0.6, 0.4)
SEGMENTED_LIBRARY: dict[str, tuple[dict[str, str], tuple[str, ...], dict]] = {
    "pretension": ({"pretension": "2"}, (), {
        "pretension": (lambda fx: np.mean(list(fx.values())), 2 * 0.15, 0.5)}),
    "segment_stiffness": ({"segment_stiffness": ",".join(map(str, STIFF))}, (), {
        "segment_stiffness": (lambda fx: fx["seg3"], STIFF[2] - 1.0, 0.3)}),
    # half of each tendon's compliance in its wire (grows with its length), half in the
    # servo: distal tendons 1.5 times as compliant as the base segment's
    "segment_stretch": ({"segment_stretch": "0.5"}, (), {
        "segment_stretch": (lambda fx: fx["seg3"], 0.15 * 0.5 * (2 / 3) * 500, 0.3)}),
    "tip_marker": ({"tip_marker": "3,0,12"}, ("tip_marker",), {
        "tip_marker": (lambda fx: np.linalg.norm([fx["x"], fx["y"], fx["z"]]),
                       float(np.hypot(3, 12)), 0.2)}),
}
#: Two effects at once: both must be named (in either order).
SEGMENTED_PAIR = ({"pretension": "2", "segment_stiffness": ",".join(map(str, STIFF))},
                  ("pretension", "segment_stiffness"))
#: Friction that grows with how far a tendon is wrapped: outside the library on purpose.
OUTSIDE = {"bend_friction": "3"}


def jobs(root: Path) -> dict[str, tuple]:
    """Case name -> its arguments for ``case``."""
    out: dict[str, tuple] = {e: ("prototype", {e: v}, (), 7, str(root / e))
                             for e, (v, _, _) in LIBRARY.items()}
    out.update({f"none{s}": ("prototype", {}, (), s, str(root / f"none{s}"))
                for s in NEGATIVE_SEEDS})
    for name, (hidden, without, _) in SEGMENTED_LIBRARY.items():
        out[f"seg:{name}"] = ("segmented", hidden, without, 5, str(root / f"seg-{name}"))
    out["seg:pair"] = ("segmented", SEGMENTED_PAIR[0], (), 5, str(root / "seg-pair"))
    out["seg:none"] = ("segmented", {}, (), 6, str(root / "seg-none"))
    out["seg:outside"] = ("segmented", OUTSIDE, (), 5, str(root / "seg-outside"))
    return out


def case(args: tuple) -> dict:
    """Simulate base effects (+ hidden ones), diagnose from a description that lacks them.
    Runs in a worker process."""
    kind, hidden, without, seed, folder = args
    if kind == "prototype":
        robot = ujtool.load(ROBOT)
        table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps=5)
        truth = truth_with(hidden, Truth(seed=seed, gravity_direction=DOWN))
        source = ROBOT
    else:
        robot = ujtool.load(SEGMENTED)
        groups = [t for _, t in robot.segments]
        table = trajectory_preset("segments", robot.tendon_names, 8.0, steps=3,
                                  segments=groups)
        truth = truth_with({**SEGMENTED_TRUTH, **hidden}, Truth(seed=seed, tip_only=True))
        source = SEGMENTED
    path = write_dataset(simulate(robot, table, truth), folder, source)
    report = diagnose(robot, read_dataset(path, robot.tendon_names), without=without)
    return {"named": list(report.named), "before": report.test_before, "after": report.test_after,
            "effects": report.model_effects, "floor": report.noise_floor_mm,
            "unexplained": report.unexplained, "floor_verdict": report.floor_verdict,
            "repeatability": None if report.repeatability is None
            else report.repeatability.to_json(),
            "alike": [a for s in report.steps for a in s.alike]}
