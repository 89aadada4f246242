"""The grip test (`locomote --pull-out`): a robot dragged out of the tube while every contact
slides carries friction times the normal force along the axis, so the force is
proportional to the wall friction and to the wall's normal force; and the fit finds the
friction that a measured force implies."""

from __future__ import annotations

from functools import cache

import pytest

from ujtool.dynamics.pullout import fit_wall_friction, pull_out
from ujtool.dynamics.tube import Tube
from ujtool.errors import ArgumentError

from .test_locomote import _PHYS


@cache
def _pull(friction: float):
    return pull_out(_PHYS(), Tube(21.0, wall_friction=friction), 30.0)


@pytest.mark.slow
def test_the_force_is_friction_times_the_normal_force():
    for mu in (0.4, 0.8):
        t = _pull(mu)
        assert t.slid and t.force_n == pytest.approx(mu * t.normal_force_n, rel=0.10)
        assert t.peak_n >= t.force_n and t.to_json()["pull_out_force_n"] > 0


@pytest.mark.slow
def test_the_force_is_proportional_to_the_friction():
    assert _pull(0.4).force_n / _pull(0.8).force_n == pytest.approx(0.5, rel=0.10)


@pytest.mark.slow
def test_the_fit_recovers_the_friction_a_force_implies():
    measured = _pull(0.4).force_n
    fit = fit_wall_friction(_PHYS(), Tube(21.0), 30.0, measured)
    assert fit.wall_friction == pytest.approx(0.4, rel=0.05)
    assert abs(fit.run.force_n - measured) <= 0.02 * measured
    assert len(fit.tried) <= 4


def test_a_force_that_is_not_one_is_refused():
    with pytest.raises(ArgumentError, match="pull_out_measured"):
        fit_wall_friction(_PHYS(), Tube(21.0), 30.0, -1.0)
