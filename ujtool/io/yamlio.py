"""YAML in and out: the one strict reader of the YAML files ujtool is given (robot
descriptions, meta.yaml) and the one writer of the YAML files it writes (``dump_yaml``:
text that this reader, and any YAML 1.2 reader, reads back as the same values).

The reader is stricter than a plain ``yaml.safe_load``:

* **YAML 1.2** (core schema, read with ruamel.yaml's parser and resolver): ``1e12`` and
  ``1e-9`` are numbers, ``yes``/``no``/``on``/``off`` are text, ``010`` is ten, dates are
  text. A ``%YAML 1.1`` directive does not change this.
* **duplicate keys** are an error naming the key path and both lines (a plain loader lets
  the last one win, and a tool writing into the file may write into the first).
* **anchors and aliases** (``&a`` / ``*a``) and merge keys (``<<``) are refused: they are
  how a 2 KB file expands to gigabytes ("billion laughs"); write the values out.
* tags other than the standard ``!!str !!int !!float !!bool !!null !!map !!seq`` are
  refused (no ``!!python/object``, ``!!binary``, ``!!set``, custom tags).
* a file larger than ``MAX_BYTES`` (1 MiB) is refused by its size, before it is read;
  text that is not UTF-8 is refused naming the byte offset (and line) of the first bad byte;
  nesting deeper than ``MAX_DEPTH`` (32) levels is refused; one YAML document per file.

What comes back is plain Python: ``dict`` (keys in file order), ``list``, ``str``, ``int``,
``float``, ``bool``, ``None``. Every error is a one-line ``YamlError`` (a
``DescriptionError``: exit code 2) naming the file, where in it, and what would be valid;
values echoed in messages are cut to ``errors.MAX_SHOWN`` characters.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from ruamel.yaml import YAML
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.events import (
    AliasEvent,
    CollectionStartEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
)
from ruamel.yaml.nodes import ScalarNode
from ruamel.yaml.resolver import Resolver
from ruamel.yaml.resolver import implicit_resolvers as _YAML12_RESOLVERS

from ..errors import MAX_SHOWN, YamlError, shorten, show

__all__ = ["MAX_BYTES", "MAX_DEPTH", "MAX_SHOWN", "YamlDocument", "YamlError", "decode_utf8",
           "format_key_path", "load_yaml_text", "parse_yaml", "read_text", "read_yaml",
           "read_yaml_document", "shorten", "show"]

#: Largest YAML file read (bytes): 1 MiB. A description is a few kB; ten thousand links
#: of explicit lengths fit easily.
MAX_BYTES = 1 << 20
#: Deepest nesting of mappings and lists (a description needs 6).
MAX_DEPTH = 32

KeyPath = tuple[Any, ...]

_TAG = "tag:yaml.org,2002:"
_RESOLVER = Resolver()  # the YAML 1.2 rules only, whatever a %YAML directive says
_NO_KEY = object()


@dataclass(frozen=True)
class YamlDocument:
    """A parsed YAML file: its plain-Python ``data`` and the 1-based ``lines`` where each
    value stands (for a mapping value the line of its key), by key path: ``("tendons", 0,
    "radius")``; the root is ``()``."""

    data: Any
    lines: Mapping[KeyPath, int] = field(default_factory=dict)

    def line_of(self, path: KeyPath) -> int | None:
        """The line of ``path``, or of its nearest ancestor that is in the file."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None


def format_key_path(path: KeyPath) -> str:
    """``("tendons", 0, "radius")`` -> ``"tendons[0].radius"`` (each key cut short)."""
    out = ""
    for part in path:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        else:
            name = part if isinstance(part, str) else show(part)
            name = shorten(name, 60)
            out += f".{name}" if out else name
    return out


# -- reading files ----------------------------------------------------------------------------

def read_text(path: str | Path, *, max_bytes: int = MAX_BYTES) -> str:
    """The text of a YAML file, strictly UTF-8, line endings kept as they are (CRLF stays
    CRLF, so text written back keeps them). Refused by its size before it is read when
    larger than ``max_bytes``."""
    path = Path(path)
    source = str(path)
    try:
        info = os.stat(path)
        if stat.S_ISDIR(info.st_mode):
            raise YamlError(source, "", "cannot read file (is a folder, expected a YAML file)")
        if not stat.S_ISREG(info.st_mode):
            raise YamlError(source, "", "cannot read file (not a regular file)")
        if info.st_size > max_bytes:
            raise YamlError(source, "", _too_large(info.st_size, max_bytes))
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise YamlError(source, "", f"cannot read file ({exc.strerror or exc})") from None
    if len(data) > max_bytes:  # grew since stat
        raise YamlError(source, "", _too_large(len(data), max_bytes))
    return decode_utf8(data, source)


def decode_utf8(data: bytes, source: str) -> str:
    """``data`` as UTF-8 text; the first bad byte is named by offset and line."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise YamlError(source, "", f"not UTF-8 text: byte {exc.start} (line {line}) is "
                        f"0x{data[exc.start]:02x}; save the file as UTF-8") from None


def read_yaml_document(path: str | Path, *, max_bytes: int = MAX_BYTES) -> YamlDocument:
    """Read and parse a YAML file strictly (see the module's rules), with line numbers."""
    return parse_yaml(read_text(path, max_bytes=max_bytes), str(path), max_bytes=max_bytes)


def read_yaml(path: str | Path, *, max_bytes: int = MAX_BYTES) -> Any:
    """The plain-Python content of a YAML file, read strictly (see the module's rules)."""
    return read_yaml_document(path, max_bytes=max_bytes).data


def load_yaml_text(text: str, source: str, *, max_bytes: int = MAX_BYTES) -> Any:
    """The plain-Python content of YAML text, read strictly; ``source`` names it in errors."""
    return parse_yaml(text, source, max_bytes=max_bytes).data


def _too_large(size: int, limit: int) -> str:
    return (f"file is {size:,} bytes, larger than the {limit:,} bytes ({limit / 2**20:g} MiB) "
            "a YAML input may have; is this the right file?")


# -- parsing ------------------------------------------------------------------------------------

@dataclass
class _Frame:
    container: dict[Any, Any] | list[Any]
    path: KeyPath
    key: Any = _NO_KEY
    key_line: int = 0
    key_lines: dict[Any, int] = field(default_factory=dict)


def parse_yaml(text: str, source: str, *, max_bytes: int = MAX_BYTES) -> YamlDocument:
    """Parse YAML text strictly (see the module's rules) into plain Python, with the line
    of every value. An empty document gives ``None``."""
    size = len(text) if 4 * len(text) <= max_bytes else len(text.encode("utf-8", "replace"))
    if size > max_bytes:
        raise YamlError(source, "", _too_large(size, max_bytes))
    lines: dict[KeyPath, int] = {}
    root: Any = None
    stack: list[_Frame] = []
    documents = 0
    try:
        for event in _events(text):
            line = event.start_mark.line + 1 if event.start_mark is not None else 0
            if isinstance(event, DocumentStartEvent):
                documents += 1
                if documents > 1:
                    raise YamlError(source, f"line {line}", "a second YAML document ('---'); "
                                    "the file must hold one document")
                continue
            if isinstance(event, AliasEvent):
                raise YamlError(source, _where(stack), f"alias *{shorten(str(event.anchor), 40)}"
                                " is not allowed (anchors and aliases are refused); write the "
                                "value out", line=line)
            if isinstance(event, (MappingEndEvent, SequenceEndEvent)):
                frame = stack.pop()
                if frame.key is not _NO_KEY:  # cannot happen with a well-formed stream
                    raise YamlError(source, format_key_path(frame.path), "key without a value",
                                    line=line)
                continue
            if not isinstance(event, (ScalarEvent, CollectionStartEvent)):
                continue  # stream start/end, document end
            if event.anchor is not None:
                raise YamlError(source, _where(stack), f"anchor &{shorten(str(event.anchor), 40)}"
                                " is not allowed (anchors and aliases are refused); write the "
                                "value out", line=line)
            if isinstance(event, ScalarEvent):
                value: Any = _scalar(event, source, _where(stack), line)
            else:
                _collection_tag(event, source, _where(stack), line)
                value = {} if isinstance(event, MappingStartEvent) else []
            path = _attach(stack, value, source, line, lines)
            if path is None:
                root = value
                lines[()] = line
            if isinstance(event, CollectionStartEvent):
                if len(stack) >= MAX_DEPTH:
                    raise YamlError(source, format_key_path(path or ()), f"nested deeper than "
                                    f"{MAX_DEPTH} levels of mappings and lists", line=line)
                stack.append(_Frame(value, path or ()))
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}" if mark is not None else ""
        problem = exc.problem or exc.context or "syntax error"
        raise YamlError(source, where, f"not valid YAML ({shorten(str(problem), 120)})") from None
    except YAMLError as exc:  # the reader: a character YAML does not allow
        position = getattr(exc, "position", None)
        where = f"line {text.count(chr(10), 0, position) + 1}" if position is not None else ""
        char = getattr(exc, "character", None)
        if isinstance(char, int):
            what = f"character U+{char:04X}"
        else:
            what = f"character {show(char)}" if char is not None else shorten(str(exc), 120)
        raise YamlError(source, where, f"not valid YAML ({what} is not allowed in YAML text)"
                        ) from None
    except RecursionError:  # not expected: the parser and this builder do not recurse
        raise YamlError(source, "", f"nested deeper than {MAX_DEPTH} levels") from None
    return YamlDocument(root, lines)


def _events(text: str) -> Iterator[Any]:
    # ruamel's parser is a state machine (no recursion); events are built into data here,
    # one at a time, so limits apply before the rest of the file is even scanned.
    return YAML(typ="safe", pure=True).parse(text)


def _where(stack: list[_Frame]) -> str:
    """The key path of the value the next event gives."""
    if not stack:
        return ""
    top = stack[-1]
    if isinstance(top.container, list):
        return format_key_path((*top.path, len(top.container)))
    if top.key is _NO_KEY:
        return format_key_path(top.path)
    return format_key_path((*top.path, top.key))


def _attach(stack: list[_Frame], value: Any, source: str, line: int,
            lines: dict[KeyPath, int]) -> KeyPath | None:
    """Put ``value`` into the open container; its key path (None for the root)."""
    if not stack:
        return None
    top = stack[-1]
    if isinstance(top.container, list):
        path = (*top.path, len(top.container))
        top.container.append(value)
        lines[path] = line
        return path
    if top.key is _NO_KEY:  # value is a key
        if isinstance(value, dict | list):
            raise YamlError(source, format_key_path(top.path), "a mapping or list used as a "
                            "key; keys must be plain names", line=line)
        if value in top.key_lines:
            raise YamlError(source, format_key_path((*top.path, value)), f"duplicate key: "
                            f"first at line {top.key_lines[value]}, again at line {line}; "
                            "keep one (a reader would silently use only one of them)")
        top.key, top.key_line = value, line
        top.key_lines[value] = line
        return top.path  # not stored: keys are not values
    path = (*top.path, top.key)
    top.container[top.key] = value
    lines[path] = top.key_line
    top.key = _NO_KEY
    return path


def _collection_tag(event: Any, source: str, where: str, line: int) -> None:
    tag = event.tag
    want = "map" if isinstance(event, MappingStartEvent) else "seq"
    if tag is not None and str(tag) not in ("!", _TAG + want):
        raise YamlError(source, where, _bad_tag(str(tag)), line=line)


def _scalar(event: Any, source: str, where: str, line: int) -> Any:
    """A scalar as YAML 1.2 reads it: str, int, float, bool or None."""
    value: str = event.value
    tag = event.tag
    if tag is None:
        tag = str(_RESOLVER.resolve(ScalarNode, value, event.implicit))
        if tag == _TAG + "merge":
            raise YamlError(source, where, "merge keys (<<) are not allowed; write the keys "
                            "out", line=line)
        if tag in (_TAG + "timestamp", _TAG + "value"):
            tag = _TAG + "str"  # YAML 1.2 core schema: a date is text
    tag = str(tag)
    if tag in ("!", _TAG + "str"):
        return value
    try:
        if tag == _TAG + "null":
            if value not in ("", "~", "null", "Null", "NULL"):
                raise ValueError(value)
            return None
        if tag == _TAG + "bool":
            if value.lower() not in ("true", "false"):
                raise ValueError(value)
            return value.lower() == "true"
        if tag == _TAG + "int":
            return _int(value)
        if tag == _TAG + "float":
            return _float(value)
    except ValueError:
        kind = tag.removeprefix(_TAG)
        too_long = kind == "int" and len(value.lstrip("+-")) > 4300
        why = "an integer of more than 4300 digits" if too_long else f"not a valid {kind}"
        raise YamlError(source, where, f"{why}: {show(value)}", line=line) from None
    raise YamlError(source, where, _bad_tag(tag), line=line)


def _bad_tag(tag: str) -> str:
    name = "!!" + tag.removeprefix(_TAG) if tag.startswith(_TAG) else tag
    return (f"tag {shorten(name, 60)} is not allowed; only plain YAML values (text, numbers, "
            "true/false, null, lists, mappings)")


def _int(text: str) -> int:
    s = text.replace("_", "")
    sign = -1 if s.startswith("-") else 1
    s = s.lstrip("+-")
    for prefix, base in (("0b", 2), ("0o", 8), ("0x", 16)):
        if s.lower().startswith(prefix):
            return sign * int(s[2:], base)
    return sign * int(s, 10)


def _float(text: str) -> float:
    s = text.replace("_", "").lower()
    sign = -1.0 if s.startswith("-") else 1.0
    s = s.lstrip("+-")
    if s == ".inf":
        return sign * float("inf")
    if s == ".nan":
        return float("nan")
    return sign * float(s)


# -- writing ---------------------------------------------------------------------------------

class _Dumper(yaml.SafeDumper):
    """PyYAML's safe dumper, quoting text that YAML 1.2 would read as something else
    (``1e5``, ``0o17``: plain in YAML 1.1, numbers in 1.2)."""


for _versions, _tag, _regexp, _first in _YAML12_RESOLVERS:
    if (1, 2) in _versions and _tag.rsplit(":", 1)[-1] in ("int", "float", "bool", "null"):
        _Dumper.add_implicit_resolver(_tag, _regexp, _first)


def dump_yaml(data: Any, *, flow: bool | None = None) -> str:
    """YAML text of plain data (dicts in their order, lists, text, numbers, booleans,
    None) that reads back, by ``load_yaml_text`` or any YAML 1.2 reader, as the same
    values: text that would read as a number, boolean or null in YAML 1.1 or 1.2 is quoted.
    ``flow``: PyYAML's ``default_flow_style`` (None: lists of scalars inline)."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=flow,
                     allow_unicode=True)
