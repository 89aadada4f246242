"""The forward estimate's physical units: tensions in newtons."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import ujtool
from ujtool.shapes.forward import Estimator

ROBOT = Path(__file__).resolve().parents[2] / "designs" / "ujtdcr-170.yaml"


def test_tensions_in_newtons_are_the_scale_times_the_physical_stiffness():
    """tension_n = tension scale (T/k, rad/mm) x the description's joint stiffness."""
    robot = ujtool.load(ROBOT)
    measured = robot.with_updates({"physics.joint_stiffness": 250.0})
    shape = Estimator(measured).estimate({"p0": 3.0})
    assert shape.tension_n["p0"] == pytest.approx(250.0 * shape.equilibrium.tension_scale[0])
    assert shape.tension_n["h1"] == 0.0
    assert shape.to_json()["tension_n"]["p0"] == pytest.approx(shape.tension_n["p0"], abs=1e-6)
    # without the key: a 1 mm NiTi backbone's E I over the mean link length
    k = 75e3 * math.pi * 1.0 ** 4 / 64 / robot.link_lengths.mean()
    assert Estimator(robot).estimate({"p0": 3.0}).tension_n["p0"] == pytest.approx(
        k * shape.equilibrium.tension_scale[0])
    assert Estimator(robot.to_model()).estimate({"p0": 3.0}).tension_n is None
