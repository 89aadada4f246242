"""Dotted keys (``ujtool.io.keys``): the one way a description's places are named and set,
in data (``Robot.with_updates``, sweeps) and in text (``update_description_text``)."""

from __future__ import annotations

import pytest

import ujtool
from ujtool.errors import InputError
from ujtool.io.description_text import update_description_text
from ujtool.io.keys import assign, select


def test_a_key_names_mapping_keys_list_items_by_index_by_name_and_all():
    data = {"tendons": [{"name": "p0", "radius": 5.0}, {"name": "h1", "radius": 5.0}],
            "servos": [{"tendon": "p0", "id": 1}]}
    assign(data, "model.friction", 0.1)
    assign(data, "tendons.h1.radius", 6.0)
    assign(data, "tendons.0.twist", 10.0)
    assign(data, "servos.p0.id", 7)
    assert data["model"] == {"friction": 0.1}
    assert data["tendons"] == [{"name": "p0", "radius": 5.0, "twist": 10.0},
                               {"name": "h1", "radius": 6.0}]
    assert data["servos"] == [{"tendon": "p0", "id": 7}]
    assign(data, "tendons.*.radius", 4.0)
    assert [t["radius"] for t in data["tendons"]] == [4.0, 4.0]
    assert select(data["tendons"], "x") is None and select([], "*") is None
    with pytest.raises(InputError, match=r"tendons.x.radius: no item 'x'"):
        assign(data, "tendons.x.radius", 1.0)


def test_with_updates_and_the_text_writer_set_the_same_keys(prototype):
    """The same dotted keys through the robot (data) and through its file (text) give the
    same description."""
    from pathlib import Path

    updates = {"model.friction": 0.07, "sensor.position": [1.0, 2.0, 3.0],
               "tendons.1.radius": 5.5}
    text = update_description_text(Path("designs/ujtdcr-170.yaml").read_text(), updates)
    from_text = ujtool.parse_description(__import__("yaml").safe_load(text))
    assert from_text == prototype.with_updates(updates)
    by_name = prototype.with_updates({f"tendons.{prototype.tendon_names[1]}.radius": 5.5})
    assert by_name.tendons[1] == from_text.tendons[1]
