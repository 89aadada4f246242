"""The multi-segment and tracked-marker terms of the estimation model: pretension,
per-segment stiffness and stretch, the tip marker. Checked against the equilibrium's own
closed forms, the plain model with shifted commands, and finite differences of the
calibration residuals (the analytic columns)."""

from __future__ import annotations

import numpy as np
import pytest

import ujtool
from ujtool.errors import DescriptionError
from ujtool.model import solve, solve_fast
from ujtool.model.effects import Context, library, segment_index

ROBOT = "designs/tdcr-3seg.yaml"
PRE = {"seg1": 0.6, "seg2": 0.4, "seg3": 0.3}


@pytest.fixture(scope="module")
def three() -> ujtool.Robot:
    return ujtool.load(ROBOT).with_updates({"model.stretch": 5.0})


def test_segments_follow_the_tendons_end_links(three):
    assert [e for e, _ in three.segments] == [10, 20, 30]
    assert [t for _, t in three.segments] == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    tendon, link = segment_index(three.to_model().end_links, three.n_joints)
    assert tendon.tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert (link == np.repeat([0, 1, 2], 10)).all() and (link == three.link_segment).all()
    assert (three.tendon_segment == tendon).all()
    one = ujtool.load("designs/ujtdcr-170.yaml")
    assert len(one.segments) == 1 and (one.link_segment == 0).all()


def test_pretension_holds_every_tendon_taut_at_zero_with_preload_over_compliance(three):
    robot = three.with_updates({"model.effects": {"pretension": PRE}})
    chain, effects = robot.model_and_commands()
    eq = solve_fast(chain, effects.single(np.zeros(9), np.ones(9)))
    assert eq.converged and np.abs(eq.joint_angles).max() < 1e-9     # straight
    expected = np.repeat([PRE["seg1"], PRE["seg2"], PRE["seg3"]], 3) / 5.0  # p / c
    np.testing.assert_allclose(eq.tension_scale, expected, rtol=1e-9)


def test_pretension_is_the_negative_side_of_the_dead_band(three):
    """A preload p shifts every command of its segment by +p, exactly as a dead band of -p
    would: the estimate equals the plain model's at the shifted command."""
    robot = three.with_updates({"model.effects": {"pretension": PRE}})
    cmd = np.array([4.0, -2.0, -2.0, 0.0, 0.0, 0.0, 1.0, -0.5, -0.5])
    shifted = cmd + np.repeat([0.6, 0.4, 0.3], 3)
    got = ujtool.estimate(robot, dict(zip(robot.tendon_names, cmd, strict=True)))
    plain = solve(three.to_model(), shifted)
    np.testing.assert_allclose(got.tip_mm, plain.tip, atol=1e-8)


def test_a_pay_out_within_the_preload_leaves_the_tendon_taut(three):
    robot = three.with_updates({"model.effects": {"pretension": PRE}})
    chain, effects = robot.model_and_commands()
    for pay, taut in ((-0.3, True), (-2.0, False)):  # seg1 preload offset 0.6 mm
        cmd = np.zeros(9)
        cmd[0] = pay
        eq = solve_fast(chain, effects.single(cmd, np.ones(9)))
        assert eq.converged and (eq.tension_scale[0] > 1e-9) == taut, (pay, eq.tension_scale)


def test_segment_stiffness_scales_each_segments_joints(three):
    """Joint angle = torque / stiffness joint by joint: the segments' ratios are the
    effect's (1 + e_s)."""
    robot = three.with_updates({"model.effects": {"segment_stiffness": {"seg2": 1.0,
                                                                        "seg3": -0.5}}})
    chain = robot.to_model()
    np.testing.assert_allclose(chain.joint_stiffness, np.repeat([1.0, 2.0, 0.5], 10))
    eq = solve_fast(chain, np.array([0, 0, 0, 0, 0, 0, 3.0, 0, 0]))
    torque = eq.tension_scale @ chain.state(eq.joint_angles, eq.gamma).torque
    np.testing.assert_allclose(eq.joint_angles * np.repeat(chain.joint_stiffness, 2), torque,
                               atol=1e-10)
    assert np.abs(eq.joint_angles[40:]).max() > 0.02  # the pulled, softest segment bends


def test_segment_stretch_adds_compliance_to_its_tendons(three):
    robot = three.with_updates({"model.effects": {"segment_stretch": {"seg2": 3.0,
                                                                      "seg3": 6.0}}})
    chain = robot.to_model()
    np.testing.assert_allclose(chain.tendon_stretch, np.repeat([5.0, 8.0, 11.0], 3))
    cmd = np.array([0, 0, 0, 2.0, 0, 0, 0, 0, 2.0])
    eq = solve_fast(chain, cmd)
    taut = eq.tension_scale > 0
    # what reaches each taut tendon is its command less its own stretch
    np.testing.assert_allclose(eq.reached[taut], (cmd - chain.tendon_stretch
                                                  * eq.tension_scale)[taut], atol=1e-9)


def test_per_segment_effects_need_segments_and_name_their_keys(three, tmp_path):
    one = ujtool.load("designs/ujtdcr-170.yaml")
    with pytest.raises(DescriptionError, match="several segments"):
        one.with_updates({"model.effects": {"segment_stiffness": {"seg2": 0.1}}})
    with pytest.raises(DescriptionError, match=r"seg4.*valid: seg1, seg2, seg3"):
        three.with_updates({"model.effects": {"pretension": {"seg4": 0.1}}})
    with pytest.raises(DescriptionError, match="pretension.seg1"):
        three.with_updates({"model.effects": {"pretension": {"seg1": -1.0}}})


def test_a_recorded_sequence_keeps_its_branch(tmp_path):
    """Large bends of a pretensioned three-segment robot, followed sample by sample
    (``estimate --input``): each shape equals the one reached by creeping to it in ten
    small steps from the shape before, so no sample jumps to another equilibrium."""
    from ujtool.actuate.trajectories import trajectory_preset
    from ujtool.shapes.forward import Estimator

    robot = ujtool.load(ROBOT).with_updates({"model.stretch": 30.0, "model.friction": 0.1,
                                             "model.effects": {"pretension": PRE}})
    table = trajectory_preset("segments", robot.tendon_names, 8.0, steps=3,
                              segments=[t for _, t in robot.segments])
    shapes = list(Estimator(robot).estimate_sequence(table))
    bends = [s.equilibrium.total_bend_deg for s in shapes]
    assert max(bends) > 90.0
    creep = Estimator(robot)
    fine = np.concatenate([table[:1]] + [np.linspace(a, b, 11)[1:]
                                         for a, b in zip(table[:-1], table[1:], strict=True)])
    crept = list(creep.estimate_sequence(fine))[::10]
    for k, (a, b) in enumerate(zip(shapes, crept, strict=True)):
        np.testing.assert_allclose(a.tip_mm, b.tip_mm, atol=1e-5, err_msg=f"sample {k}")


def test_trade_offs_name_the_pair_and_what_would_separate_them():
    """A candidate's parameter that the fit cannot tell from a registration one is named
    with that partner and the measurement that would separate them."""
    from ujtool.fit.diagnose import trade_offs
    from ujtool.model.effects import library

    spec = library(("a",), True)["link_length"]
    names = ("model.friction", "model.stretch", "sensor.position.x", "sensor.position.y",
             "sensor.position.z", "sensor.rotation.x", "sensor.rotation.y",
             "sensor.rotation.z", "sensor.arc_offset", "effects.link_length.e")
    corr = np.eye(10)
    corr[9, 4] = corr[4, 9] = -0.97       # e against the sensor's axial position
    corr[9, 1] = corr[1, 9] = 0.5         # weakly with stretch: not a trade-off
    pairs = trade_offs(corr, names, spec, 9)
    assert [(p["parameter"], p["with"]) for p in pairs] == [
        ("effects.link_length.e", "sensor.position.z")]
    assert "fibre_ends_at_tip" in pairs[0]["separate_by"]


# -- the registry: every table of effects derives from it ------------------------------------

SPEC_SECTION_5 = ("friction", "stretch", "sensor_pose", "gravity", "payload", "dead_band",
                  "backlash", "stiffness_gradient", "link_length")


def test_the_registry_holds_the_spec_names_and_sane_ranges():
    from ujtool.model.effects import REGISTRY, SPEC_EFFECTS

    assert SPEC_EFFECTS == SPEC_SECTION_5
    for name, e in REGISTRY.items():
        spec = e.fit_spec(Context(("a", "b"), np.array([0, 1]), np.array([0, 0, 1, 1]),
                                  None, True))
        lo, hi = np.array(spec.lower), np.array(spec.upper)
        assert spec.size == len(spec.typical) and np.all(lo < hi), name
        if not e.base:  # what a fit may find, a description may hold
            assert e.valid[0] <= lo.min() and hi.max() <= e.valid[1], name
            assert e.applies is not None, name
        for prefix, advice in e.separate_by:
            assert prefix.split(".")[0] in ("model", "sensor", "effects") and advice, name
        assert set(e.excludes) <= set(REGISTRY), name


def test_the_description_reads_its_effects_and_ranges_from_the_registry():
    from ujtool.io.description import STORED_EFFECTS, ModelParams
    from ujtool.model.effects import REGISTRY

    assert set(STORED_EFFECTS) == {n for n, e in REGISTRY.items() if not e.base}
    for base in ("friction", "stretch"):
        lo, hi = REGISTRY[base].valid
        ModelParams(**{base: hi})
        with pytest.raises(ValueError):
            ModelParams(**{base: hi * 1.01 + 1})
        with pytest.raises(ValueError):
            ModelParams(**{base: lo - 1})
    one = ujtool.load("designs/ujtdcr-170.yaml")
    for name in STORED_EFFECTS:
        e = REGISTRY[name]
        robot = ujtool.load(ROBOT) if e.min_segments > 1 or e.layout != "fixed" else one
        keys = e.stored_keys(robot.tendon_names, len(robot.segments))
        robot.with_updates({"model.effects": {name: {keys[0]: e.valid[1]}}})
        with pytest.raises(DescriptionError, match=f"model.effects.{name}.{keys[0]}"):
            robot.with_updates({"model.effects": {name: {keys[0]: e.valid[1] + 1.0}}})
    with pytest.raises(DescriptionError, match="base parameter.*set model.friction"):
        one.with_updates({"model.effects": {"friction": {"mu": 0.1}}})


def test_the_docs_table_of_effects_is_the_registry():
    """docs/description.md's table of model.effects lists every stored effect with its
    registry range."""
    from pathlib import Path

    from ujtool.io.description import STORED_EFFECTS
    from ujtool.model.effects import REGISTRY

    text = (Path(__file__).resolve().parents[2] / "docs" / "description.md").read_text()
    table = text[text.index("`model.effects` maps"):]
    rows = {line.split("|")[1].strip(" `"): line for line in table.splitlines()
            if line.startswith("| `") and line.count("|") == 4}
    assert set(rows) >= set(STORED_EFFECTS) and not set(rows) & {"friction", "stretch"}
    for name in STORED_EFFECTS:
        for value in REGISTRY[name].valid:
            text = f"{value:,.0f}" if value == int(value) else f"{value:g}"
            assert text in rows[name], (name, text, rows[name])


def test_calibration_and_diagnose_read_the_registry():
    from ujtool.fit.problem import BASE_GROUPS, NAMES
    from ujtool.model.effects import ANALYTIC, REGISTRY

    assert NAMES[:2] == ("model.friction", "model.stretch")
    assert [k for g in BASE_GROUPS for k in REGISTRY[g].keys] == list(NAMES)
    assert set(ANALYTIC) == {n for n, e in REGISTRY.items() if e.enters is not None}
    three = ujtool.load(ROBOT)
    lib = library(tuple(three.tendon_names), True, len(three.segments), True)
    assert set(lib) == {n for n, e in REGISTRY.items() if not e.base}
    assert lib["gravity"].params == ("w",) and lib["gravity"].lower == (0.0,)
    one = library(("a", "b"), False)
    assert "segment_stiffness" not in one and "tip_marker" not in one
    assert one["gravity"].params == ("wx", "wy", "wz")


def test_the_truth_simulator_can_hide_every_effect():
    """Every effect diagnose can name has a knob in the truth simulator (so the confusion
    matrix can hide it), and the simulator's equivalent parameters name registry effects."""
    from ujtool.model.effects import REGISTRY
    from ujtool.truth.simulator import EFFECTS, Truth, estimator_equivalent

    assert set(REGISTRY) <= set(EFFECTS)
    eq = estimator_equivalent(Truth())
    assert {k.split(".")[0] for k in eq} <= {"model", "sensor"}


def test_every_candidate_effect_is_in_the_confusion_matrix():
    from tests.support.diagnose import LIBRARY, SEGMENTED_LIBRARY
    from ujtool.model.effects import REGISTRY

    hidden = set(LIBRARY) | set(SEGMENTED_LIBRARY)
    assert {n for n, e in REGISTRY.items() if not e.base} <= hidden
