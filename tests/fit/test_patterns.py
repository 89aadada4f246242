"""Motion patterns (ujtool.fit.patterns) and diagnose's check by pattern: samples grouped by
what moves, and a diagnosis of data whose train and val move different combinations that
makes val no worse than calibrate alone."""

from __future__ import annotations

import numpy as np
import pytest

import ujtool
from tests.support.diagnose import SEGMENTED, SEGMENTED_TRUTH
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.fit.diagnose import MIN_FOLD_SHARE, MIN_PATTERN_T, PatternCheck
from ujtool.fit.patterns import MIN_SAMPLES, motion_patterns, pattern_names

from ..conftest import DESIGNS


def test_a_segment_counts_when_one_of_its_tendons_is_pulled():
    robot = ujtool.load(SEGMENTED)
    names = robot.tendon_names
    rows = np.zeros((4, len(names)))
    rows[1, names.index("s1a")] = 3.0
    rows[1, names.index("s1b")] = -1.5        # paid out: not pulled
    rows[2, [names.index("s2b"), names.index("s3c")]] = 2.0
    rows[3, names.index("s3a")] = 0.5         # below 1 mm: at rest
    assert pattern_names(robot, rows) == ["", "seg1", "seg2+seg3", ""]


def test_one_segment_is_grouped_by_its_tendons():
    robot = ujtool.load(DESIGNS / "ujtdcr-170.yaml")
    rows = np.array([[3.0, 0, 0], [0, 2.0, 2.0], [0, 0, 0.2]])
    assert pattern_names(robot, rows) == ["p0", "h1+h2", ""]


def test_small_patterns_and_the_rest_join_no_fold():
    robot = ujtool.load(SEGMENTED)
    names = robot.tendon_names
    rows = np.zeros((40, len(names)))
    rows[:20, names.index("s1a")] = 4.0
    rows[20:20 + MIN_SAMPLES - 1, names.index("s2a")] = 4.0   # one short of a fold
    found = motion_patterns(robot, rows, np.arange(40))
    assert list(found.groups) == ["seg1"] and not found.enough
    assert found.groups["seg1"].tolist() == list(range(20))


def test_the_pattern_rule():
    helps = PatternCheck((("a", 10, 3.0, 2.0), ("b", 10, 3.0, 2.5), ("c", 10, 3.0, 3.1)),
                         MIN_PATTERN_T + 1)
    assert helps.improved == 2 and 2 >= MIN_FOLD_SHARE * 3 and helps.passed
    one_fold = PatternCheck((("a", 10, 3.0, 2.0), ("b", 10, 3.0, 3.5), ("c", 10, 3.0, 3.1)),
                            MIN_PATTERN_T + 1)
    assert not one_fold.passed
    noisy = PatternCheck(helps.folds, MIN_PATTERN_T - 0.5)
    assert not noisy.passed
    assert "2 of 3 improve" in helps.text()


@pytest.mark.slow
def test_a_diagnosis_of_other_combinations_makes_val_no_worse_than_calibrate(tmp_path):
    """Train moves one segment at a time, val all of them together; the robot hides a
    pretension. Diagnose names it (it helps on each segment's motions when fitted without
    them), and val is no worse than the base calibration refitted on all of train (what
    diagnose writes when it names nothing): here 1.9 mm against 4.2."""
    from ujtool.fit.calibrate import Calibrator, refit_all
    from ujtool.fit.diagnose import diagnose
    from ujtool.fit.problem import CalibrationProblem
    from ujtool.io.dataset import read_dataset
    from ujtool.truth.simulator import Truth, simulate, truth_with, write_dataset

    robot = ujtool.load(SEGMENTED)
    groups = [t for _, t in robot.segments]
    table = trajectory_preset("segments", robot.tendon_names, 8.0, steps=3, segments=groups)
    names = pattern_names(robot, table)
    single = np.array([n.count("+") == 0 for n in names])  # one segment, or at rest
    truth = truth_with({**SEGMENTED_TRUTH, "pretension": "2"}, Truth(seed=3, tip_only=True))
    data = {}
    for part, rows in (("train", table[single]), ("val", table[~single])):
        folder = write_dataset(simulate(robot, rows, truth), tmp_path / part, SEGMENTED)
        data[part] = read_dataset(folder, robot.tendon_names)
    assert set(pattern_names(robot, table[~single])) == {"seg1+seg2+seg3"}

    def val_rmse(description) -> float:
        problem = CalibrationProblem(description, data["val"])
        scores = problem.score(problem.initial, np.arange(len(data["val"].samples)))
        return scores.tip_rmse_centred_mm

    base = Calibrator().fit(robot, data["train"])
    refitted, _ = refit_all(base)
    calibrated = robot.with_updates(refitted.problem_.view(refitted.params_).updates())
    report = diagnose(robot, data["train"])
    diagnosed = robot.with_updates(report.updates)
    assert report.patterns is not None and report.patterns.enough
    assert "pretension" in report.named  # the true one, helping on every held-out pattern
    assert val_rmse(diagnosed) <= 1.02 * val_rmse(calibrated), report.named
