"""Robot description: SPEC section 1 read faithfully; every mistake named by file and key."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

import ujtool
from ujtool.io.description import tendon_way_points
from ujtool.io.description_text import dump_description

SPEC_EXAMPLE = """
name: ujtdcr-170
tube: {outer_diameter: 15.0, inner_diameter: 12.0}
joint: {bend_limit: 25.0, half_gap: 1.5}
links: {count: 10, length: 17.0}
tendons:
  - {name: p0, routing: helical, radius: 6.0, azimuth: 0.0, twist: 0.0}
model: {friction: 0.0, stretch: 0.0, effects: {}}
sensor: {position: [0.0, 0.0, 0.0], rotation: [0.0, 0.0, 0.0], arc_offset: 0.0}
actuators:
  port: /dev/ttyUSB0
  baudrate: 57600
  servos:
    - {tendon: p0, id: 1, spool_radius: 5.0, direction: 1}
"""


def _base() -> dict:
    return yaml.safe_load(SPEC_EXAMPLE)


def test_the_spec_example_is_valid():
    robot = ujtool.parse_description(_base())
    assert robot.n_joints == 10 and robot.length_mm == 170.0
    assert robot.actuators is not None and robot.actuators.servos[0].tendon == "p0"


def test_helical_way_points_follow_the_spec_formula():
    data = _base()
    del data["actuators"]
    data["tendons"] = [{"name": "h", "routing": "helical", "radius": 6.5, "azimuth": 30.0,
                        "twist": 20.0}]
    robot = ujtool.parse_description(data)
    wp = tendon_way_points(robot)[0]
    hg, r = 1.5, 6.5
    az = np.radians(30.0)
    np.testing.assert_allclose(wp[0], [r * np.cos(az), r * np.sin(az), -hg])
    for k in range(10):
        a0, a1 = np.radians(30.0 + 20.0 * k), np.radians(30.0 + 20.0 * (k + 1))
        np.testing.assert_allclose(wp[1 + 2 * k], [r * np.cos(a0), r * np.sin(a0), hg])
        np.testing.assert_allclose(wp[2 + 2 * k], [r * np.cos(a1), r * np.sin(a1), 17.0 - hg])


def test_waypoint_routing_and_end_link():
    data = _base()
    del data["actuators"]
    data["tendons"] = [{"name": "w1", "routing": "waypoints", "base": [6.0, 0.0, -1.5],
                        "links": [[[6, 0, 1.5], [0, 6, 15.5]], [[0, 6, 1.5], [-6, 0, 15.5]]]}]
    robot = ujtool.parse_description(data)
    assert int(robot.to_model().end_links[0]) == 2
    wp = tendon_way_points(robot)[0]
    np.testing.assert_allclose(wp[4], [-6, 0, 15.5])
    assert np.isnan(wp[5:]).all()


def test_lengths_list_and_round_trip(tmp_path: Path):
    data = _base()
    data["links"] = {"lengths": [17.0] * 9 + [10.0]}
    robot = ujtool.parse_description(data)
    assert robot.length_mm == 163.0
    path = tmp_path / "r.yaml"
    path.write_text(dump_description(robot))
    again = ujtool.load(path)
    assert again == robot


def _mutate(path: str, value: object, drop: bool = False) -> dict:
    data = copy.deepcopy(_base())
    node = data
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if key.isdigit() else node[key]
    last = keys[-1]
    if drop:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


BAD = [
    # (mutation, expected key path in the message, words the message must contain)
    (("tube.colour", "red"), "tube.colour", "unknown key; valid keys here: outer_diameter"),
    (("joint.half_gap", None, True), "joint.half_gap", "missing"),
    (("links.length", -17.0), "links.length", "greater than 0"),
    (("links.length", 0.0), "links.length", "greater than 0"),
    (("tube.inner_diameter", 15.0), "tube.inner_diameter", "smaller than tube.outer_diameter"),
    (("tube.inner_diameter", 18.0), "tube.inner_diameter", "smaller than tube.outer_diameter"),
    (("tendons.0.radius", 8.0), "tendons[0].radius", "within the robot (0 < radius <= 7.5"),
    (("tendons.0.radius", 0.0), "tendons[0].radius", "greater than 0"),
    (("tendons.0.radius", "six"), "tendons[0].radius", "expected a number"),
    (("joint.bend_limit", True), "joint.bend_limit", "expected a number"),
    (("tendons.0.name", "0bad"), "tendons[0].name", "must match"),
    (("tendons.0.routing", "spiral"), "tendons[0]", "routing must be 'helical' or 'waypoints'"),
    (("tendons.0.end_link", 11), "tendons[0].end_link", "1..10"),
    (("model.effects", {"magic": {}}), "model.effects.magic", "unknown effect"),
    (("model.friction", -0.1), "model.friction", "greater than or equal to 0"),
    (("actuators.servos.0.tendon", "q9"), "actuators.servos[0].tendon", "no tendon named"),
    (("links.count", 2.5), "links.count", "whole number"),
    (("joint.half_gap", 0.0), "joint.half_gap", "greater than 0"),  # a singular model
    (("actuators.baudrate", 12345), "actuators.baudrate", "one of the Dynamixel baud rates"),
    (("model.stretch", float("nan")), "model.stretch", "finite number"),
]


@pytest.mark.parametrize("mutation,key,words", BAD, ids=[b[1] for b in BAD])
def test_bad_description_names_file_key_and_what_is_valid(tmp_path, mutation, key, words):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(_mutate(*mutation)))
    with pytest.raises(ujtool.DescriptionError) as info:
        ujtool.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key}:"), message
    assert words in message, message
    assert "\n" not in message


def test_duplicate_tendon_names_are_an_error():
    data = _base()
    data["tendons"].append(dict(data["tendons"][0]))
    with pytest.raises(ujtool.DescriptionError, match=r"tendons\[1\]\.name: duplicate"):
        ujtool.parse_description(data, source="robot.yaml")


def test_links_need_count_and_length_or_lengths():
    data = _base()
    data["links"] = {"count": 10}
    with pytest.raises(ujtool.DescriptionError, match="links: give count and length"):
        ujtool.parse_description(data)
    data["links"] = {"count": 10, "length": 17.0, "lengths": [17.0] * 10}
    with pytest.raises(ujtool.DescriptionError, match="not both"):
        ujtool.parse_description(data)


def test_unreadable_files(tmp_path):
    with pytest.raises(ujtool.DescriptionError, match="cannot read file"):
        ujtool.load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ujtool.DescriptionError, match="not valid YAML"):
        ujtool.load(bad)


def test_bundled_designs_are_valid_and_commented():
    for path in sorted(Path("designs").glob("*.yaml")):
        robot = ujtool.load(path)
        assert robot.n_joints >= 1
        assert path.read_text().lstrip().startswith("#"), f"{path} should explain itself"
