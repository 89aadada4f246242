"""Every file `design parts` writes, read back from disk by the reader a lab would use.

STL and 3MF through `trimesh.load` with its default processing (which merges vertices, as
slicers do), the cut pattern through ezdxf's auditor, the drawing through an XML parser. A
mesh that is watertight in memory but not once rounded to float32 and re-merged, or a DXF
that only ezdxf's writer accepts, fails here.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from ujtool.cli import app

ROOT = Path(__file__).resolve().parents[2]
BUILDABLE = ["ujtdcr-170-fab", "locomotion-helix"]


@pytest.fixture(scope="module", params=BUILDABLE)
def parts(request, tmp_path_factory) -> tuple[str, Path]:
    out = tmp_path_factory.mktemp(request.param) / "parts"
    result = CliRunner().invoke(app, ["design", "parts", str(ROOT / "designs" /
                                                             f"{request.param}.yaml"),
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    return request.param, out


def _stl(path: Path) -> trimesh.Trimesh:
    mesh = trimesh.load(path)  # default processing: vertices merged
    assert isinstance(mesh, trimesh.Trimesh), type(mesh)
    return mesh


@pytest.mark.slow
def test_every_part_stl_reloads_as_one_closed_outward_body(parts):
    name, out = parts
    info = json.loads((out / "design.json").read_text())
    for part in info["parts"]:
        mesh = _stl(out / part["file"])
        assert mesh.is_watertight, f"{name}/{part['file']}: not watertight once reloaded"
        assert mesh.is_winding_consistent, part["file"]
        assert len(mesh.split(only_watertight=False)) == 1, part["file"]
        assert mesh.volume > 0, part["file"]  # normals point outward
        assert mesh.area_faces.min() > 0, part["file"]  # no degenerate triangle
        # the file holds the part design.json describes, within the mesh tolerance
        assert mesh.volume == pytest.approx(part["volume_mm3"], rel=1e-3), part["file"]


def test_the_assembly_stl_is_every_part_once_each_closed(parts):
    name, out = parts
    info = json.loads((out / "design.json").read_text())
    mesh = _stl(out / "assembly.stl")
    assert mesh.is_watertight and mesh.is_winding_consistent
    bodies = mesh.split(only_watertight=False)
    joints = next(p["count"] for p in info["parts"] if p["name"] == "joint")
    links = sum(p["count"] for p in info["parts"] if p["name"].startswith("link"))
    assert len(bodies) == joints + links + 1  # modules, links and the base, apart
    expected = sum(p["volume_mm3"] * p["count"] for p in info["parts"])
    assert mesh.volume == pytest.approx(expected, rel=1e-3)


def test_joint_3mf_reloads_in_millimetres_with_the_stls_volume(parts):
    _, out = parts
    scene = trimesh.load(out / "joint.3mf")
    assert scene.units == "millimeter"
    mesh = trimesh.load(out / "joint.3mf", force="mesh")
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(_stl(out / "joint.stl").volume, rel=1e-6)


def test_joint_dxf_passes_the_audit_with_closed_outlines_on_cut(parts):
    _, out = parts
    doc = ezdxf.readfile(out / "joint.dxf")
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e.message) for e in auditor.errors]
    assert doc.units == ezdxf.units.MM
    outlines = doc.modelspace().query("LWPOLYLINE")
    assert len(outlines) > 0
    for e in outlines:
        assert e.dxf.layer == "CUT" and e.closed
    assert {e.dxf.layer for e in doc.modelspace()} <= {"CUT", "SEAM"}


def test_joint_svg_is_xml_with_a_millimetre_viewbox(parts):
    _, out = parts
    root = ET.parse(out / "joint.svg").getroot()
    assert root.tag.endswith("svg")
    assert re.fullmatch(r"[\d.]+mm", root.attrib["width"])
    assert re.fullmatch(r"[\d.]+mm", root.attrib["height"])
    x, y, w, h = map(float, root.attrib["viewBox"].split())
    assert w == pytest.approx(float(root.attrib["width"][:-2]), abs=1e-3)
    assert h == pytest.approx(float(root.attrib["height"][:-2]), abs=1e-3)
    # the drawing spans the unrolled circumference, as the DXF does
    doc = ezdxf.readfile(out / "joint.dxf")
    xs = np.concatenate([np.array(e.get_points("xy"))[:, 0]
                         for e in doc.modelspace().query("LWPOLYLINE")])
    assert x <= xs.min() and xs.max() <= x + w
