"""File formats at the edge: STL, 3MF, DXF, SVG, JSON. Free functions, one per format."""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import manifold3d as mf
import numpy as np
import trimesh

from ..io.files import creatable
from .joint import SEAM, JointGeometry

# Mesh files hold what the solid is to within this (mm): edges collapse below it before
# export, so no sliver of a boolean survives that float32 STL rounding and a reader's
# vertex merge could fold into a non-manifold edge. Far below a laser's kerf or a print.
MESH_TOLERANCE_MM = 1e-3


def to_trimesh(solid: mf.Manifold) -> trimesh.Trimesh:
    mesh = solid.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3],
                           np.asarray(mesh.tri_verts), process=False)


def export_mesh(solid: mf.Manifold) -> trimesh.Trimesh:
    """The mesh a file gets: simplified within MESH_TOLERANCE_MM, checked to keep every
    vertex and triangle distinct once rounded to float32 (as STL stores it)."""
    mesh = to_trimesh(solid.simplify(MESH_TOLERANCE_MM))
    v32 = mesh.vertices.astype(np.float32)
    if len(np.unique(v32, axis=0)) != len(v32):
        raise ValueError("mesh vertices coincide in float32; refusing to write a mesh a "
                         "reader would merge into a non-manifold one")
    return mesh


def export_stl(solid: mf.Manifold, path: Path) -> None:
    export_mesh(solid).export(path, file_type="stl")


def export_3mf(solid: mf.Manifold, path: Path, name: str = "part") -> None:
    """3MF core (millimetre units) written with the standard library: trimesh's own exporter
    needs networkx and lxml, which ujtool does not depend on."""
    mesh = export_mesh(solid)
    v, t = mesh.vertices, mesh.faces
    verts = "".join(f'<vertex x="{a:.6f}" y="{b:.6f}" z="{c:.6f}"/>' for a, b, c in v)
    tris = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in t)
    model = ('<?xml version="1.0" encoding="UTF-8"?>\n<model unit="millimeter" xml:lang="en-US" '
             'xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">'
             f'<resources><object id="1" name="{name}" type="model"><mesh><vertices>{verts}'
             f'</vertices><triangles>{tris}</triangles></mesh></object></resources>'
             '<build><item objectid="1"/></build></model>')
    types = ('<?xml version="1.0" encoding="UTF-8"?>\n<Types xmlns="http://schemas.openxmlformats'
             '.org/package/2006/content-types"><Default Extension="rels" ContentType="application/'
             'vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" '
             'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>')
    rels = ('<?xml version="1.0" encoding="UTF-8"?>\n<Relationships xmlns="http://schemas.'
            'openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.'
            'model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/'
            '3dmodel"/></Relationships>')
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("[Content_Types].xml", types)
        z.writestr("_rels/.rels", rels)
        z.writestr("3D/3dmodel.model", model)


@contextlib.contextmanager
def _no_user_config() -> Iterator[None]:
    """ezdxf reads its configuration from the user's home as it is imported
    (``$XDG_CONFIG_HOME`` or ``~/.config/ezdxf/ezdxf.ini``, and ``EZDXF_CONFIG_FILE``): a
    home it may not read makes the import fail, a config file in another encoding exits
    the process. ujtool's DXF needs none of it, so ezdxf is imported with its search
    pointed at an empty folder (and its font cache too, where the home's cannot be
    made)."""
    saved = {k: os.environ.get(k)
             for k in ("XDG_CONFIG_HOME", "XDG_CACHE_HOME", "EZDXF_CONFIG_FILE")}
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ezdxf"
    with tempfile.TemporaryDirectory(prefix="ujtool-ezdxf-") as empty:
        os.environ["XDG_CONFIG_HOME"] = empty
        os.environ.pop("EZDXF_CONFIG_FILE", None)
        if not creatable(cache):  # its font cache, then, in the folder removed after
            os.environ["XDG_CACHE_HOME"] = empty
        try:
            yield
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value


def _ezdxf() -> Any:
    if "ezdxf" not in sys.modules:
        with _no_user_config():
            import ezdxf  # noqa: F401
    return sys.modules["ezdxf"]


def export_dxf(geom: JointGeometry, path: Path) -> None:
    """Unrolled cut pattern, mm: x along the circumference of the outer surface from the seam,
    y along the tube axis (0 = joint mid-plane). Closed part outlines on layer CUT; the two
    seam edges (x = 0 and x = pi D, joined by the rotary axis, not cut) also on layer SEAM."""
    ezdxf = _ezdxf()
    doc = ezdxf.new("R2010", setup=False)
    doc.units = ezdxf.units.MM
    doc.header["$MEASUREMENT"] = 1
    doc.layers.add("CUT", color=1)
    doc.layers.add("SEAM", color=8, linetype="CONTINUOUS")
    msp = doc.modelspace()
    u0 = geom.r_outer * SEAM
    for poly in geom.outline():
        msp.add_lwpolyline([(float(u - u0), float(z)) for u, z in poly], close=True,
                           dxfattribs={"layer": "CUT"})
    c = 2 * math.pi * geom.r_outer
    for x in (0.0, c):
        msp.add_line((x, -geom.z_far), (x, geom.z_far), dxfattribs={"layer": "SEAM"})
    doc.saveas(path)


def export_svg(geom: JointGeometry, path: Path) -> None:
    """The same pattern as an SVG drawing in mm (y up = tube axis toward the distal link)."""
    u0, c, zf = geom.r_outer * SEAM, 2 * math.pi * geom.r_outer, geom.z_far
    paths = []
    for poly in geom.outline():
        d = " ".join(f"{'M' if i == 0 else 'L'}{u - u0:.4f},{-z:.4f}" for i, (u, z) in
                     enumerate(poly))
        paths.append(f'<path d="{d} Z" fill="none" stroke="red" stroke-width="0.05"/>')
    seam = "".join(f'<line x1="{x:.4f}" y1="{-zf:.4f}" x2="{x:.4f}" y2="{zf:.4f}" '
                   'stroke="grey" stroke-width="0.05" stroke-dasharray="0.5,0.5"/>'
                   for x in (0.0, c))
    w, h = c + 2, 2 * zf + 2
    path.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" '
                    f'height="{h:.3f}mm" viewBox="-1 {-zf - 1:.4f} {w:.4f} {h:.4f}">'
                    f'{"".join(paths)}{seam}</svg>\n')


def export_json(obj: dict[str, Any], path: Path) -> None:
    path.write_text(json.dumps(obj, indent=2) + "\n")
