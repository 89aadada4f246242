"""Bad designs: each check fails with one line naming the key, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from ujtool.cli import app

BUILDABLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "ujtdcr-170-buildable.yaml"


def _variant(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(BUILDABLE.read_text())
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _tendon(data, i, **kw):
    data["tendons"][i].update(kw)


CASES = {
    "inner >= outer": (lambda d: d["tube"].update(inner_diameter=15.0), "tube.inner_diameter"),
    "channel through outer wall": (lambda d: _tendon(d, 0, radius=7.2), "tendons[0]"),
    "channel through inner wall": (lambda d: _tendon(d, 1, radius=4.8), "tendons[1]"),
    "channels intersect": (lambda d: _tendon(d, 2, azimuth=20.0, twist=5.0), "tendons[2]"),
    "channel cuts a pivot": (lambda d: _tendon(d, 1, azimuth=85.0, twist=0.0), "tendons[1]"),
    "web below minimum": (lambda d: d.setdefault("manufacturing", {}).update(socket_web=0.2),
                          "manufacturing.socket_web"),
    "bend limit not realizable": (lambda d: d["joint"].update(bend_limit=60.0),
                                  "joint.bend_limit"),
    "slot below kerf": (lambda d: d.setdefault("manufacturing", {}).update(
        neck_width=0.01, kerf=0.5, pivot_clearance=0.001), "manufacturing.neck_width"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_design_is_one_line_exit_2_nothing_written(tmp_path, case):
    edit, key = CASES[case]
    out = tmp_path / "parts"
    result = CliRunner().invoke(app, ["design", "parts", str(_variant(tmp_path, edit)),
                                      "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def test_good_design_writes_every_file(tmp_path):
    out = tmp_path / "parts"
    result = CliRunner().invoke(app, ["design", "parts", str(BUILDABLE), "--out", str(out),
                                      "--tendon", "p0=2"])
    assert result.exit_code == 0, result.output
    names = {p.name for p in out.iterdir()}
    assert {"joint.stl", "joint.3mf", "joint.dxf", "joint.svg", "base.stl", "assembly.stl",
            "assembly.png", "design.json", "link_01.stl"} <= names
    import json
    import zipfile

    info = json.loads((out / "design.json").read_text())
    assert info["min_web_mm"] >= 0.25 and info["min_wall_mm"] >= 0.4
    with zipfile.ZipFile(out / "joint.3mf") as z:
        assert "3D/3dmodel.model" in z.namelist()
