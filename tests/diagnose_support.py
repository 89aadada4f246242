"""The discrepancy confusion matrix's cases, shared by test_diagnose and conftest.

conftest starts the nine whole diagnoses in two low-priority worker processes at the
beginning of the session, so that they run while the other tests do; test_diagnose
collects their results. The data come from the truth simulator (never from the
estimation model with the effect switched on).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ujtool
from ujtool.data import read_dataset
from ujtool.diagnose import diagnose
from ujtool.simulate import G, Truth, simulate, trajectory_preset, truth_with, write_dataset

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
}
NEGATIVE_SEEDS = (7, 8, 9)


def jobs(root: Path) -> dict[str, tuple[str, str, int, str]]:
    """Case name -> (hidden effect or "", its setting, seed, dataset folder)."""
    out = {e: (e, v, 7, str(root / e)) for e, (v, _, _) in LIBRARY.items()}
    out.update({f"none{s}": ("", "0", s, str(root / f"none{s}")) for s in NEGATIVE_SEEDS})
    return out


def case(args: tuple[str, str, int, str]) -> dict:
    """Simulate base effects (+ one hidden effect), diagnose from a description that
    lacks it. Runs in a worker process."""
    effect, value, seed, folder = args
    robot = ujtool.load(ROBOT)
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps=5)
    truth = truth_with({effect: value} if effect else {}, Truth(seed=seed, gravity_direction=DOWN))
    path = write_dataset(simulate(robot, table, truth), folder, ROBOT)
    report = diagnose(robot, read_dataset(path, robot.tendon_names))
    return {"named": report.named, "before": report.test_before, "after": report.test_after,
            "effects": report.model_effects(),
            "alike": [a for s in report.steps for a in s.alike]}
