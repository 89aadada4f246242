"""Strict, safe reading of robot descriptions (docs/description.md, "Reading rules").

The YAML is read strictly (ujtool.io.yamlio): duplicate keys, anchors, non-UTF-8 bytes, deep
nesting and oversized files are one-line errors; numbers are YAML 1.2. The description is
then held to finite numbers in documented ranges, bounded sizes and geometry the model can
solve. Values written back into a description keep its line endings and refuse files the
strict reader refuses.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

import ujtool
from ujtool.cli import app
from ujtool.errors import MAX_SHOWN, DescriptionError, YamlError, shorten, show
from ujtool.io import yamlio
from ujtool.io.description import BAUDRATES, MAX_LINKS, MAX_TENDONS
from ujtool.io.description_text import dump_description, update_description_text

ROOT = Path(__file__).resolve().parents[2]
PROTOTYPE = (ROOT / "designs" / "ujtdcr-170.yaml").read_text()

# One helical tendon and one servo; line numbers below refer to this text.
ROBOT = """\
name: r
tube: {outer_diameter: 15.0, inner_diameter: 9.0}
joint:
  bend_limit: 25.0
  half_gap: 1.5
links: {count: 10, length: 17.0}
tendons:
  - {name: p0, routing: helical, radius: 6.0}
  - {name: h1, routing: helical, radius: 6.0, azimuth: 90.0, twist: 36.0}
model: {friction: 0.0, stretch: 0.0, effects: {}}
actuators:
  port: /dev/ttyUSB0
  baudrate: 57600
  servos:
    - {tendon: p0, id: 1, spool_radius: 5.0}
"""


def _file(tmp_path: Path, text: str, name: str = "robot.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(tmp_path: Path, text: str) -> str:
    path = _file(tmp_path, text)
    with pytest.raises(DescriptionError) as info:
        ujtool.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: "), message
    assert "\n" not in message and len(message) < 2 * MAX_SHOWN + 300, message
    return message.removeprefix(f"{path}: ")


def _cli_error(path: Path) -> str:
    result = CliRunner().invoke(app, ["estimate", str(path), "--tendon", "p0=1"])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def test_the_reference_text_is_valid(tmp_path):
    robot = ujtool.load(_file(tmp_path, ROBOT))
    assert robot.n_joints == 10 and robot.actuators is not None


# -- the YAML itself ---------------------------------------------------------------------------

def test_a_duplicate_key_names_its_path_and_both_lines(tmp_path):
    text = ROBOT.replace("  half_gap: 1.5\n", "  half_gap: 1.5\n  half_gap: 2.0\n")
    message = _error(tmp_path, text)
    assert message.startswith("joint.half_gap: duplicate key"), message
    assert "line 5" in message and "line 6" in message


def test_a_duplicate_key_inside_a_list_item_is_found_too(tmp_path):
    text = ROBOT.replace("radius: 6.0, azimuth: 90.0", "radius: 6.0, radius: 5.0, azimuth: 90.0")
    assert _error(tmp_path, text).startswith("tendons[1].radius: duplicate key")


def test_a_duplicate_key_is_a_one_line_cli_error(tmp_path):
    path = _file(tmp_path, PROTOTYPE.replace("  count: 10\n", "  count: 10\n  count: 12\n"))
    assert "links.count: duplicate key" in _cli_error(path)


def test_anchors_and_aliases_are_refused_at_once(tmp_path):
    # A "billion laughs": nine levels of nine aliases each (a plain loader builds 9**9 items).
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for i in range(1, 10):
        refs = ", ".join([f"*a{i - 1}"] * 9)
        lines.append(f"a{i}: &a{i} [{refs}]")
    path = _file(tmp_path, "\n".join(lines) + "\n")
    start = time.monotonic()
    with pytest.raises(YamlError, match=r"a0: anchor &a0 is not allowed.*\(line 1\)"):
        ujtool.load(path)
    assert time.monotonic() - start < 1.0
    with pytest.raises(YamlError, match="alias \\*x is not allowed"):
        yamlio.load_yaml_text("a: [1]\nb: *x\n", "f.yaml")


def test_yaml_1_2_numbers_and_plain_values():
    data = yamlio.load_yaml_text("a: 1e12\nb: 1e-9\nc: -2E+3\nd: 0o17\ne: 010\nf: yes\n"
                                 "g: off\nh: 2024-05-01\ni: ~\nj: true\nk: '1e3'\n", "f.yaml")
    assert data == {"a": 1e12, "b": 1e-9, "c": -2000.0, "d": 15, "e": 10, "f": "yes",
                    "g": "off", "h": "2024-05-01", "i": None, "j": True, "k": "1e3"}
    assert type(data["a"]) is float and type(data["d"]) is int


def test_a_description_in_exponent_notation_loads(tmp_path):
    robot = ujtool.load(_file(tmp_path, ROBOT.replace("stretch: 0.0", "stretch: 1e3")))
    assert robot.model.stretch == 1000.0


def test_only_plain_python_comes_back():
    data = yamlio.load_yaml_text(PROTOTYPE, "p.yaml")
    todo = [data]
    while todo:
        node = todo.pop()
        assert type(node) in (dict, list, str, int, float, bool, type(None)), type(node)
        if isinstance(node, dict):
            assert all(type(k) is str for k in node)
            todo.extend(node.values())
        elif isinstance(node, list):
            todo.extend(node)


@pytest.mark.parametrize("text,words", [
    ("a: !!python/object/apply:os.system [ls]\n", "tag !!python/object/apply:os.system is not"),
    ("a: !!binary aGk=\n", "tag !!binary is not allowed"),
    ("a: !custom 3\n", "tag !custom is not allowed"),
    ("<<: {a: 1}\n", "merge keys (<<) are not allowed"),
    ("a: 1\n---\nb: 2\n", "line 2: a second YAML document"),
    ("a: [1,\n", "line 2: not valid YAML"),
    ("a: 1\x07\n", "line 1: not valid YAML (character U+0007"),
    ("? [a, b]\n: 1\n", "a mapping or list used as a key"),
])
def test_yaml_beyond_plain_data_is_refused(text, words):
    with pytest.raises(YamlError) as info:
        yamlio.load_yaml_text(text, "f.yaml")
    assert words in str(info.value) and "\n" not in str(info.value)


def test_non_utf8_bytes_name_the_byte_offset(tmp_path):
    path = tmp_path / "robot.yaml"
    data = ROBOT.encode().replace(b"name: r", b"name: r\xe9sum\xe9")
    path.write_bytes(data)
    with pytest.raises(YamlError) as info:
        ujtool.load(path)
    offset = data.index(b"\xe9")
    assert str(info.value) == (f"{path}: not UTF-8 text: byte {offset} (line 1) is 0xe9; save "
                               "the file as UTF-8")
    assert "not UTF-8 text: byte" in _cli_error(path)


def test_deep_nesting_is_a_one_line_error(tmp_path):
    path = _file(tmp_path, "name: " + "[" * 50_000 + "]" * 50_000 + "\n")
    start = time.monotonic()
    assert "nested deeper than 32 levels" in _cli_error(path)
    assert time.monotonic() - start < 5.0


def test_a_file_larger_than_the_limit_is_refused_by_its_size(tmp_path):
    path = tmp_path / "robot.yaml"
    with open(path, "wb") as f:  # 50 MB of comment after a valid start
        f.write(ROBOT.encode())
        f.truncate(50 * 2**20)
    start = time.monotonic()
    with pytest.raises(YamlError, match=r"file is 52,428,800 bytes, larger than the "
                                        r"1,048,576 bytes \(1 MiB\)"):
        ujtool.load(path)
    assert time.monotonic() - start < 0.5
    assert "larger than the 1,048,576 bytes" in _cli_error(path)
    just_over = _file(tmp_path, ROBOT + "#" * (yamlio.MAX_BYTES - len(ROBOT) + 1) + "\n")
    with pytest.raises(YamlError, match="larger than"):
        ujtool.load(just_over)


def test_errors_never_echo_more_than_a_short_part_of_a_value(tmp_path):
    long = "x" * 100_000
    message = _error(tmp_path, ROBOT.replace("name: p0,", f"name: {long},"))
    assert message.startswith("tendons[0].name: must match") and "\u2026" in message
    assert len(message) < MAX_SHOWN + 200
    message = _error(tmp_path, ROBOT.replace("bend_limit: 25.0", f"{long[:1000]}: 25.0"))
    assert "\u2026" in message and len(message) < 2 * MAX_SHOWN + 100
    assert len(show(list(range(10**6)))) <= MAX_SHOWN and len(shorten(long)) == MAX_SHOWN
    assert shorten("a\nb") == "a\\nb"


# -- the values ---------------------------------------------------------------------------------

@pytest.mark.parametrize("old,new,key", [
    ("friction: 0.0", "friction: .nan", "model.friction"),
    ("stretch: 0.0", "stretch: .inf", "model.stretch"),
    ("radius: 6.0}", "radius: 1e400}", "tendons[0].radius"),
    ("length: 17.0", "length: -.inf", "links.length"),
    ("spool_radius: 5.0", "spool_radius: .nan", "actuators.servos[0].spool_radius"),
    ("effects: {}", "effects: {dead_band: {p0: .nan}}", "model.effects.dead_band.p0"),
    ("effects: {}", "effects: {gravity: {wx: .inf}}", "model.effects.gravity.wx"),
])
def test_non_finite_numbers_are_refused_where_they_stand(tmp_path, old, new, key):
    message = _error(tmp_path, ROBOT.replace(old, new, 1))
    assert message.startswith(f"{key}: expected a finite number"), message
    assert "(line " in message


def test_nan_effects_are_a_cli_error_not_an_unconverged_estimate(tmp_path):
    path = _file(tmp_path, PROTOTYPE.replace("effects: {}", "effects: {dead_band: {p0: .nan}}"))
    assert "model.effects.dead_band.p0: expected a finite number" in _cli_error(path)


@pytest.mark.parametrize("old,new,key,words", [
    ("actuators:", "sensor: {position: [1e300, 0, 0]}\nactuators:", "sensor.position[0]",
     "must be greater than or equal to -10000 and at most 10000 mm, got 1e+300"),
    ("actuators:", "sensor: {rotation: [0, 0, 7200]}\nactuators:", "sensor.rotation[2]",
     "at most 360 deg"),
    ("radius: 6.0}", "radius: 6.0, twist: 1e9}", "tendons[0].twist", "at most 360 deg"),
    ("friction: 0.0", "friction: 50", "model.friction", "at most 10"),
    ("effects: {}", "effects: {backlash: {width: 1e6}}", "model.effects.backlash.width",
     "must be greater than or equal to 0 and at most 100 mm"),
    ("effects: {}", "effects: {dead_band: {p0: -1}}", "model.effects.dead_band.p0",
     "greater than or equal to 0"),
    ("effects: {}", "effects: {link_length: {e: -0.9}}", "model.effects.link_length.e",
     "at most 0.5"),
    ("id: 1,", "id: 1, zero: 99999999999,", "actuators.servos[0].zero", "ticks"),
])
def test_absurd_magnitudes_are_refused_naming_the_range(tmp_path, old, new, key, words):
    message = _error(tmp_path, ROBOT.replace(old, new, 1))
    assert message.startswith(f"{key}: ") and words in message, message


@pytest.mark.parametrize("old,new,key", [
    ("half_gap: 1.5", "half_gap: 0", "joint.half_gap"),
    ("half_gap: 1.5", "half_gap: 0.0", "joint.half_gap"),
    ("outer_diameter: 15.0", "outer_diameter: 0", "tube.outer_diameter"),
    ("spool_radius: 5.0", "spool_radius: 0", "actuators.servos[0].spool_radius"),
])
def test_zero_lengths_that_make_the_model_singular_are_refused(tmp_path, old, new, key):
    message = _error(tmp_path, ROBOT.replace(old, new, 1))
    assert message.startswith(f"{key}: must be greater than 0"), message


def test_a_zero_half_gap_is_a_one_line_cli_error(tmp_path):
    path = _file(tmp_path, PROTOTYPE.replace("half_gap: 1.5 ", "half_gap: 0   "))
    assert "joint.half_gap: must be greater than 0" in _cli_error(path)


WAYPOINT = ROBOT.replace(
    "  - {name: p0, routing: helical, radius: 6.0}\n",
    "  - name: p0\n    routing: waypoints\n    base: [6, 0, -1.5]\n"
    "    links: [[[6, 0, 1.5], [6, 0, 15.5]], [[6, 0, 1.5], [6, 0, 15.5]]]\n"
    "    end_link: 2\n")


def test_a_waypoint_tendon_loads(tmp_path):
    robot = ujtool.load(_file(tmp_path, WAYPOINT))
    assert int(robot.to_model().end_links[0]) == 2


@pytest.mark.parametrize("old,new,key", [
    ("base: [6, 0, -1.5]", "base: [6, 0, 1.5]", "tendons[0].links[0][0]"),  # on link 0's point
    ("[[6, 0, 1.5], [6, 0, 15.5]], [[6, 0, 1.5]", "[[6, 0, 1.5], [6, 0, 1.5]], [[6, 0, 1.5]",
     "tendons[0].links[0][1]"),
    ("[6, 0, 15.5]], [[6, 0, 1.5]", "[6, 0, 15.5]], [[6, 0, -1.5]", "tendons[0].links[1][0]"),
])
def test_coincident_consecutive_way_points_are_refused(tmp_path, old, new, key):
    message = _error(tmp_path, WAYPOINT.replace(old, new, 1))
    assert message.startswith(f"{key}: way point coincides with"), message


def test_a_waypoint_tendon_through_every_joint_centre_is_refused(tmp_path):
    text = WAYPOINT.replace("6, 0, ", "0, 0, ")
    assert "no lever arm" in _error(tmp_path, text)


def test_sizes_are_refused_before_anything_is_allocated(tmp_path):
    start = time.monotonic()
    message = _error(tmp_path, ROBOT.replace("count: 10", "count: 100000000"))
    assert message.startswith("links.count: must be greater than or equal to 1 and at most "
                              f"{MAX_LINKS}"), message
    assert time.monotonic() - start < 1.0
    lengths = ", ".join(["17.0"] * (MAX_LINKS + 1))
    message = _error(tmp_path, ROBOT.replace("{count: 10, length: 17.0}",
                                             f"{{lengths: [{lengths}]}}"))
    assert message.startswith(f"links.lengths: too many entries: at most {MAX_LINKS}"), message
    many = "".join(f"  - {{name: t{i}, routing: helical, radius: 6.0}}\n"
                   for i in range(MAX_TENDONS + 1))
    message = _error(tmp_path, ROBOT.replace("  - {name: p0, routing: helical, radius: 6.0}\n",
                                             many))
    assert message.startswith(f"tendons: too many entries: at most {MAX_TENDONS}"), message


def test_the_baudrate_is_a_dynamixel_one(tmp_path):
    message = _error(tmp_path, ROBOT.replace("baudrate: 57600", "baudrate: 12345"))
    assert message.startswith("actuators.baudrate: must be one of the Dynamixel baud rates "
                              "9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, "
                              "4500000, got 12345"), message
    for rate in BAUDRATES:
        ujtool.load(_file(tmp_path, ROBOT.replace("baudrate: 57600", f"baudrate: {rate}")))


@pytest.mark.parametrize("servos,key,words", [
    ("{tendon: p0, id: 1, spool_radius: 5.0}, {tendon: p0, id: 2, spool_radius: 5.0}",
     "actuators.servos[1].tendon", "tendon 'p0' already has a servo (actuators.servos[0])"),
    ("{tendon: p0, id: 1, spool_radius: 5.0}, {tendon: h1, id: 1, spool_radius: 5.0}",
     "actuators.servos[1].id", "duplicate servo id 1"),
    ("{tendon: q9, id: 1, spool_radius: 5.0}", "actuators.servos[0].tendon",
     "no tendon named 'q9'; tendons: p0, h1"),
])
def test_servos_and_tendons_pair_one_to_one(tmp_path, servos, key, words):
    text = ROBOT.replace("    - {tendon: p0, id: 1, spool_radius: 5.0}\n", f"    [{servos}]\n")
    text = text.replace("  servos:\n    [", "  servos: [")
    message = _error(tmp_path, text)
    assert message.startswith(f"{key}: ") and words in message, message


@pytest.mark.parametrize("zero_file", ["../../x.yaml", "../robot.yaml", "/etc/zeros.yaml",
                                       "robot.yaml", ".", "sub/../../x.yaml"])
def test_the_zero_file_must_stay_inside_the_description_folder(tmp_path, zero_file):
    folder = tmp_path / "robots"
    folder.mkdir()
    text = ROBOT.replace("  baudrate: 57600\n", f"  baudrate: 57600\n  zero_file: {zero_file}\n")
    path = _file(folder, text)
    with pytest.raises(DescriptionError) as info:
        ujtool.load(path)
    assert str(info.value).startswith(f"{path}: actuators.zero_file: must name a file"), info.value


def test_a_zero_file_inside_the_folder_is_fine(tmp_path):
    for name in ("zeros.yaml", "zeros/p.yaml", str(tmp_path / "zeros.yaml")):
        text = ROBOT.replace("  baudrate: 57600\n", f"  baudrate: 57600\n  zero_file: {name}\n")
        robot = ujtool.load(_file(tmp_path, text))
        assert robot.actuators is not None and robot.actuators.zero_file == name


def test_a_zero_file_symlinked_out_of_the_folder_is_refused(tmp_path):
    folder = tmp_path / "robots"
    folder.mkdir()
    (folder / "zeros.yaml").symlink_to(tmp_path / "elsewhere.yaml")
    text = ROBOT.replace("  baudrate: 57600\n", "  baudrate: 57600\n  zero_file: zeros.yaml\n")
    with pytest.raises(DescriptionError, match="actuators.zero_file: must name a file inside"):
        ujtool.load(_file(folder, text))


def test_a_misspelt_key_is_reported_before_the_missing_one_with_a_suggestion(tmp_path):
    message = _error(tmp_path, ROBOT.replace("bend_limit:", "bend_limt:"))
    assert message == ("joint.bend_limt: unknown key (did you mean 'bend_limit'?); valid keys "
                       "here: bend_limit, half_gap (line 4)"), message


def test_an_unknown_key_in_a_waypoint_tendon_lists_the_waypoint_keys(tmp_path):
    message = _error(tmp_path, WAYPOINT.replace("    base:", "    bse:"))
    assert message.startswith("tendons[0].bse: unknown key (did you mean 'base'?); valid keys "
                              "here: name, routing, base, links, end_link"), message


def test_misspelt_effects_are_suggested_too(tmp_path):
    message = _error(tmp_path, ROBOT.replace("effects: {}", "effects: {gravty: {wx: 0}}"))
    assert message.startswith("model.effects.gravty: unknown effect; did you mean 'gravity'?")


def test_keys_must_be_names(tmp_path):
    message = _error(tmp_path, ROBOT.replace("  bend_limit: 25.0\n", "  bend_limit: 25.0\n"
                                                                      "  true: 1\n"))
    assert message.startswith("joint.True: a key must be a name (text)") and "(line 5)" in message


def test_errors_give_the_line_of_the_key(tmp_path):
    assert _error(tmp_path, ROBOT.replace("half_gap: 1.5", "half_gap: -1")).endswith("(line 5)")
    assert _error(tmp_path, ROBOT.replace("radius: 6.0, azimuth", "radius: 9.0, azimuth")
                  ).endswith("(line 9)")


# -- writing values back ------------------------------------------------------------------------

def test_crlf_line_endings_are_kept_when_values_are_written_back():
    text = PROTOTYPE.replace("\n", "\r\n")
    out = update_description_text(text, {
        "model.friction": 0.12,                            # replaced in place
        "actuators.servos.0.zero": 1234,                   # added to a flow mapping
        "actuators.zero_file": "zeros.yaml",               # added to a block mapping
        "manufacturing.kerf": 0.04,                        # a new top-level block
    })
    assert out.count("\n") == out.count("\r\n") == text.count("\r\n") + 2
    robot = ujtool.parse_description(yamlio.load_yaml_text(out, "out"))
    assert robot.model.friction == 0.12 and robot.manufacturing.kerf == 0.04
    assert robot.actuators is not None and robot.actuators.servos[0].zero == 1234
    assert out.startswith(text.split("model:")[0])  # untouched lines byte for byte


def test_values_are_not_written_into_a_text_with_duplicate_keys():
    text = PROTOTYPE.replace("  friction: 0.0 ", "  friction: 0.5\n  friction: 0.0 ")
    with pytest.raises(YamlError, match=r"model\.friction: duplicate key: first at line 32, "
                                        r"again at line 33"):
        update_description_text(text, {"model.friction": 0.12}, source="robot.yaml")


def test_a_key_added_after_a_block_mapping_stays_in_its_parent():
    text = PROTOTYPE.replace(
        "  stretch: 0.0              # tendon compliance, mm^2 (elongation = stretch x tension "
        "scale)\n", "").replace("  effects: {}               # filled in by `ujtool diagnose`",
                                "  effects:\n    backlash:\n      width: 0.1")
    out = update_description_text(text, {"model.stretch": 0.3})
    data = yamlio.load_yaml_text(out, "out")
    assert data["model"]["stretch"] == 0.3 and data["model"]["effects"] == {
        "backlash": {"width": 0.1}}
    assert "sensor" in data and "stretch" not in data["sensor"]


def test_a_block_value_replaced_keeps_the_next_key():
    text = PROTOTYPE.replace("  effects: {}               # filled in by `ujtool diagnose`",
                             "  effects:\n    backlash:\n      width: 0.1")
    out = update_description_text(text, {"model.effects": {"dead_band": {"p0": 0.5}}})
    data = yamlio.load_yaml_text(out, "out")
    assert data["model"]["effects"] == {"dead_band": {"p0": 0.5}}
    assert data["sensor"]["arc_offset"] == 0.0


def test_a_key_without_a_value_gets_one():
    text = PROTOTYPE.replace("  effects: {}  ", "  effects:     ")
    out = update_description_text(text, {"model.effects": {"backlash": {"width": 0.2}}})
    assert yamlio.load_yaml_text(out, "out")["model"]["effects"] == {"backlash": {"width": 0.2}}


def test_text_that_yaml_1_2_reads_as_a_number_is_quoted():
    out = update_description_text(PROTOTYPE, {"actuators.port": "1e5", "name": "0o17"})
    data = yamlio.load_yaml_text(out, "out")
    assert data["actuators"]["port"] == "1e5" and data["name"] == "0o17"
    robot = ujtool.parse_description(data).model_copy(update={"name": "1e5"})
    assert yamlio.load_yaml_text(dump_description(robot), "dump")["name"] == "1e5"


def test_the_written_text_is_validated_with_line_numbers():
    with pytest.raises(DescriptionError, match=r"model\.friction: expected a finite number.*"
                                               r"\(line 32\)"):
        update_description_text(PROTOTYPE, {"model.friction": math.nan}, source="out.yaml")
