"""Shape estimates: closed forms, symmetries, friction, slack, limits, both solvers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

import ujtool
from ujtool.model import solve
from ujtool.model.kinematics import rot_z
from ujtool.model.solve import solve_fast


def _robot(**tendon: object) -> ujtool.Robot:
    base = {"name": "one", "routing": "helical", "radius": 6.0, "azimuth": 0.0, "twist": 0.0}
    base.update(tendon)
    return ujtool.parse_description({
        "name": "t", "tube": {"outer_diameter": 15.0, "inner_diameter": 9.0},
        "joint": {"bend_limit": 25.0, "half_gap": 1.5},
        "links": {"count": 10, "length": 17.0}, "tendons": [base]})


def _rotated(robot: ujtool.Robot, degrees: float) -> ujtool.Robot:
    return robot.model_copy(update={"tendons": [
        t.model_copy(update={"azimuth": t.azimuth + degrees}) for t in robot.tendons]})


# -- closed forms --------------------------------------------------------------------------

@pytest.mark.parametrize("d", [0.5, 3.0, 8.0])
def test_parallel_frictionless_tendon_gives_the_constant_curvature_arc(d):
    """Equal joint angles; each crossing segment shortens by d/n; the chain is the
    equal-angle polygon of the arc."""
    n, link, r, hg = 10, 17.0, 6.0, 1.5
    shape = ujtool.estimate(_robot(), {"one": d})
    q = shape.joint_angles_deg.reshape(-1, 2)
    np.testing.assert_allclose(q[:, 0], 0.0, atol=1e-9)

    def crossing(beta: float) -> float:  # |Ry(beta) (r, 0, hg) - (r, 0, -hg)|
        x = r * math.cos(beta) + hg * math.sin(beta) - r
        z = -r * math.sin(beta) + hg * math.cos(beta) + hg
        return math.hypot(x, z)

    beta = brentq(lambda b: crossing(b) - (2 * hg - d / n), 0.0, 0.5)
    np.testing.assert_allclose(np.radians(q[:, 1]), beta, atol=1e-9)
    tip = sum(link * np.array([math.sin((k + 1) * beta), 0.0, math.cos((k + 1) * beta)])
              for k in range(n))
    np.testing.assert_allclose(shape.tip_mm, tip, atol=1e-6)
    assert shape.tensions == {"one": 1.0}


def test_zero_displacement_leaves_the_robot_straight(prototype):
    shape = ujtool.estimate(prototype, {"p0": 0.0, "h1": 0.0, "h2": 0.0})
    np.testing.assert_allclose(shape.joint_angles_deg, 0.0, atol=1e-12)
    np.testing.assert_allclose(shape.tip_mm, [0, 0, prototype.length_mm], atol=1e-9)


def test_mirror_symmetry_azimuth_0_vs_180():
    a = ujtool.estimate(_robot(azimuth=0.0), {"one": 4.0})
    b = ujtool.estimate(_robot(azimuth=180.0), {"one": 4.0})
    np.testing.assert_allclose(b.tip_mm, a.tip_mm * [-1, -1, 1], atol=1e-9)
    np.testing.assert_allclose(b.joint_angles_deg, -a.joint_angles_deg, atol=1e-9)


@pytest.mark.parametrize("tendons", [{"p0": 5.0}, {"h1": 3.0, "h2": 2.0}, {"h1": 4.0}])
def test_rotating_the_routing_by_180_deg_rotates_the_shape(prototype, tendons):
    a = ujtool.estimate(prototype, tendons)
    b = ujtool.estimate(_rotated(prototype, 180.0), tendons)
    np.testing.assert_allclose(b.tip_mm, rot_z(math.pi) @ a.tip_mm, atol=1e-8)


@pytest.mark.parametrize("degrees", [30.0, 45.0, 90.0, 137.0])
def test_rotating_the_routing_rotates_the_shape(prototype, degrees):
    """Exact for 180 deg; for other angles a universal joint (Rx then Ry) is not rotation
    invariant at second order in the angles, so agreement is to ~1% of the deflection."""
    for tendons in ({"p0": 5.0}, {"h1": 3.0, "h2": 2.0}):
        a = ujtool.estimate(prototype, tendons)
        b = ujtool.estimate(_rotated(prototype, degrees), tendons)
        gap = np.linalg.norm(b.tip_mm - rot_z(math.radians(degrees)) @ a.tip_mm)
        assert gap < 0.01 * np.linalg.norm(a.tip_mm[:2])


# -- helical routing, friction, direction ----------------------------------------------------

def test_helical_tendon_bends_out_of_plane(prototype):
    shape = ujtool.estimate(prototype, {"h1": 4.0})
    pts = shape.backbone_mm
    # Best-fit plane through the backbone: a planar curve has a zero smallest singular value.
    sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    assert sv[-1] > 1.0
    parallel = ujtool.estimate(prototype, {"p0": 4.0}).backbone_mm
    assert np.linalg.svd(parallel - parallel.mean(axis=0), compute_uv=False)[-1] < 1e-9


def test_friction_reduces_distal_bending_and_more_so_with_mu():
    robot = _robot()
    profiles = []
    for mu in (0.0, 0.1, 0.3):
        chain = robot.to_model().replace(friction=mu)
        eq = solve(chain, [5.0], [1.0])
        profiles.append(eq.joint_angles_deg[1::2])
    for beta in profiles[1:]:
        assert np.all(np.diff(beta) < 0)  # tension, and so bending, falls toward the tip
    np.testing.assert_allclose(np.diff(profiles[0]), 0.0, atol=1e-9)
    ratios = [beta[-1] / beta[0] for beta in profiles]
    assert ratios[0] > ratios[1] > ratios[2]


def test_pulling_and_releasing_give_different_shapes_with_friction(prototype):
    chain = prototype.to_model().replace(friction=0.2)
    pulled = solve(chain, [-np.inf, 4.0, -np.inf], [1, 1, 1])
    released = solve(chain, [-np.inf, 4.0, -np.inf], [1, -1, 1])
    assert np.linalg.norm(pulled.tip - released.tip) > 1.0
    # Released: tension grows toward the tip, so distal joints bend more than proximal ones.
    bend = np.hypot(*released.joint_angles_deg.reshape(-1, 2).T)
    assert bend[-2] > bend[1]
    frictionless = prototype.to_model()
    a = solve(frictionless, [-np.inf, 4.0, -np.inf], [1, 1, 1])
    b = solve(frictionless, [-np.inf, 4.0, -np.inf], [1, -1, 1])
    np.testing.assert_allclose(a.tip, b.tip, atol=1e-9)


# -- several tendons, slack, limits ----------------------------------------------------------

def _antagonistic() -> ujtool.Robot:
    return ujtool.parse_description({
        "name": "pair", "tube": {"outer_diameter": 15.0, "inner_diameter": 9.0},
        "joint": {"bend_limit": 25.0, "half_gap": 1.5}, "links": {"count": 8, "length": 15.0},
        "tendons": [{"name": "east", "routing": "helical", "radius": 6.0, "azimuth": 0.0},
                    {"name": "west", "routing": "helical", "radius": 6.0, "azimuth": 180.0}]})


@pytest.mark.parametrize("solver", ["fast", "paper"])
@pytest.mark.parametrize("paid_out", [-4.0, -5.0, -8.0])
def test_antagonist_paid_out_goes_slack(solver, paid_out):
    """Pull east, let west out by more than the bend needs: west goes slack (tension 0),
    the problem stays feasible, and the shape does not depend on how much was let out."""
    shape = ujtool.estimate(_antagonistic(), {"east": 4.0, "west": paid_out}, solver=solver)
    assert shape.feasible and shape.equilibrium.converged
    assert shape.slack == ["west"] and shape.tensions["west"] == 0.0
    alone = ujtool.estimate(_antagonistic(), {"east": 4.0}, solver=solver)
    np.testing.assert_allclose(shape.tip_mm, alone.tip_mm, atol=1e-5)
    # Slack: the path is shorter than the free length (the tendon would otherwise push).
    assert shape.reached_mm["west"] >= paid_out - 1e-9


def test_antagonist_paid_out_too_little_is_taut():
    shape = ujtool.estimate(_antagonistic(), {"east": 4.0, "west": -3.8})
    # The outer tendon lengthens by ~3.96 mm at that bend, so 3.8 mm is not enough: it holds
    # the robot back (the pull cannot be completed) and is reported, not hidden.
    assert not shape.feasible
    assert shape.reached_mm["east"] < 4.0 - 0.05
    # The closest feasible shape is where west reaches its full free length.
    assert abs(shape.reached_mm["west"] - (-3.8)) < 1e-3


def test_pull_against_a_held_antagonist_is_flagged_and_stays_within_limits():
    shape = ujtool.estimate(_antagonistic(), {"east": 4.0, "west": 0.0})
    assert not shape.feasible
    assert np.all(np.abs(shape.joint_angles_deg) <= 25.0 + 1e-9)


@pytest.mark.parametrize("pull", [10.0, 25.0, 60.0])
def test_joint_limits_are_never_exceeded(prototype, pull):
    shape = ujtool.estimate(prototype, {"p0": pull, "h1": pull / 3})
    assert np.all(np.abs(shape.joint_angles_deg) <= prototype.joint.bend_limit + 1e-9)


def test_unreachable_pull_gives_the_closest_feasible_shape_flagged(prototype):
    shape = ujtool.estimate(prototype, {"p0": 60.0})
    assert not shape.feasible
    assert shape.equilibrium.at_limit[1::2].all()  # every beta on its stop
    assert 20.0 < shape.reached_mm["p0"] < 60.0


def test_stiffer_tendon_stretch_takes_up_less_displacement(prototype):
    stretchy = prototype.to_model().replace(stretch=200.0)
    rigid = prototype.to_model()
    a = solve(rigid, [4.0, -np.inf, -np.inf])
    b = solve(stretchy, [4.0, -np.inf, -np.inf])
    assert b.reached[0] < a.reached[0] - 0.1
    np.testing.assert_allclose(b.reached[0], 4.0 - 200.0 * b.tension_scale[0], atol=1e-9)


# -- conformance and agreement of the two solvers ---------------------------------------------

@pytest.mark.parametrize("solver", ["fast", "paper"])
def test_conformance_cases(conformance, solver):
    robot = ujtool.parse_description(yaml.safe_load(conformance["description"]))
    names = robot.tendon_names
    for case in conformance["cases"]:
        chain = robot.to_model().replace(friction=case["friction"])
        eq = solve(chain, [case["displacement_mm"][k] for k in names],
                   [case["gamma"][k] for k in names], solver=solver)
        np.testing.assert_allclose(eq.joint_angles_deg, case["joint_angles_deg"], atol=0.01,
                                   err_msg=case["note"])
        assert np.linalg.norm(eq.tip - case["tip_mm"]) < 0.01, case["note"]
        assert sorted(n for n, s in zip(names, eq.slack, strict=True) if s) == \
            sorted(case["slack"]), case["note"]
        rel = dict(zip(names, eq.relative_tension, strict=True))
        for k, v in case["relative_tension"].items():
            assert abs(rel[k] - v) < 1e-3, case["note"]


def test_the_paper_solver_leaves_a_robot_pulled_by_nanometres_straight():
    """Pulls of 1e-9 mm on all nine tendons of the three-segment robot: the normalized
    formulation has no direction there (it searched for over 30 s); the answer is the
    straight robot with every tendon slack, in no SLSQP iteration, as the fast solver
    finds it."""
    chain = ujtool.load("designs/tdcr-3seg.yaml").to_model()
    tiny = np.full(chain.n_tendons, 1e-9)
    paper, fast = solve(chain, tiny, solver="paper"), solve(chain, tiny)
    assert paper.feasible and paper.iterations == 0
    np.testing.assert_allclose(paper.joint_angles, 0.0, atol=1e-12)
    assert np.linalg.norm(paper.tip - fast.tip) < 1e-6
    assert paper.slack.all()


@pytest.mark.parametrize("design,commands", [
    ("ujtdcr-170", [{"p0": 3.0}, {"h1": 3.0, "h2": 3.0}, {"h1": 4.0, "p0": 1.0}]),
    ("locomotion-helix", [{"t0": 3.0}, {"t0": 2.0, "t1": 1.0}]),
])
def test_paper_and_fast_agree_on_bundled_designs(design, commands):
    robot = ujtool.load(f"designs/{design}.yaml")
    for cmd in commands:
        fast = ujtool.estimate(robot, cmd, solver="fast")
        paper = ujtool.estimate(robot, cmd, solver="paper")
        assert fast.feasible and paper.feasible
        assert np.linalg.norm(fast.tip_mm - paper.tip_mm) < 0.01, cmd


def test_a_tendon_let_go_after_a_pull_is_slack_with_no_tension(prototype):
    """Pulled, released back to zero along a warm-started sequence: every tendon is slack
    and carries exactly nothing. The Newton solve stops within its tolerance, where a
    released tendon had been left "taut" at 1e-13 (and, one machine to another, slack
    at 0), and what follows from the slack flags (a dead band's sensitivity) with it."""
    chain = prototype.to_model()
    up = np.linspace(0.0, 3.0, 12)
    pull = np.column_stack([up, 0.5 * up, 0.0 * up])
    table = np.vstack([pull, pull[::-1], np.zeros((3, 3))])
    eq, released = None, 0
    for d in table:
        eq = solve_fast(chain, d, previous=eq)
        if not np.any(d > 0):
            assert eq.slack.all() and np.all(eq.tension_scale == 0.0)
            released += 1
    assert released == 5


def test_warm_start_along_a_trajectory_matches_cold_estimates(prototype):
    est = ujtool.Estimator(prototype)
    table = np.column_stack([np.zeros(30), np.linspace(0, 4, 30), np.linspace(0, 3, 30)])
    warm = list(est.estimate_sequence(table))
    for k in (5, 17, 29):
        cold = solve(prototype.to_model(), table[k])
        np.testing.assert_allclose(warm[k].tip_mm, cold.tip, atol=1e-8)


def test_motion_direction_holds_the_last_change():
    table = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 1], [1, 2]], float)
    np.testing.assert_array_equal(ujtool.motion_direction(table)[:, 0],
                                  [1, 1, 1, 1, -1, -1, -1])
    np.testing.assert_array_equal(ujtool.motion_direction(table)[:, 1],
                                  [1, 1, 1, 1, 1, 1, 1])


@pytest.mark.parametrize("m", [1, 2, 3, 6, 9])
def test_initial_guess_nnls_matches_scipys(m):
    """The hand-written non-negative least squares of the initial guess (kept out of
    scipy.optimize for start-up time) reaches scipy's residual, never a negative entry,
    and satisfies the KKT conditions, on Gram-like and general systems."""
    from scipy.optimize import nnls as reference

    from ujtool.model.solve import nnls

    rng = np.random.default_rng(m)
    for k in range(200):
        g = rng.normal(size=(m, m))
        a = g @ g.T if k % 2 else g
        b = rng.normal(size=m) * rng.uniform(0.1, 10)
        x = nnls(a, b)
        x_ref = reference(a, b)[0]
        assert np.all(x >= 0)
        assert np.linalg.norm(a @ x - b) <= np.linalg.norm(a @ x_ref - b) + 1e-9
        grad = a.T @ (a @ x - b)  # KKT: zero where x > 0, >= 0 where x = 0
        scale = 1e-7 * max(1.0, np.abs(a).max() ** 2 * max(np.abs(b).max(), 1.0))
        assert np.all(np.abs(grad[x > 0]) <= scale)
        assert np.all(grad[x == 0] >= -scale)


@pytest.mark.parametrize("name", ["tdcr-3seg", "multisegment-30"])
def test_reachable_multi_segment_displacements_are_estimated_cold(name):
    """Displacements that an equilibrium meets (made from random tensions on the three
    segments' nine tendons) are estimated from a cold start as that, feasible and meeting
    every command: the fast solver's Newton iteration alone called about half of them
    infeasible; its second search, in tension space, finds them."""
    from ujtool.shapes.workspace import reachable_displacements

    robot = ujtool.load(f"designs/{name}.yaml")
    chain = robot.to_model()
    feasible = cases = 0
    for d in reachable_displacements(robot, 40, seed=3):
        cases += 1
        eq = solve(chain, d)
        if eq.feasible:
            feasible += 1
            taken = chain.displacement(eq.joint_angles) + chain.tendon_stretch * eq.tension_scale
            taut = eq.tension_scale > 0
            assert np.abs(taken - d)[taut].max(initial=0.0) < 1e-6
            assert np.all(taken[~taut] <= d[~taut] + 1e-6)
    assert feasible >= 0.85 * cases  # measured 38 and 36 of 40
