"""Dotted keys: the one way to name a place in a description ("model.friction",
"sensor.position", "actuators.servos.0.zero", "tendons.h1.radius", "tendons.*.twist") and
to set it. A part after a list picks items: ``*`` every item, a whole number by index, or
a name (the item's ``name``, or ``tendon`` for a servo). ``assign`` sets a key in plain data
(``Robot.with_updates``, sweeps); ``ujtool.io.description_text`` sets the same keys in a
file's text, keeping its comments."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import InputError


def split_key(key: str) -> list[str]:
    """``"tendons.h1.radius"`` -> ``["tendons", "h1", "radius"]``."""
    return key.split(".")


def item_name(item: Any) -> str | None:
    """The name a list item is picked by: its ``name``, else its ``tendon``."""
    if isinstance(item, Mapping):
        for k in ("name", "tendon"):
            if isinstance(item.get(k), str):
                return str(item[k])
    return None


def select(items: list[Any], part: str) -> list[int] | None:
    """The indices a key part picks from a list: ``*``, an index, or an item's name; None
    when it picks nothing."""
    if part == "*":
        return list(range(len(items))) or None
    if part.isdigit():
        k = int(part)
        return [k] if k < len(items) else None
    picked = [k for k, x in enumerate(items) if item_name(x) == part]
    return picked or None


def assign(data: Any, key: str | list[str], value: Any) -> None:
    """Set ``key`` in nested dicts and lists (in place); missing mappings are made on the
    way. A list part that picks no item is an ``InputError`` naming the key."""
    parts = split_key(key) if isinstance(key, str) else list(key)
    _assign(data, parts, value, ".".join(parts))


def _assign(data: Any, parts: list[str], value: Any, key: str) -> None:
    head, rest = parts[0], parts[1:]
    if isinstance(data, list):
        picked = select(data, head)
        if picked is None:
            raise InputError(f"{key}: no item {head!r}")
        for k in picked:
            if rest:
                _assign(data[k], rest, value, key)
            else:
                data[k] = value
        return
    if not rest:
        data[head] = value
        return
    _assign(data.setdefault(head, {}), rest, value, key)
