"""The one YAML writer (``ujtool.io.yamlio.dump_yaml``): whatever text it writes, the strict
YAML 1.2 reader reads back as the same values, including text that a YAML 1.1 writer would
leave plain and a YAML 1.2 reader would take for a number, a boolean or null."""

from __future__ import annotations

import pytest

from ujtool.io.yamlio import dump_yaml, load_yaml_text

AWKWARD = ["1e5", "0o17", "0x1F", "1_000", ".inf", "-.inf", ".nan", "yes", "No", "on",
           "OFF", "true", "False", "null", "~", "", " ", "2026-12-18", "12:30:00", "+1",
           "-0", ".5", "1.", "3", "007", "0b101", "a: b", "# not a comment", "- item",
           "[1, 2]", "{a: 1}", "é ü ß", "tab\there", "line\nbreak", "'quoted'", '"dq"',
           "&anchor", "*alias", "!tag", "%YAML", "@at", "`tick`", "?", ":"]


@pytest.mark.parametrize("text", AWKWARD)
def test_awkward_text_reads_back_as_the_same_text(text):
    data = {"key": text, "list": [text, 1, 1.5, None, True]}
    assert load_yaml_text(dump_yaml(data), "<dump>") == data


def test_numbers_and_structure_read_back_exactly():
    data = {"friction": 0.12, "stretch": 1e5, "tiny": 1e-9, "count": 10, "big": 2 ** 60,
            "nested": {"position": [1.5, -1.0, 0.5], "empty": {}, "none": []},
            "names": ["p0", "h1"], "flag": False}
    assert load_yaml_text(dump_yaml(data), "<dump>") == data


def test_every_writer_of_the_package_uses_it():
    """No module writes YAML another way (PyYAML's safe_dump writes '1e5' unquoted)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "ujtool"
    offenders = [str(p.relative_to(root)) for p in root.rglob("*.py")
                 if "safe_dump(" in p.read_text() or "yaml.dump(" in p.read_text()
                 and p.name != "yamlio.py"]
    assert not offenders, offenders
