"""`design for-tube`'s search (ujtool.study.climb): the optimizer against a stand-in with a
known optimum, the rule that chooses, the constraints, the resume, and the search space the
user narrows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ujtool.errors import InputError, OutputError
from ujtool.io.description import load
from ujtool.study.climb_search import BATCH, Done, Search, chosen, counts, front
from ujtool.study.climb_space import SPOOL, Space, Variable, default_space, narrowed
from ujtool.study.climb_trial import CHECKS, ClimbTrial, TrialResult

from ..conftest import DESIGNS

OPTIMUM = {"a": 0.7, "b": 0.25, "c": 0.6}


def standin(values) -> TrialResult:
    """A cheap objective of known optimum: speed 10 mm/s at OPTIMUM, falling off as a
    Gaussian; torque fraction 0.2 + 0.4 b; feasible where a + b <= 1.2 (the grip check)."""
    r = TrialResult()
    d2 = sum((values[k] - OPTIMUM[k]) ** 2 for k in OPTIMUM)
    r.measures.update(speed_mm_s=10.0 * math.exp(-d2 / 0.1),
                      torque_fraction=0.2 + 0.4 * values["b"])
    for check in CHECKS:
        r.check(check, values["a"] + values["b"] - 1.2 if check == "grip" else -1.0,
                "a + b beyond 1.2")
    return r


SPACE = Space(tuple(Variable(k, 0.0, 1.0) for k in OPTIMUM), {}, None)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_search_finds_the_stand_ins_optimum_within_40_trials(tmp_path, seed):
    done = Search(SPACE, standin, tmp_path, trials=40, seed=seed, request={}).run()
    best = chosen(done)
    assert len(done) == 40 and best is not None
    assert best.result.speed_mm_s >= 8.5  # within 15 % of the optimum's 10 mm/s
    # negative control: random values, the same budget, fall short on average
    rng = np.random.default_rng(seed)
    random_best = max(standin(dict(zip(OPTIMUM, rng.random(3), strict=True))).speed_mm_s
                      for _ in range(40))
    assert best.result.speed_mm_s > random_best


def test_the_chosen_design_keeps_its_torque_margin_and_passes_every_check(tmp_path):
    done = Search(SPACE, standin, tmp_path, trials=24, seed=5, request={}).run()
    best = chosen(done)
    assert best is not None and best.result.feasible
    assert best.result.torque_fraction <= 0.7
    assert all(v <= 0 for v in best.result.violations.values())
    faster = [d for d in done if d.result.speed_mm_s > best.result.speed_mm_s]
    assert all(not d.result.feasible or d.result.torque_fraction > 0.7 for d in faster)


def _done(number: int, speed: float, torque: float, feasible: bool = True) -> Done:
    r = TrialResult({"speed_mm_s": speed, "torque_fraction": torque})
    for check in CHECKS:
        r.check(check, -1.0 if feasible or check != "advances" else 1.0, "slides back")
    return Done(number, {}, r, base=False)


def test_the_rule_is_the_fastest_feasible_with_30_percent_torque_in_reserve():
    done = [_done(0, 5.0, 0.5), _done(1, 9.0, 0.8), _done(2, 7.5, 0.69),
            _done(3, 12.0, 0.1, feasible=False), _done(4, 7.0, 0.3), _done(5, 7.5, 0.6)]
    # 9 mm/s needs 80 % of the torque, 12 does not climb; of the two at 7.5, less torque
    assert chosen(done).number == 5
    assert [d.number for d in front(done)] == [4, 5, 1]  # 4 beats 0, 5 beats 2
    assert counts(done) == {"feasible": 5, "advances": 1}
    assert chosen([_done(0, 9.0, 0.9)]) is None


def test_a_stopped_search_resumes_asks_the_same_trials_and_runs_none_twice(tmp_path):
    whole = Search(SPACE, standin, tmp_path / "whole", trials=20, seed=3, request={}).run()
    calls = []

    def stopping(values):
        calls.append(values)
        if len(calls) == 2 * BATCH + 2:  # part way through the third batch
            raise KeyboardInterrupt
        return standin(values)

    with pytest.raises(KeyboardInterrupt):
        Search(SPACE, stopping, tmp_path / "part", trials=20, seed=3, request={}).run()
    again = []

    def counting(values):
        again.append(values)
        return standin(values)

    search = Search(SPACE, counting, tmp_path / "part", trials=20, seed=3, request={})
    resumed = search.run()
    assert search.resumed == 2 * BATCH + 1  # the trials finished before the stop
    assert len(again) == 20 - search.resumed  # each of the others once
    assert [d.values for d in resumed] == [d.values for d in whole]
    assert chosen(resumed).number == chosen(whole).number


def test_a_journal_of_another_request_is_refused(tmp_path):
    Search(SPACE, standin, tmp_path, trials=2, seed=1, request={"slope": 30}).run()
    with pytest.raises(OutputError, match="another request"):
        Search(SPACE, standin, tmp_path, trials=2, seed=1, request={"slope": 60}).run()
    with pytest.raises(OutputError, match="another request"):
        Search(SPACE, standin, tmp_path, trials=2, seed=2, request={"slope": 30}).run()


def test_the_base_trials_hold_the_base_designs_values(tmp_path):
    space = Space((Variable("links.count", 10, 30, integer=True), Variable("a", 0.0, 1.0),
                   Variable("b", 0.0, 1.0), Variable("c", 0.0, 1.0)), {}, None)
    done = Search(space, standin, tmp_path, trials=8, seed=0, request={},
                  base_values={"links.count": 20}, base_trials=3).run()
    assert [d.base for d in done] == [True] * 3 + [False] * 5
    assert all(d.values["links.count"] == 20 for d in done[:3])
    assert len({d.values["a"] for d in done[:3]}) == 3  # the rest is searched


# -- the space ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def helix_robot():
    return load(DESIGNS / "locomotion-helix.yaml")


def test_the_default_space_is_the_base_within_its_documented_bounds(helix_robot):
    space = default_space(helix_robot)
    bounds = {v.key: (v.low, v.high) for v in space.variables}
    assert bounds == {"links.count": (10, 30), "links.length": (4.0, 12.0),
                      "pitch_in_window": (0.0, 1.0), SPOOL: (4.25, 17.0),
                      "amplitude_factor": (1.0, 1.6), "frequency": (0.1, 1.0)}
    assert space.length_mm == (80.0, 240.0)  # the robot's 160 mm, +-50 %


def test_vary_and_fix_narrow_the_space(helix_robot):
    space = narrowed(helix_robot, default_space(helix_robot),
                     ["links.count=16..24", "helix_pitch=70..80"], ["frequency=0.33"])
    keys = {v.key: v for v in space.variables}
    assert (keys["links.count"].low, keys["links.count"].high, keys["links.count"].integer) \
        == (16, 24, True)
    assert "pitch_in_window" not in keys and keys["helix_pitch"].high == 80
    assert "frequency" not in keys and space.fixed == {"frequency": 0.33}
    assert space.length_mm is None  # the user's link bounds rule
    assert space.values({k: 1 for k in keys})["frequency"] == 0.33


@pytest.mark.parametrize("vary, fix, message", [
    (["links.count=30..10"], [], "LOW must be below HIGH"),
    (["links.count=0..10"], [], "links.count: must be greater than or equal to 1"),
    (["links.count=10.5..20"], [], "whole number"),
    (["links.bogus=1..2"], [], "unknown key"),
    (["tendons.*.twist=10..20"], [], "set by the routing"),
    (["frequency=0..2"], [], "frequency must be within 0.01..5"),
    (["links.count"], [], "expected KEY=LOW..HIGH"),
    ([], ["helix_pitch=90"], "between 0 and 90"),
    ([], ["links.count"], "expected KEY=VALUE"),
])
def test_bad_bounds_are_refused_in_one_line(helix_robot, vary, fix, message):
    with pytest.raises(InputError, match=message) as caught:
        narrowed(helix_robot, default_space(helix_robot), vary, fix)
    assert "\n" not in str(caught.value)


def test_a_bound_that_clashes_with_another_key_is_left_to_the_trials(helix_robot):
    # links of 4 mm are shorter than 2 x half_gap: that trial is not buildable, the
    # bound itself is valid (the search may move half_gap too)
    space = narrowed(helix_robot, default_space(helix_robot), ["links.length=4..9"], [])
    result = ClimbTrial(helix_robot, None, None)({"links.length": 4.0, "links.count": 20})
    assert result.reason == "buildable" and "half_gap" in result.detail
    assert {v.key: v.low for v in space.variables}["links.length"] == 4.0
