"""The calibration problem (``ujtool.fit.problem``): the tracked marker in the residuals,
and the analytic Jacobian columns against finite differences of the re-solved residuals."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import ujtool
from ujtool.fit.problem import CalibrationProblem
from ujtool.io.dataset import read_dataset
from ujtool.model import solve
from ujtool.model.effects import library
from ujtool.model.kinematics import link_frames


@pytest.fixture(scope="module")
def three() -> ujtool.Robot:
    return ujtool.load("designs/tdcr-3seg.yaml").with_updates({"model.stretch": 5.0})


@pytest.fixture(scope="module")
def tracked(three, tmp_path_factory) -> CalibrationProblem:
    """A tip-only calibration problem on feasible commands (the numbers of tip.csv do not matter
    for derivatives)."""
    rng = np.random.default_rng(0)
    folder = tmp_path_factory.mktemp("tracked")
    chain = three.to_model()
    rows = []
    while len(rows) < 10:  # keep the commands the model reaches: derivatives are smooth there
        cmd = rng.uniform(-1.0, 2.5, 9)
        if solve(chain, cmd).feasible:
            rows.append(cmd)
    act = pd.DataFrame(rows, columns=three.tendon_names)
    act.insert(0, "time", np.arange(10.0))
    act.insert(0, "sample", np.arange(10))
    act.to_csv(folder / "actuation.csv", index=False)
    pd.DataFrame({"sample": np.arange(10), "x": rng.normal(0, 20, 10),
                  "y": rng.normal(0, 20, 10), "z": 150 + rng.normal(0, 5, 10)}).to_csv(
        folder / "tip.csv", index=False)
    lib = library(tuple(three.tendon_names), False, 3, True)
    effects = [lib[k] for k in ("dead_band", "pretension", "segment_stretch",
                                "segment_stiffness", "rest_bend", "joint_friction", "gravity",
                                "payload")]
    return CalibrationProblem(three, read_dataset(folder, three.tendon_names), effects=effects)


def test_tip_only_calibration_fits_the_marker_with_the_registration(tracked):
    assert tracked.effects[0].name == "tip_marker"
    assert [n for n in tracked.names if "tip_marker" in n] == [
        "effects.tip_marker.x", "effects.tip_marker.y", "effects.tip_marker.z"]


def test_the_marker_is_carried_by_the_last_link(tracked):
    theta = tracked.initial.copy()
    theta[9:12] = [1.0, -2.0, 8.0]
    k = np.array([3])
    r = tracked.residuals(theta, k, {})[0]
    eq = tracked.shapes(theta, k)[0]
    frames, origins = link_frames(eq.joint_angles, tracked.chain.link_lengths)
    marker = origins[-1] + frames[-1] @ np.array([1.0, -2.0, 8.0])
    measured = tracked.dataset.tip[int(tracked.dataset.samples[3])]
    np.testing.assert_allclose(r, measured - marker, atol=1e-9)  # registration identity


@pytest.mark.slow
def test_analytic_columns_match_finite_differences(tracked):
    """friction, stretch, the marker, dead band, pretension, segment stretch and stiffness,
    a rest bend, joint friction (its joints sticking carry the shape before's derivatives
    along the sequence), gravity and a tip load (as vectors):
    implicit sensitivities (one linear solve per shape) against central differences of the
    re-solved residuals."""
    rng = np.random.default_rng(1)
    theta = tracked.initial.copy()
    theta[0], theta[1] = 0.05, 4.0
    theta[9:] = rng.uniform(0.2, 1.0, len(theta) - 9)
    theta[-6:] = rng.uniform(-2e-4, 2e-4, 6)  # link weight and tip load, rad/mm
    # shapes the model reaches at these parameters (a closest-feasible shape is not smooth)
    idx = np.array([k for k, e in enumerate(tracked.shapes(theta, np.arange(10)))
                    if e.feasible])
    assert len(idx) >= 6
    J = tracked.forget().jacobian(theta, idx, {})  # each shape continued from the one before
    for j, name in enumerate(tracked.names):
        if name == "sensor.arc_offset":
            continue  # no effect on a tracked tip
        h = 1e-10 if ("gravity" in name or "payload" in name) else 1e-6 * max(1.0, abs(theta[j]))
        up, down = theta.copy(), theta.copy()
        up[j] += h
        down[j] -= h
        fd = (tracked.residuals(up, idx, {})[0] - tracked.residuals(down, idx, {})[0]) / (2 * h)
        scale = max(float(np.abs(fd).max()), 1e-9)
        assert np.abs(fd - J[:, j]).max() <= 1e-3 * scale, name


def test_the_description_own_effects_are_the_model_as_estimate_has_it(three, tracked):
    """A description's own effects (a command-side pretension and dead band, a geometric
    segment stiffness) are part of the problem's model exactly as ``estimate`` has them:
    `evaluate` and a calibration starting from a diagnosed description see the described
    robot, not the bare one."""
    described = three.with_updates({"model.effects": {
        "pretension": {"seg1": 0.4, "seg2": 0.6, "seg3": 0.3},
        "dead_band": {three.tendon_names[0]: 0.5},
        "segment_stiffness": {"seg2": -0.3, "seg3": 0.5}}})
    problem = CalibrationProblem(described, tracked.dataset)
    idx = np.arange(len(tracked.dataset.samples))
    ours = np.array([e.tip for e in problem.shapes(problem.initial, idx)])
    table = tracked.dataset.actuation.displacement
    theirs = np.array([s.tip_mm for s in ujtool.Estimator(described).estimate_sequence(table)])
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    bare = CalibrationProblem(three, tracked.dataset)
    bare_tips = np.array([e.tip for e in bare.shapes(bare.initial, idx)])
    assert np.abs(bare_tips - ours).max() > 1.0  # the effects matter at these commands
    # A fitted effect the description holds starts from the description's values.
    lib = library(tuple(three.tendon_names), False, 3, True)
    fitted = CalibrationProblem(described, tracked.dataset, effects=[lib["pretension"]])
    np.testing.assert_allclose(fitted.effect_values(fitted.initial)["pretension"],
                               [0.4, 0.6, 0.3])
