"""Description files as text: writing one from a description (``dump_description``), and
writing values back into a user's file while keeping its comments, layout and line endings
(``update_description_text``: what calibrate, diagnose and ``actuate --zero`` write)."""

from __future__ import annotations

import json
import math
import re
from typing import Any

import yaml

from ..errors import DescriptionError
from .description import Robot, validate_document
from .yamlio import dump_yaml, load_yaml_text, parse_yaml


def dump_description(robot: Robot) -> str:
    """YAML text of a description (keys in SPEC order, defaults kept explicit)."""
    data = robot.model_dump(mode="python", exclude_none=True)
    return dump_yaml(_plain(data))


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and obj.is_integer():
        return float(obj)
    return obj


# -- writing values back into a description file, keeping its comments and layout -------------

_PLAIN_TEXT = re.compile(r"[A-Za-z_/][A-Za-z0-9_./+-]*")


def _yaml_flow(value: Any) -> str:
    """``value`` as YAML flow text that reads back (YAML 1.2) as the same value."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_yaml_flow(str(k))}: {_yaml_flow(v)}"
                               for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_yaml_flow(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, float):
        if not math.isfinite(value):
            return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
        return f"{value:.6g}" if abs(value) >= 1e-4 or value == 0 else f"{value:.6e}"
    if isinstance(value, int):
        return str(value)
    text = str(value)
    if _PLAIN_TEXT.fullmatch(text) and load_yaml_text(text, "<value>") == text:
        return text
    return json.dumps(text, ensure_ascii=False)  # a JSON string is a YAML 1.2 one


def update_description_text(text: str, updates: dict[str, Any], source: str = "<text>") -> str:
    """The description text with dotted keys set (``{"model.friction": 0.12}``; list items
    by index: ``"actuators.servos.0.zero"``).

    Existing values are replaced where they stand; missing keys are added to their parent
    mapping (or as a new top-level block). Everything else, comments included, is kept byte
    for byte, and the text's line endings (CRLF stays CRLF). Text the strict reader refuses
    (duplicate keys, anchors, ...) is not edited. The result is validated.
    """
    parse_yaml(text, source)  # duplicate keys, aliases, depth: refused before any edit
    newline = "\r\n" if "\r\n" in text else "\n"
    for key, value in updates.items():
        text = _set_key(text, key.split("."), value, newline, source)
    validate_document(parse_yaml(text, source), source)
    return text


def _node_child(node: Any, key: str) -> Any:
    """The child of a composed YAML node by key, or by index for a sequence."""
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if k.value == key:
                return v
    if isinstance(node, yaml.SequenceNode) and key.isdigit() and int(key) < len(node.value):
        return node.value[int(key)]
    return None


def _value_end(node: Any) -> int:
    """Where a value's text ends: a block mapping or list ends with its last value (its
    own end mark is where the next key starts, past the line break)."""
    while isinstance(node, yaml.MappingNode | yaml.SequenceNode) and not node.flow_style \
            and node.value:
        node = node.value[-1][1] if isinstance(node, yaml.MappingNode) else node.value[-1]
    return int(node.end_mark.index)


def _line_end(text: str, index: int) -> int:
    """Index of the line break ending the line that holds ``index`` (or the text's end)."""
    eol = text.find("\n", index)
    if eol < 0:
        return len(text)
    return eol - 1 if eol > 0 and text[eol - 1] == "\r" else eol


def _set_key(text: str, path: list[str], value: Any, newline: str = "\n",
             source: str = "description") -> str:
    root = yaml.compose(text)
    parent, node = None, root
    depth = 0
    for depth, part in enumerate(path):  # noqa: B007
        parent, node = node, _node_child(node, part)
        if node is None:
            break
    if node is not None:  # replace the value where it stands
        start, end = node.start_mark.index, _value_end(node)
        new = _yaml_flow(value)
        if start == end and text[start - 1 : start] == ":":  # `key:` with no value
            new = " " + new
        return text[:start] + new + text[end:]
    rest = path[depth:]
    nested: Any = value
    for part in reversed(rest[1:]):
        nested = {part: nested}
    if isinstance(parent, yaml.MappingNode) and parent.flow_style and not parent.value:
        end = parent.end_mark.index - 1  # into `{}`
        return text[:end] + f"{_yaml_flow(rest[0])}: {_yaml_flow(nested)}" + text[end:]
    if parent is root and depth == 0 or not isinstance(parent, yaml.MappingNode) \
            or not parent.value:
        if depth != 0:
            raise DescriptionError(source, ".".join(path[:depth]),
                                   "cannot add a key to an empty or non-mapping value")
        block = dump_yaml({rest[0]: nested})
        return text.rstrip("\r\n") + newline + block.replace("\n", newline)
    if parent.flow_style:
        end = parent.end_mark.index - 1
        return text[:end].rstrip() + f", {_yaml_flow(rest[0])}: {_yaml_flow(nested)}" + \
            text[end:]
    first_key, last_value = parent.value[0][0], parent.value[-1][1]
    eol = _line_end(text, _value_end(last_value))
    line = " " * first_key.start_mark.column + f"{_yaml_flow(rest[0])}: {_yaml_flow(nested)}"
    return text[:eol] + newline + line + text[eol:]
