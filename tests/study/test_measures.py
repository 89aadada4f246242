"""The sweep's locomotion measure: the settings it accepts, and that it is `locomote`'s
result for the same design and pull."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import ujtool
from ujtool.dynamics.locomote import GaitRequest, Options, locomote
from ujtool.dynamics.robot import physical_robot
from ujtool.dynamics.tube import Tube
from ujtool.study.measures import COLUMNS, measure
from ujtool.study.spec import SweepError, SweepSpec

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "designs" / "locomotion-helix.yaml"


def _sweep(locomotion: dict) -> SweepSpec:
    return SweepSpec.from_mapping({"base": str(ROBOT), "vary": {"links.count": [20]},
                               "measure": ["locomotion"], "locomotion": locomotion},
                                  source="s.yaml", folder=ROOT)


@pytest.mark.parametrize(("settings", "key"), [
    ({}, "locomotion.tube"),
    ({"tube": 21, "slope": 120}, "locomotion.slope"),
    ({"tube": 21, "wall_friction": -1}, "locomotion.wall_friction"),
    ({"tube": 21, "frequency": 0}, "locomotion.frequency"),
    ({"tube": 21, "max_slope": "yes"}, "locomotion.max_slope"),
    ({"tube": 21, "tether": 1}, "locomotion.tether"),
    ({"tube": 21, "tube_material": "glass"}, "locomotion.tube_material"),
    ({"tube": 2000}, "locomotion.tube"),
    ({"tube": 21, "speed": 1}, "locomotion.speed"),
])
def test_bad_settings_name_their_key(settings, key):
    with pytest.raises(SweepError) as info:
        _sweep(settings)
    assert info.value.key == key


@pytest.mark.slow
def test_the_measure_is_locomotes_result(monkeypatch):
    import ujtool.study.measures as measures

    robot = ujtool.load(ROBOT).with_updates({"tendons.*.twist": 39.4784})
    settings = {**_sweep({"tube": 21, "cycles": 1}).settings["locomotion"]}
    found = []
    helix_of = measures._helix
    monkeypatch.setattr(measures, "_helix", lambda *a: found.append(a) or helix_of(*a))
    shared: dict = {}  # one design's measures, as the sweep runs them
    helix = measure("helix", robot, {"tube": 21.0}, design=shared)
    row = measure("locomotion", robot, settings, design=shared)
    assert len(found) == 1  # the helix both measures need, found once
    assert row["locomotion.amplitude_mm"] == settings["amplitude_scale"] * helix["helix.lead_mm"]
    assert set(row) == {f"locomotion.{c}" for c in COLUMNS["locomotion"]}
    assert row["locomotion.note"] is None and row["locomotion.stable"]
    assert row["locomotion.outcome"] == "advances"
    assert math.isnan(row["locomotion.max_slope_deg"])
    gait = GaitRequest(0.33, row["locomotion.amplitude_mm"], 1.0)
    run = locomote(physical_robot(robot), Tube(21.0), gait, Options(snapshots=0))
    assert row["locomotion.advance_per_cycle_mm"] == run.advance_per_cycle_mm
    assert row["locomotion.speed_mm_s"] == pytest.approx(run.advance_per_cycle_mm * 0.33,
                                                          abs=1e-3)
    assert row["locomotion.amplitude_mm"] == pytest.approx(1.28 * 23.39, rel=0.02)


def test_a_helix_that_does_not_fit_is_a_note():
    settings = _sweep({"tube": 14.0}).settings["locomotion"]
    row = measure("locomotion", ujtool.load(ROBOT), settings)
    assert "wider than the tube" in row["locomotion.note"]
    assert math.isnan(row["locomotion.advance_per_cycle_mm"])
