"""`ujtool inverse` / `workspace`: displacements for tip targets, checked by estimating again.

Every check goes through the forward estimator (``ujtool.Estimator``), which the inverse
does not use to find its solution: the targets are tips of random reachable shapes, the
solutions are estimated from scratch, the closest reachable tip of an unreachable target
is compared with a brute-force sample of reachable tips.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize
from typer.testing import CliRunner

import ujtool
from ujtool.cli import app
from ujtool.errors import ArgumentError
from ujtool.model import kinematics
from ujtool.model.estimate import solve
from ujtool.model.inverse import equilibrium_at_tensions

ROOT = Path(__file__).resolve().parents[2]
DESIGNS = ROOT / "designs"
SINGLE_SEGMENT = ["ujtdcr-170", "ujtdcr-170-fab", "locomotion-helix"]
MULTI_SEGMENT = ["tdcr-3seg", "multisegment-30"]
ROUND_TRIPS = 500
runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def _limit(robot: ujtool.Robot, tendon: str) -> float:
    servos = {s.tendon: s.max_displacement for s in (robot.actuators.servos
                                                     if robot.actuators else [])}
    return servos.get(tendon, np.inf)


def _moving_from_zero(robot: ujtool.Robot, d: np.ndarray) -> list[str]:
    """The tendons a move from zero to ``d`` releases: friction acts the other way."""
    return [k for k, v in zip(robot.tendon_names, d, strict=True) if v < 0]


def _with_friction(robot: ujtool.Robot, mu: float) -> ujtool.Robot:
    return robot.with_updates({"model.friction": mu})


def _round_trip(robot: ujtool.Robot, est: ujtool.Estimator, solver: ujtool.InverseSolver,
                d: np.ndarray) -> tuple[ujtool.TipSolution, np.ndarray, object]:
    """Displacements ``d`` -> the tip estimated cold -> inverse from the straight robot ->
    (the solution, the target, the estimate at the displacements found, cold)."""
    target = est.estimate(d, releasing=_moving_from_zero(robot, d), warm=False).tip_mm
    solver.reset()
    sol = solver.solve(target)
    found = np.array([sol.displacements[k] for k in robot.tendon_names])
    again = est.estimate(sol.displacements, releasing=_moving_from_zero(robot, found),
                         warm=False)
    return sol, target, again


@pytest.mark.parametrize("name,friction", [(name, mu) for name in SINGLE_SEGMENT
                                           for mu in (0.0, 0.1)])
@pytest.mark.slow
def test_round_trip_through_the_estimator(name, friction):
    """500 random reachable displacement sets -> the estimated tip -> inverse -> the
    estimate at the displacements found puts the tip on that target (0.01 mm), with no
    tendon pushing and every displacement within the servos' range. Without friction every
    one; with it (mu = 0.1) all but a few of the helix design's, where releasing tendons
    leave only solutions whose friction contradicts their own motion. Those few are
    reported unreachable, with the tip the estimate gives (measured: 500, 500 and 498 of
    500)."""
    robot = _with_friction(ujtool.load(DESIGNS / f"{name}.yaml"), friction)
    est = ujtool.Estimator(robot)
    solver = ujtool.InverseSolver(robot)
    met = 0
    for d in ujtool.shapes.workspace.reachable_displacements(robot, ROUND_TRIPS, seed=3):
        sol, target, again = _round_trip(robot, est, solver, d)
        error = float(np.linalg.norm(again.tip_mm - target))
        assert min(again.equilibrium.tension_scale) >= 0
        for k, v in sol.displacements.items():
            assert abs(v) <= _limit(robot, k) + 1e-9
        # friction acts against the motion it reports: a taut tendon pulled from zero has
        # gamma +1, one released -1
        taut = np.array([sol.shape.tensions[k] > 0 for k in robot.tendon_names])
        moved = np.sign([sol.displacements[k] for k in robot.tendon_names])
        if friction > 0:
            assert np.all((sol.gamma == moved)[taut & (moved != 0)])
        if sol.reachable and error < 0.01:
            met += 1
            continue
        # a miss is never claimed: unreachable, and the tip it reports is the estimate's
        assert not sol.reachable, (name, friction, d, sol.tip_error_mm, error)
        assert np.linalg.norm(sol.tip_mm - again.tip_mm) < 0.01
    assert met == ROUND_TRIPS if friction == 0 else met >= 0.99 * ROUND_TRIPS


@pytest.mark.slow
@pytest.mark.parametrize("name", MULTI_SEGMENT)
def test_multi_segment_round_trip_through_the_estimator(name):
    """Three segments, nine tendons, a 3-D tip: 100 random reachable displacement sets.
    The inverse reaches all but a few targets, and the displacements it finds hold the
    shape it reports: the estimate started there stays there (an equilibrium of the
    forward model). Started cold, the estimator finds another equilibrium for a few of
    them (docs/inverse.md, Limits); a miss is never reported reachable and feasible at
    once. Measured: 99 of 99 and 98 of 99 met through the cold estimate."""
    robot = ujtool.load(DESIGNS / f"{name}.yaml")
    est = ujtool.Estimator(robot)
    solver = ujtool.InverseSolver(robot)
    chain = robot.to_model()
    reached = met = tried = 0
    for d in ujtool.shapes.workspace.reachable_displacements(robot, 100, seed=4):
        if not est.estimate(d, releasing=_moving_from_zero(robot, d), warm=False).feasible:
            continue
        tried += 1
        sol, target, again = _round_trip(robot, est, solver, d)
        if sol.reachable:
            reached += 1
            eq = sol.shape.equilibrium
            stays = solve(chain, eq.commanded, eq.gamma, q0=eq.joint_angles,
                          t0=eq.tension_scale)
            assert stays.converged and stays.feasible
            assert np.linalg.norm(stays.tip - target) < 0.01
        if sol.reachable and np.linalg.norm(again.tip_mm - target) < 0.01:
            met += 1
            assert min(again.equilibrium.tension_scale) >= 0
        else:
            assert not sol.reachable or not again.feasible
    assert tried >= 90 and reached >= 0.98 * tried and met >= 0.95 * tried


def test_friction_follows_the_motion_from_the_present_displacements():
    """With friction a released tendon keeps more tension toward the tip than a pulled one.
    A shape reached by releasing p0 from 8 mm: the inverse from there (``--from p0=8``)
    finds displacements that, estimated releasing, land on it; from 0 (pulling) it needs
    others."""
    robot = _with_friction(ujtool.load(DESIGNS / "ujtdcr-170.yaml"), 0.15)
    est = ujtool.Estimator(robot)
    d = {"p0": 4.0, "h1": -1.0, "h2": -1.0}
    target = est.estimate(d, releasing=["p0", "h1", "h2"], warm=False).tip_mm
    released = ujtool.inverse(robot, target, start={"p0": 8.0})
    assert released.reachable
    back = est.estimate(released.displacements, releasing=["p0", "h1", "h2"], warm=False)
    assert np.linalg.norm(back.tip_mm - target) < 0.01
    pulled = ujtool.inverse(robot, target)
    assert abs(pulled.displacements["p0"] - released.displacements["p0"]) > 0.01


@pytest.mark.parametrize("n", [10, 30])
def test_the_tip_jacobian_is_the_derivative_of_the_tip(n):
    """The inverse's tip Jacobian: the last row of the backbone's, and the tip's finite
    differences."""
    rng = np.random.default_rng(n)
    q, lengths = rng.uniform(-0.4, 0.4, 2 * n), rng.uniform(5.0, 20.0, n)
    vertices, jac = kinematics.backbone_and_tip_jacobian(q, lengths)
    frames, origins = kinematics.link_frames(q, lengths)
    np.testing.assert_allclose(vertices, origins, atol=1e-12)
    np.testing.assert_allclose(jac, kinematics.vertex_jacobian(q, frames, origins)[-1],
                               atol=1e-10)
    fd = np.column_stack([(kinematics.tip_position(q + h, lengths)
                           - kinematics.tip_position(q - h, lengths)) / 2e-6
                          for h in np.eye(2 * n) * 1e-6])
    np.testing.assert_allclose(jac, fd, atol=1e-6)


def test_a_redundant_robot_gets_the_least_tension_near_its_solution():
    """Nine tendons for a 3-D tip: among the tensions that hold the tip on the target, the
    solution's are the least (|t|^2), checked by SLSQP minimizing |t|^2 under the tip
    equality and t >= 0 from the solution itself (finite-difference gradients through the
    equilibrium at given tensions)."""
    robot = ujtool.load(DESIGNS / "tdcr-3seg.yaml")
    chain = robot.to_model()
    target = np.array([25.0, -10.0, robot.length_mm - 12.0])
    sol = ujtool.inverse(robot, target)
    assert sol.reachable
    t0 = sol.shape.equilibrium.tension_scale
    gamma, q_start = np.ones(chain.n_tendons), sol.shape.equilibrium.joint_angles
    scale = float(t0.max())

    def tip(u: np.ndarray) -> np.ndarray:
        q = equilibrium_at_tensions(chain, u * scale, gamma, q_start)[0]
        return chain.tip(q) - target

    res = minimize(lambda u: float(u @ u), t0 / scale, method="SLSQP",
                   constraints=[{"type": "eq", "fun": tip}],
                   bounds=[(0.0, None)] * chain.n_tendons,
                   options={"ftol": 1e-12, "maxiter": 200})
    assert np.linalg.norm(tip(res.x)) < 1e-3
    assert float(t0 @ t0) <= (res.x @ res.x) * scale ** 2 * (1 + 1e-3)


def _brute_force(robot, samples: int) -> np.ndarray:
    return ujtool.workspace(robot, samples, seed=11).tips


@pytest.mark.slow
def test_an_unreachable_target_gets_the_closest_reachable_tip():
    robot = ujtool.load(DESIGNS / "ujtdcr-170.yaml")
    tips = _brute_force(robot, 4000)
    for target in ([0.0, 0.0, 200.0],    # beyond the length
                   [150.0, 0.0, 20.0],   # beyond the bend
                   [40.0, 0.0, 120.0]):  # inside the reach, off the tip's surface
        sol = ujtool.inverse(robot, target)
        assert not sol.reachable and sol.binding in ujtool.shapes.inverse.BINDINGS
        nearest = float(np.linalg.norm(tips - target, axis=1).min())
        assert sol.tip_error_mm <= nearest + 0.05
        assert sol.tip_error_mm > 1.0


def test_a_servo_limit_binds_and_is_named():
    robot = ujtool.load(DESIGNS / "ujtdcr-170.yaml")
    servos = [s.model_dump() | {"max_displacement": 1.0} for s in robot.actuators.servos]
    tight = robot.with_updates({"actuators.servos": servos})
    d = {"p0": 3.0, "h1": -1.0, "h2": -1.0}
    target = ujtool.estimate(robot, d).tip_mm
    sol = ujtool.inverse(tight, target)
    assert not sol.reachable and sol.binding == "max_displacement"
    assert sol.displacements["p0"] == pytest.approx(1.0, abs=1e-4)
    assert max(abs(v) for v in sol.displacements.values()) <= 1.0 + 1e-6


def _circle(n: int = 60, radius: float = 30.0) -> np.ndarray:
    """A circle across the three-segment robot's reach, 15 mm below its straight tip."""
    robot = ujtool.load(DESIGNS / "tdcr-3seg.yaml")
    height = robot.length_mm - 15.0
    ring = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([radius * np.cos(ring), radius * np.sin(ring), np.full(n, height)])


@pytest.mark.parametrize("shape", ["circle", "line"])
def test_a_path_is_followed_with_continuous_displacements(shape):
    """A circle and a straight line in a plane across the tip's reach of a three-segment
    robot (a single segment's tips lie on a surface: it cannot follow a plane): every row
    reachable, each from the previous solution, and neighbouring solutions close (no jumps
    between branches)."""
    robot = ujtool.load(DESIGNS / "tdcr-3seg.yaml")
    if shape == "circle":
        targets = _circle(40)
    else:
        targets = np.column_stack([np.linspace(-30, 30, 41), np.linspace(-10, 20, 41),
                                   np.full(41, robot.length_mm - 15.0)])
    solver = ujtool.InverseSolver(robot)
    sols = solver.solve_path(targets)
    assert all(s.reachable for s in sols)
    table = np.array([[s.displacements[k] for k in robot.tendon_names] for s in sols])
    steps = np.abs(np.diff(table, axis=0)).max(axis=1)
    spacing = np.linalg.norm(np.diff(targets, axis=0), axis=1).max()
    assert steps.max() < 1.0 * spacing  # no tendon jumps: mm of tendon per mm of tip
    assert steps.max() < 3 * np.median(steps) + 1e-3


def _targets_file(path: Path, targets: np.ndarray) -> Path:
    pd.DataFrame({"sample": np.arange(len(targets)), "time": np.arange(len(targets)) * 0.5,
                  "x": targets[:, 0], "y": targets[:, 1], "z": targets[:, 2]}).to_csv(
        path, index=False)
    return path


def _single_segment_path(n: int) -> np.ndarray:
    """Tips of the prototype along a sweep of its shapes: p0 pulled 0..4 mm with h1 at 1."""
    robot = ujtool.load(DESIGNS / "ujtdcr-170.yaml")
    est = ujtool.Estimator(robot)
    return np.array([est.estimate({"p0": float(v), "h1": 1.0}).tip_mm
                     for v in np.linspace(0.0, 4.0, n)])


# -- the commands ---------------------------------------------------------------------------------

def test_inverse_command_prints_and_round_trips(tmp_path):
    robot = DESIGNS / "ujtdcr-170.yaml"
    target = ujtool.estimate(ujtool.load(robot), {"h1": 3.0}).tip_mm
    tip = ",".join(f"{v:.6f}" for v in target)
    result = run("inverse", robot, "--tip", tip, "--json", "--plot", tmp_path / "s.png")
    assert result.exit_code == 0, result.output
    sample = json.loads(result.stdout)["samples"][0]
    assert set(sample) >= {"sample", "target_mm", "tip_mm", "tip_error_mm", "displacements_mm",
                           "tensions", "slack", "reachable", "binding"}
    assert sample["reachable"] and sample["binding"] is None and sample["tip_error_mm"] < 0.01
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    again = run("estimate", robot, *sum((["--tendon", f"{k}={v}"] for k, v in
                                          sample["displacements_mm"].items()), []), "--json")
    estimated = json.loads(again.stdout)["samples"][0]
    assert np.linalg.norm(np.array(estimated["tip_mm"]) - target) < 0.01
    # the same shape, the same tendon tensions in newtons (the description's stiffness)
    assert sample["tension_n"]["h1"] > 0 and sample["tension_n"].keys() == {"p0", "h1", "h2"}
    for name, newtons in estimated["tension_n"].items():
        assert sample["tension_n"][name] == pytest.approx(newtons, rel=1e-3, abs=1e-4)


def test_an_unreachable_single_target_is_exit_2_with_the_closest_tip():
    result = run("inverse", DESIGNS / "ujtdcr-170.yaml", "--tip", "0,0,200")
    assert result.exit_code == 2
    assert "out of reach (workspace); the closest reachable tip is (" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_path_file_becomes_an_actuation_file_estimate_and_actuate_read(tmp_path):
    robot = DESIGNS / "ujtdcr-170.yaml"
    targets = _single_segment_path(24)
    path = _targets_file(tmp_path / "targets.csv", targets)
    out = tmp_path / "displacements.csv"
    result = run("inverse", robot, "--input", path, "--out", out)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out)
    assert list(frame.columns) == ["sample", "time", "p0", "h1", "h2"]
    shapes = tmp_path / "shapes.csv"
    assert run("estimate", robot, "--input", out, "--out", shapes).exit_code == 0
    back = pd.read_csv(shapes)
    tips = back.groupby("sample").tail(1)[["x", "y", "z"]].to_numpy()
    assert np.linalg.norm(tips - targets, axis=1).max() < 0.01
    dry = run("actuate", robot, out, "--dry-run")
    assert dry.exit_code == 0, dry.output


def test_actuate_follows_a_tip_path_in_a_dry_run(tmp_path):
    robot = DESIGNS / "ujtdcr-170.yaml"
    path = _targets_file(tmp_path / "path.csv", _single_segment_path(24))
    result = run("actuate", robot, "--tip-path", path, "--dry-run", "--json")
    assert result.exit_code == 0, result.output
    plan = json.loads(result.stdout)
    assert plan["model"]["max_tip_error_mm"] < 0.01 and plan["checks_passed"]
    text = run("actuate", robot, "--tip-path", path, "--dry-run")
    assert "tip path: largest model tip error" in text.stdout
    far = tmp_path / "far.csv"
    pd.DataFrame({"sample": [0, 1], "time": [0.0, 1.0], "x": [0.0, 0.0], "y": [0.0, 0.0],
                  "z": [170.0, 400.0]}).to_csv(far, index=False)  # straight, then far off
    refused = run("actuate", robot, "--tip-path", far, "--dry-run")
    assert refused.exit_code == 2 and "out of reach" in refused.stderr
    assert "samples 1 (" in refused.stderr


def test_workspace_command(tmp_path):
    result = run("workspace", DESIGNS / "ujtdcr-170.yaml", "--samples", 800, "--json",
                 "--out", tmp_path / "tips.csv", "--plot", tmp_path / "ws.png")
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert set(info) >= {"samples", "reach_mm", "lateral_reach_mm", "volume_mm3",
                         "on_stop_fraction"}
    robot = ujtool.load(DESIGNS / "ujtdcr-170.yaml")
    assert info["reach_mm"] <= robot.length_mm + 1e-6
    # the robot bent uniformly in a plane, every joint to its limit and below: the sample
    # reaches about as far sideways, and never beyond the robot's length
    chain = robot.to_model()
    uniform = max(abs(chain.tip(np.tile([0.0, b], robot.n_joints))[0])
                  for b in np.radians(np.linspace(0, 25, 101)))
    assert 0.9 * uniform < info["lateral_reach_mm"] <= robot.length_mm
    tips = pd.read_csv(tmp_path / "tips.csv")
    assert len(tips) == info["samples"] and {"x", "y", "z", "p0", "h1", "h2"} <= set(tips)
    assert (tmp_path / "ws.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args,words", [
    (["--tip", "1,2"], "--tip: expected three numbers X,Y,Z"),
    (["--tip", "a,b,c"], "--tip: expected three numbers X,Y,Z"),
    (["--tip", "0,0,150", "--from", "zz=1"], "--from"),
    (["--tip", "0,0,150", "--from", "p0"], "--from: expected NAME=MM"),
    (["--tip", "0,0,150", "--tolerance", "0"], "--tolerance: must be a positive"),
    ([], "give --tip X,Y,Z or --input targets.csv"),
])
def test_bad_input_is_one_line_exit_2(args, words):
    result = run("inverse", DESIGNS / "ujtdcr-170.yaml", *args)
    assert result.exit_code == 2, result.output
    assert words in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_a_targets_file_missing_a_column_is_named(tmp_path):
    path = tmp_path / "t.csv"
    pd.DataFrame({"sample": [0], "time": [0.0], "x": [0.0], "y": [0.0]}).to_csv(path,
                                                                            index=False)
    result = run("inverse", DESIGNS / "ujtdcr-170.yaml", "--input", path, "--json")
    assert result.exit_code == 2 and "missing column 'z'" in result.stderr


def test_api_refuses_a_target_that_is_not_three_numbers():
    with pytest.raises(ArgumentError, match="tip"):
        ujtool.inverse(ujtool.load(DESIGNS / "ujtdcr-170.yaml"), [1.0, 2.0])
