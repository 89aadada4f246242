"""Bad designs: each check fails with one line naming the key, exit 2, nothing written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from tests.support.design import (
    PROTOTYPE,
    bore_routed,
    crossing_clearance_through_the_chain,
    with_tendon,
)
from ujtool.cli import app
from ujtool.design.checks import check_design
from ujtool.design.joint import JointGeometry
from ujtool.design.links import link_specs
from ujtool.errors import DescriptionError

FAB = PROTOTYPE.parent / "ujtdcr-170-fab.yaml"


def _variant(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(PROTOTYPE.read_text())
    data["joint"]["half_gap"] = 5.25  # what its 25 deg joints need (the file says 1.5)
    edit(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _man(**kw):
    return lambda d: d.setdefault("manufacturing", {}).update(kw)


# checks that a description file can reach (its tendons lie in the tube wall)
CLI_CASES = {
    "inner >= outer": (lambda d: d["tube"].update(inner_diameter=15.0), "tube.inner_diameter"),
    "half_gap below the relief's need": (lambda d: d["joint"].update(half_gap=1.5),
                                         "joint.half_gap: 1.5 mm is too small"),
    "half_gap leaves no link body": (lambda d: d["joint"].update(half_gap=8.3),
                                     "joint.half_gap: 8.3 mm leaves links"),
    "tendon without a passage": (lambda d: None, "tendons[0]: tendon p0 crosses joint 1"),
    "web below minimum": (_man(min_web=1.2), "manufacturing.socket_web"),
    "bend limit not realizable": (lambda d: d["joint"].update(bend_limit=60.0),
                                  "joint.bend_limit"),
    "pivots too big for the bore": (lambda d: d["tube"].update(outer_diameter=12.0,
                                                                inner_diameter=6.0),
                                    "manufacturing.pivot_radius: 1.2 mm pivots"),
    "links too short even straight": (lambda d: (d["links"].update(length=4.0),
                                                 d["joint"].update(half_gap=1.0)),
                                      "links: links of 4 mm are too short"),
    "slot below kerf": (_man(kerf=3.0),
                        "manufacturing.neck_width"),
    "link bore wider than the tube's": (_man(link_inner_diameter=10.0),
                                        "manufacturing.link_inner_diameter"),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_bad_design_is_one_line_exit_2_nothing_written(tmp_path, case):
    edit, expected = CLI_CASES[case]
    out = tmp_path / "parts"
    result = CliRunner().invoke(app, ["design", "parts", str(_variant(tmp_path, edit)),
                                      "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and expected in lines[0] and "Traceback" not in result.output
    assert not out.exists()


def _check(robot) -> None:
    g = JointGeometry.from_robot(robot)
    check_design(robot, g, link_specs(robot, g), "bad.yaml")


# checks on the channels of a routing that passes the joints (see tests/support/design.py)
API_CASES = {
    "crossing against the bore": (dict(i=0, radius=4.2), "tendons[0]: tendon p0 crosses joint "
                                  "1 at radius 4.20 mm"),
    "channel through the links' inner wall": (dict(i=1, radius=3.5),
                                              "tendons[1]: the channel of tendon h1 in base "
                                              "leaves 0.100 mm to the link's bore"),
    "channels intersect": (dict(i=2, azimuth=15.0, twist=12.0),
                           "tendons[2]: the channel of tendon h2 comes within "
                           "0.244 mm of the channel of p0"),
}


@pytest.mark.parametrize("case", list(API_CASES))
def test_bad_channel_is_named(case):
    update, expected = API_CASES[case]
    robot = with_tendon(bore_routed(), update.pop("i"), **update)
    with pytest.raises(DescriptionError, match=re.escape(expected)):
        _check(robot)


@pytest.mark.slow
def test_good_design_writes_every_file(tmp_path):
    import json
    import zipfile

    from ujtool.design.parts_output import write_parts

    out = tmp_path / "parts"
    robot = bore_routed()
    write_parts(robot, out, "bore-routed prototype")
    names = {p.name for p in out.iterdir()}
    assert {"joint.stl", "joint.3mf", "joint.dxf", "joint.svg", "base.stl", "assembly.stl",
            "assembly.png", "design.json", "link_01.stl"} <= names
    info = json.loads((out / "design.json").read_text())
    assert info["min_web_mm"] >= 0.25 and info["min_wall_mm"] >= 0.4
    assert info["joint"]["half_gap_mm"] == info["joint"]["link_face_mm"] == 5.25
    assert info["tendon_passage_clearance_mm"] >= 0.05
    with zipfile.ZipFile(out / "joint.3mf") as z:
        assert "3D/3dmodel.model" in z.namelist()


# -- tendon crossings at bent poses ----------------------------------------------------------

def test_bent_crossings_are_clear_up_to_the_reported_bend_and_touch_just_past_it():
    import math

    from ujtool.design.crossings import passage_clear_bend

    robot = bore_routed()  # tendons at 4.0 mm in a 4.5 mm bore: they touch early
    geom = JointGeometry.from_robot(robot)
    clear, contact = passage_clear_bend(robot, geom)
    signs = [(1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1)]
    assert contact is not None and 0 < clear < geom.realized_bend_limit()
    assert all(crossing_clearance_through_the_chain(robot, geom, sa * clear, sb * clear)
               >= -1e-6 for sa, sb in signs)
    past = clear + math.radians(0.25)
    assert min(crossing_clearance_through_the_chain(robot, geom, sa * past, sb * past)
               for sa, sb in signs) < 0


def test_tendons_nearer_the_axis_stay_clear_longer_and_near_it_throughout():
    import math

    from ujtool.design.crossings import passage_clear_bend

    def at(radius):
        robot = bore_routed()
        robot = robot.model_copy(update={"tendons": [
            t.model_copy(update={"radius": radius}) for t in robot.tendons]})
        return passage_clear_bend(robot, JointGeometry.from_robot(robot))

    clears = [at(r)[0] for r in (4.0, 3.5, 3.0)]
    assert clears[0] < clears[1] < clears[2]
    clear, contact = at(1.5)
    assert contact is None
    assert math.degrees(clear) == pytest.approx(25.0, abs=0.01)


@pytest.mark.slow
def test_design_json_and_the_command_report_where_tendons_touch(tmp_path):
    import json

    from ujtool.design.parts_output import write_parts

    out = tmp_path / "parts"
    _, notes = write_parts(bore_routed(), out, "bore-routed prototype")
    info = json.loads((out / "design.json").read_text())
    assert 0 < info["tendon_passage_clear_to_deg"] < 25
    assert info["first_tendon_contact"]["tendon"] in {"p0", "h1", "h2"}
    assert info["notes"] == notes and any("module bore" in n for n in notes)


@pytest.mark.parametrize("which", ["bore", "outside"])
def test_crossing_clearance_at_any_pose_matches_the_chain(which):
    import numpy as np

    from ujtool.design.crossings import crossing_clearance

    robot = bore_routed() if which == "bore" else ujtool.load(FAB)
    geom = JointGeometry.from_robot(robot)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = rng.uniform(-1, 1, 2 * robot.n_joints) * geom.realized_bend_limit()
        spare, name, joint = crossing_clearance(robot, q, geom)
        assert spare == pytest.approx(crossing_clearance_through_the_chain(robot, geom, q),
                                      abs=1e-9)


@pytest.mark.slow
def test_a_posed_assembly_reports_its_crossings(tmp_path):
    import json

    import numpy as np

    from ujtool.design.parts_output import write_parts

    robot = bore_routed()
    geom = JointGeometry.from_robot(robot)
    for degrees, touches in ((0.0, False), (8.0, True)):
        q = np.radians(np.tile([degrees, -degrees], robot.n_joints))
        out = tmp_path / f"posed{degrees:g}"
        _, notes = write_parts(robot, out, "bore-routed prototype", joint_angles=q)
        pose = json.loads((out / "design.json").read_text())["pose"]
        spare = crossing_clearance_through_the_chain(robot, geom, q)
        assert pose["tendon_crossing_clearance_mm"] == pytest.approx(spare, abs=1e-4)
        assert (pose["tendon_crossing_clearance_mm"] < 0) == touches
        assert any("assembly's pose" in n for n in notes) == touches
