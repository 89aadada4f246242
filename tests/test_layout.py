"""The house: the package map of docs/development.md against the code. Every package has a
row, imports only what its row allows, no import circle, no module reads another's private
names, the model core stays free of files, plotting, the CLI and the servo SDK, and the
tests mirror the packages."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ujtool"
#: Third-party modules the model core must not import.
NOT_IN_THE_MODEL = ("yaml", "ruamel", "pandas", "typer", "rich", "matplotlib", "dynamixel_sdk",
                    "serial", "pydantic", "manifold3d", "trimesh", "ezdxf", "dask", "mujoco")


def _map() -> dict[str, set[str]]:
    """docs/development.md's table: package (``model``, ``errors``) -> what it may import."""
    text = (ROOT / "docs" / "development.md").read_text()
    table = text[text.index("| package | what it holds | may import |"):]
    rows: dict[str, set[str]] = {}
    for line in table.splitlines()[2:]:
        if not line.startswith("| `ujtool/"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        name = cells[0].strip("`").removeprefix("ujtool/").rstrip("/").removesuffix(".py")
        allowed = cells[2]
        if allowed.startswith("every package"):
            rows[name] = {"*"}
        elif allowed.startswith("nothing"):
            rows[name] = set()
        else:
            rows[name] = set(re.findall(r"[a-z_]+", allowed.split("(")[0]))
    return rows


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _package_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "ujtool"


def _imports(module: str, path: Path) -> list[tuple[str, list[str]]]:
    """(absolute module imported, names taken from it) for every import of ujtool."""
    tree = ast.parse(path.read_text())
    is_package = path.name == "__init__.py"
    here = module.split(".") if is_package else module.split(".")[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


MODULES = _modules()


def test_every_package_has_a_row_and_every_row_a_package():
    rows = _map()
    packages = {_package_of(m) for m in MODULES if m != "ujtool"}
    assert packages - {"__init__"} <= set(rows) | {"ujtool"}, packages - set(rows)
    assert set(rows) <= packages, set(rows) - packages


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_only_what_its_package_may(module):
    rows = _map()
    package = _package_of(module)
    allowed = rows.get(package, {"*"})
    for target, names in _imports(module, MODULES[module]):
        if not target.startswith("ujtool"):
            if package == "model":
                assert target.split(".")[0] not in NOT_IN_THE_MODEL, (module, target)
            continue
        other = _package_of(target)
        if other == package or "*" in allowed:
            continue
        if target == "ujtool":  # the package's face: only its version
            assert set(names) <= {"__version__"}, (module, names)
            other = "ujtool"
        assert other in allowed, f"{module} imports {target} ({package} may import " \
                                 f"{', '.join(sorted(allowed)) or 'nothing'})"


def test_no_module_reads_another_modules_private_names():
    found = []
    for module, path in MODULES.items():
        for target, names in _imports(module, path):
            if target.startswith("ujtool") and target != module:
                found += [f"{module} <- {target}.{n}" for n in names
                          if n.startswith("_") and not n.startswith("__")]
    assert not found, found


def test_there_is_no_import_circle():
    graph = {m: {t for t, names in _imports(m, p) if t in MODULES and t != m}
             | {f"{t}.{n}" for t, names in _imports(m, p) for n in names
                if f"{t}.{n}" in MODULES}
             for m, p in MODULES.items()}
    # a package's face (__init__) importing its own modules is no circle
    faces = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node: str, stack: list[str]) -> bool:
        state[node] = 1
        for nxt in graph.get(node, ()):
            if nxt in faces:
                continue
            if state.get(nxt) == 1:
                cycle.extend(stack[stack.index(nxt):] + [nxt] if nxt in stack else [nxt])
                return True
            if state.get(nxt) is None and visit(nxt, [*stack, nxt]):
                return True
        state[node] = 2
        return False

    for start in MODULES:
        if start not in faces and state.get(start) is None:
            assert not visit(start, [start]), " -> ".join(cycle)


def test_the_tests_mirror_the_packages():
    for folder in (ROOT / "tests").iterdir():
        if folder.is_dir() and folder.name not in ("support", "data", "__pycache__"):
            assert (PACKAGE / folder.name).is_dir(), f"tests/{folder.name} has no package"
            modules = [p.stem for p in (PACKAGE / folder.name).glob("*.py")]
            for test in folder.glob("test_*.py"):
                # test_<module>.py, or test_<module>_<aspect>.py
                stem = test.stem.removeprefix("test_")
                assert any(stem == m or stem.startswith(m + "_") for m in modules), (
                    f"{test.relative_to(ROOT)} tests no module of ujtool/{folder.name}")
