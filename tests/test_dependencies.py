"""Dependencies: pyproject.toml's ranges, requirements.lock's pins and the code's imports agree.

A fresh install reads `requirements.lock` (`make setup`), a `pip install ujtool` reads
pyproject.toml's ranges. The two must name the same packages, every pin must lie in its
range, every range must stop before a next major release, and every third-party module the
package imports must be declared.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import distribution
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
LOCK_TEXT = (ROOT / "requirements.lock").read_text()


def _declared() -> dict[str, Requirement]:
    project = PYPROJECT["project"]
    texts = [*project["dependencies"], *project["optional-dependencies"]["test"],
             *PYPROJECT["build-system"]["requires"]]
    reqs = [Requirement(t) for t in texts]
    return {canonicalize_name(r.name): r for r in reqs}


def _locked() -> tuple[dict[str, Version], set[str]]:
    """Pins of the lock, and the names it says come from pyproject.toml itself."""
    pins: dict[str, Version] = {}
    direct: set[str] = set()
    current = None
    for line in LOCK_TEXT.splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line)
        if m:
            current = canonicalize_name(m.group(1))
            pins[current] = Version(m.group(2))
        elif current and re.search(r"#\s+(via\s+)?ujtool \(pyproject\.toml", line):
            direct.add(current)
    return pins, direct


def test_every_declared_dependency_is_pinned_inside_its_range():
    pins, _ = _locked()
    for name, req in _declared().items():
        assert name in pins, f"{name} is in pyproject.toml but not in requirements.lock"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"requirements.lock pins {name}=={pins[name]}, outside pyproject.toml's {req}")


def test_the_lock_pins_nothing_as_direct_that_pyproject_does_not_declare():
    _, direct = _locked()
    extra = direct - set(_declared())
    assert not extra, f"requirements.lock has {sorted(extra)} from pyproject.toml, which no " \
                      "longer declares them: run `make lock`"


def test_the_lock_pins_exact_versions_only():
    for line in LOCK_TEXT.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            assert re.match(r"^[A-Za-z0-9_.\-]+==\S+$", line), line


@pytest.mark.parametrize("name", sorted(_declared()))
def test_every_range_has_an_upper_bound(name):
    req = _declared()[name]
    assert any(s.operator in ("<", "<=", "~=", "==") for s in req.specifier), (
        f"{req} has no upper bound: the next major release could break a fresh install")


def _third_party_imports() -> set[str]:
    stdlib = set(sys.stdlib_module_names)
    found: set[str] = set()
    for path in (ROOT / "ujtool").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for n in names:
                top = n.split(".")[0]
                if top not in stdlib and top != "ujtool":
                    found.add(top)
    return found


def _modules_of(dist_name: str) -> set[str]:
    """Top-level modules an installed distribution ships (from its RECORD; unlike
    `packages_distributions` on 3.11 this also sees single-file extension modules)."""
    files = distribution(dist_name).files or []
    return {f.parts[0].split(".")[0] for f in files
            if not f.parts[0].endswith((".dist-info", ".data"))}


def test_every_module_the_package_imports_is_a_declared_runtime_dependency():
    runtime = [Requirement(t).name for t in PYPROJECT["project"]["dependencies"]]
    shipped = set().union(*(_modules_of(name) for name in runtime))
    undeclared = sorted(_third_party_imports() - shipped)
    assert not undeclared, f"ujtool imports {undeclared}, which no dependency in " \
                           "pyproject.toml ships"
