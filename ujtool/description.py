"""The robot description: one YAML file shared by every subcommand (SPEC section 1).

Typed, frozen objects validated with pydantic (unknown keys are errors); every error
names the file, the dotted key path and what would be valid. ``Robot.to_model()`` turns
a description into the plain arrays the model core works on (radians inside).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from .errors import DescriptionError

#: Effect names of SPEC section 5 (the discrepancy library may know more).
SPEC_EFFECTS = (
    "friction", "stretch", "sensor_pose", "gravity", "payload",
    "dead_band", "backlash", "stiffness_gradient", "link_length",
)
TENDON_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: Parameters of each model.effects entry (README "The discrepancy library"); dead_band
#: takes one value per tendon name; the base ones live in model/sensor keys.
EFFECT_KEYS: dict[str, tuple[str, ...]] = {
    "gravity": ("wx", "wy", "wz"), "payload": ("px", "py", "pz"), "dead_band": (),
    "backlash": ("width",), "stiffness_gradient": ("g",), "link_length": ("e",),
    "friction": ("mu",), "stretch": ("c",), "sensor_pose": (),
}


def _number(value: Any) -> Any:
    # YAML gives int or float for numbers; a quoted '3' or a bool is a user mistake.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return float(value)


def _integer(value: Any) -> Any:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"expected a whole number, got {value!r}")
    return value


Num = Annotated[float, BeforeValidator(_number)]
Int = Annotated[int, BeforeValidator(_integer)]
Vec3 = tuple[Num, Num, Num]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Tube(_Strict):
    """Stock tube the universal joints are laser-cut from (mm)."""

    outer_diameter: Annotated[Num, Field(gt=0)]
    inner_diameter: Annotated[Num, Field(gt=0)]


class Joint(_Strict):
    """Universal joint: per-axis bend limit (deg) and centre-to-link-face distance (mm)."""

    bend_limit: Annotated[Num, Field(gt=0, lt=90)]
    half_gap: Annotated[Num, Field(ge=0)]


class Links(_Strict):
    """Either ``count`` + ``length`` or ``lengths`` (mm, joint centre to next joint centre)."""

    count: Annotated[Int, Field(ge=1)] | None = None
    length: Annotated[Num, Field(gt=0)] | None = None
    lengths: list[Annotated[Num, Field(gt=0)]] | None = None


class HelicalTendon(_Strict):
    """Tendon at constant radius whose azimuth advances by ``twist`` per link (0: parallel)."""

    name: str
    routing: Literal["helical"]
    radius: Annotated[Num, Field(gt=0)]
    azimuth: Num = 0.0
    twist: Num = 0.0
    end_link: Annotated[Int, Field(ge=1)] | None = None


class WaypointTendon(_Strict):
    """Tendon through explicit way points: base point, then (proximal, distal) per link."""

    name: str
    routing: Literal["waypoints"]
    base: Vec3
    links: list[tuple[Vec3, Vec3]]
    end_link: Annotated[Int, Field(ge=1)] | None = None


Tendon = Annotated[HelicalTendon | WaypointTendon, Field(discriminator="routing")]


class ModelParams(_Strict):
    """Parameters of the shape model (SPEC 3): Capstan mu, stretch (mm^2), added effects."""

    friction: Annotated[Num, Field(ge=0)] = 0.0
    stretch: Annotated[Num, Field(ge=0)] = 0.0
    effects: dict[str, dict[str, Any]] = Field(default_factory=dict)


class Sensor(_Strict):
    """FBG registration: sensor frame -> base frame (mm, deg extrinsic x-y-z), arc offset (mm)."""

    position: Vec3 = (0.0, 0.0, 0.0)
    rotation: Vec3 = (0.0, 0.0, 0.0)
    arc_offset: Num = 0.0


class Manufacturing(_Strict):
    """Project extension (documented in the README): laser and printing constraints for `design`."""

    kerf: Annotated[Num, Field(gt=0)] = 0.03
    min_web: Annotated[Num, Field(gt=0)] = 0.25
    tendon_channel_diameter: Annotated[Num, Field(gt=0)] = 0.8
    min_wall: Annotated[Num, Field(gt=0)] = 0.4
    joint_density: Annotated[Num, Field(gt=0)] = 7.9
    link_density: Annotated[Num, Field(gt=0)] = 1.2
    # Joint geometry of `design parts` (docs/readme/design-parts.md): pivot lobe radius (mm),
    # lobe-to-socket and neck-to-slot clearance (mm), material left above each socket (mm),
    # width of the printed neck carrying a lobe (mm), extra swing the neck slots allow past
    # the bend limit so the relieved edges, not the pivots, are the stop (deg).
    pivot_radius: Annotated[Num, Field(gt=0)] = 1.2
    pivot_clearance: Annotated[Num, Field(gt=0)] = 0.05
    socket_web: Annotated[Num, Field(gt=0)] = 1.0
    neck_width: Annotated[Num, Field(gt=0)] = 1.8
    stop_margin: Annotated[Num, Field(ge=0, le=10)] = 2.0
    # Bore of the printed links (mm; default: the tube's inner diameter). Smaller than the
    # tube's, it gives tendons in the joint module's open centre a printed channel wall.
    link_inner_diameter: Annotated[Num, Field(gt=0)] | None = None


class Servo(_Strict):
    """One Dynamixel servo pulling one tendon over a spool (mm, mA).

    ``zero``: present position (ticks) at zero displacement, written by ``actuate --zero``
    (unless ``actuators.zero_file`` names a file for it); ``current_limit``: written to the
    servo's Current Limit and checked against Present Current every cycle (mA);
    ``max_displacement``: no command pulls this tendon further, nor releases it further
    than its negative (mm).
    """

    tendon: str
    id: Annotated[Int, Field(ge=0, le=252)]
    spool_radius: Annotated[Num, Field(gt=0)]
    direction: Literal[1, -1] = 1
    zero: Int = 0
    current_limit: Annotated[Num, Field(gt=0)] = 600.0
    max_displacement: Annotated[Num, Field(gt=0)] = 20.0


class Actuators(_Strict):
    """Servo bus for `actuate` (SPEC 1), with project extensions documented in the README.

    ``mode``: servo operating mode; ``profile_velocity``: the servo's own speed cap (0.229
    rpm units, 0 = none); ``zero_file``: YAML file (relative to the description) holding
    ``{tendon: zero ticks}`` instead of ``servos[].zero``; ``max_axes_at_stop``: joint axes
    a planned shape may rest on their mechanical stop; ``approach_speed``: mm/s of the move
    from where the tendons are to the first target; ``retries``: extra tries of a cycle's
    bus exchange before a communication timeout stops the run.
    """

    port: str = "/dev/ttyUSB0"
    baudrate: Annotated[Int, Field(gt=0)] = 57600
    mode: Literal["extended_position", "current_based_position"] = "current_based_position"
    profile_velocity: Annotated[Int, Field(ge=0, le=32767)] = 0
    zero_file: str | None = None
    max_axes_at_stop: Annotated[Int, Field(ge=0)] = 0
    approach_speed: Annotated[Num, Field(gt=0)] = 5.0
    retries: Annotated[Int, Field(ge=0, le=10)] = 2
    servos: list[Servo] = Field(default_factory=list)


class Robot(_Strict):
    """A whole robot description (SPEC section 1)."""

    name: str
    tube: Tube
    joint: Joint
    links: Links
    tendons: list[Tendon] = Field(min_length=1)
    model: ModelParams = Field(default_factory=ModelParams)
    sensor: Sensor = Field(default_factory=Sensor)
    manufacturing: Manufacturing = Field(default_factory=Manufacturing)
    actuators: Actuators | None = None

    # -- derived views -------------------------------------------------------------------
    @property
    def link_lengths(self) -> np.ndarray:
        """Link lengths (n,), mm."""
        if self.links.lengths is not None:
            return np.asarray(self.links.lengths, dtype=float)
        return np.full(int(self.links.count or 0), float(self.links.length or 0.0))

    @property
    def n_joints(self) -> int:
        return len(self.link_lengths)

    @property
    def tendon_names(self) -> list[str]:
        return [t.name for t in self.tendons]

    @property
    def length_mm(self) -> float:
        """Backbone length of the straight robot (mm)."""
        return float(self.link_lengths.sum())

    def to_model(self) -> Any:
        """The plain-array model (``ujtool.model.Chain``) this description defines, with the
        geometric and load effects of ``model.effects`` applied (actuator-side effects,
        dead_band and backlash, act on the commands: see ``ujtool.api.Estimator``)."""
        from .model.solve import Chain

        robot, fx = self, self.model.effects
        if "link_length" in fx:
            scale = 1.0 + float(fx["link_length"].get("e", 0.0))
            robot = self.with_updates({"links": {"lengths": [
                float(v) * scale for v in self.link_lengths]}, "model.effects": {}})
        n = robot.n_joints
        stiffness = None
        if "stiffness_gradient" in fx:
            x = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
            stiffness = np.maximum(1.0 + float(fx["stiffness_gradient"].get("g", 0.0)) * x, 0.05)

        def vector(name: str, prefix: str) -> np.ndarray | None:
            if name not in fx:
                return None
            return np.array([float(fx[name].get(f"{prefix}{a}", 0.0)) for a in "xyz"])

        return Chain(
            link_lengths=robot.link_lengths,
            way_points=tendon_way_points(robot),
            end_links=np.array([_end_link(t, n) for t in robot.tendons]),
            bend_limit=math.radians(self.joint.bend_limit),
            friction=self.model.friction,
            stretch=self.model.stretch,
            tendon_names=tuple(self.tendon_names),
            joint_stiffness=stiffness,
            link_weight=vector("gravity", "w"),
            tip_force=vector("payload", "p"),
        )

    def with_updates(self, updates: dict[str, Any]) -> Robot:
        """A copy with dotted-key updates applied, e.g. ``{"model.friction": 0.1}``."""
        data = self.model_dump(mode="python", exclude_none=True)
        for key, value in updates.items():
            node = data
            *parents, last = key.split(".")
            for part in parents:
                node = node.setdefault(part, {})
            node[last] = value
        return parse_description(data, source="<updated>")


def _end_link(tendon: HelicalTendon | WaypointTendon, n: int) -> int:
    if tendon.end_link is not None:
        return tendon.end_link
    if isinstance(tendon, WaypointTendon):
        return len(tendon.links)
    return n


def tendon_way_points(robot: Robot) -> np.ndarray:
    """Way points of every tendon, shape (m, 2n+1, 3), mm.

    Row 0 is the base point (base frame); rows 2k+1, 2k+2 are link k's proximal and distal
    points in link k's frame (k 0-based). Rows past a tendon's end link are NaN.
    """
    lengths = robot.link_lengths
    n, hg = len(lengths), robot.joint.half_gap
    out = np.full((len(robot.tendons), 2 * n + 1, 3), np.nan)
    for i, t in enumerate(robot.tendons):
        e = _end_link(t, n)
        if isinstance(t, HelicalTendon):
            az = np.radians(t.azimuth + t.twist * np.arange(n + 1))
            ring = t.radius * np.stack([np.cos(az), np.sin(az)], axis=1)
            out[i, 0] = (*ring[0], -hg)
            out[i, 1 : 2 * n + 1 : 2, :2] = ring[:-1]
            out[i, 1 : 2 * n + 1 : 2, 2] = hg
            out[i, 2 : 2 * n + 1 : 2, :2] = ring[1:]
            out[i, 2 : 2 * n + 1 : 2, 2] = lengths - hg
        else:
            out[i, 0] = t.base
            pts = np.asarray(t.links, dtype=float).reshape(-1, 3)
            out[i, 1 : 1 + len(pts)] = pts
        out[i, 2 * e + 1 :] = np.nan
    return out


# -- loading and validation ---------------------------------------------------------------

def load_description(path: str | Path) -> Robot:
    """Read and validate a robot description YAML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise DescriptionError(str(path), "", f"cannot read file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "YAML"
        raise DescriptionError(str(path), where, "not valid YAML") from None
    return parse_description(data, source=str(path))


def parse_description(data: Any, source: str = "<description>") -> Robot:
    """Validate a mapping (as read from YAML) into a ``Robot``."""
    if not isinstance(data, dict):
        raise DescriptionError(source, "", "expected a mapping of keys (name, tube, joint, ...)")
    try:
        robot = Robot.model_validate(data)
    except ValidationError as exc:
        raise _describe(source, exc) from None
    _check(robot, source)
    return robot


def _describe(source: str, exc: ValidationError) -> DescriptionError:
    err = exc.errors()[0]
    loc = list(err["loc"])
    # Discriminated unions put the tag into the path: tendons.1.helical.radius
    loc = [p for i, p in enumerate(loc) if not (i and isinstance(loc[i - 1], int)
                                                 and p in ("helical", "waypoints"))]
    key = ""
    for part in loc:
        key += f"[{part}]" if isinstance(part, int) else (f".{part}" if key else str(part))
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        parent = _model_at(loc[:-1])
        valid = ", ".join(parent.model_fields) if parent else ""
        msg = f"unknown key{'; valid keys here: ' + valid if valid else ''}"
    elif kind == "missing":
        msg = "missing required key"
    elif kind == "union_tag_invalid" or kind == "union_tag_not_found":
        msg = "routing must be 'helical' or 'waypoints'"
    elif kind == "value_error":
        msg = msg.removeprefix("Value error, ")
    elif kind == "literal_error":
        msg = msg.replace("Input should be", "must be")
    else:
        got = err.get("input")
        msg = msg.replace("Input should be", "must be") + (
            f", got {got!r}" if not isinstance(got, dict | list) else "")
    return DescriptionError(source, key, msg)


def _model_at(loc: list[Any]) -> type[BaseModel] | None:
    model: Any = Robot
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part) if hasattr(model, "model_fields") else None
        if field is None:
            return None
        ann = field.annotation
        for cand in (Tube, Joint, Links, HelicalTendon, ModelParams, Sensor, Manufacturing,
                     Actuators, Servo):
            if cand is ann or cand in getattr(ann, "__args__", ()) or (
                    getattr(ann, "__args__", None) and any(
                        cand in getattr(a, "__args__", ()) for a in ann.__args__)):
                model = cand
                break
        else:
            return None
    return model


def _check(robot: Robot, source: str) -> None:
    """Cross-key checks pydantic cannot express field by field."""

    def fail(key: str, msg: str) -> None:
        raise DescriptionError(source, key, msg)

    ro, ri = robot.tube.outer_diameter / 2, robot.tube.inner_diameter / 2
    if ri >= ro:
        fail("tube.inner_diameter", f"must be smaller than tube.outer_diameter "
             f"({robot.tube.outer_diameter:g} mm), got {robot.tube.inner_diameter:g}")
    lk = robot.links
    if lk.lengths is not None and (lk.count is not None or lk.length is not None):
        fail("links", "give either count + length or lengths, not both")
    if lk.lengths is None and (lk.count is None or lk.length is None):
        fail("links", "give count and length (mm), or lengths: [mm, ...]")
    if lk.lengths is not None and not lk.lengths:
        fail("links.lengths", "must list at least one link length")
    lengths, n = robot.link_lengths, robot.n_joints
    if 2 * robot.joint.half_gap >= lengths.min():
        fail("joint.half_gap", f"2 x half_gap must be shorter than the shortest link "
             f"({lengths.min():g} mm), got {robot.joint.half_gap:g}")
    seen: set[str] = set()
    for i, t in enumerate(robot.tendons):
        key = f"tendons[{i}]"
        if not TENDON_NAME.match(t.name):
            fail(f"{key}.name", f"must match [A-Za-z][A-Za-z0-9_]*, got {t.name!r}")
        if t.name in seen:
            fail(f"{key}.name", f"duplicate tendon name {t.name!r}")
        seen.add(t.name)
        if t.end_link is not None and t.end_link > n:
            fail(f"{key}.end_link", f"must be 1..{n} (the robot has {n} links), got {t.end_link}")
        if isinstance(t, HelicalTendon):
            # Inside the tube: in its wall, or through the open centre channel (the joint
            # module has no passage in its wall; `design parts` checks the way through).
            if not t.radius <= ro:
                fail(f"{key}.radius", f"must lie within the tube (0 < radius <= {ro:g} mm, "
                     f"the outer radius), got {t.radius:g}")
        else:
            e = t.end_link or len(t.links)
            if len(t.links) not in (n, e) or len(t.links) < e:
                fail(f"{key}.links", f"must give {n} [proximal, distal] pairs (or end_link of "
                     f"them), got {len(t.links)}")
            pts = [("base", t.base)] + [
                (f"links[{k}][{j}]", p) for k, pair in enumerate(t.links[:e])
                for j, p in enumerate(pair)]
            for sub, p in pts:
                r = math.hypot(p[0], p[1])
                if not r <= ro:
                    fail(f"{key}.{sub}", f"way point must lie within the tube (radius <= "
                         f"{ro:g} mm, the outer radius), got radius {r:.3g}")
    for name, params in robot.model.effects.items():
        if name not in SPEC_EFFECTS:
            fail(f"model.effects.{name}", f"unknown effect; valid: {', '.join(SPEC_EFFECTS)}")
        valid = EFFECT_KEYS.get(name, ()) or tuple(robot.tendon_names)
        for key, value in (params or {}).items():
            if key not in valid:
                fail(f"model.effects.{name}.{key}", f"unknown parameter; valid: "
                     f"{', '.join(valid)}")
            if isinstance(value, bool) or not isinstance(value, int | float):
                fail(f"model.effects.{name}.{key}", f"expected a number, got {value!r}")
    if robot.actuators is not None:
        ids: set[int] = set()
        for j, s in enumerate(robot.actuators.servos):
            if s.tendon not in seen:
                fail(f"actuators.servos[{j}].tendon", f"no tendon named {s.tendon!r}; "
                     f"tendons: {', '.join(robot.tendon_names)}")
            if s.id in ids:
                fail(f"actuators.servos[{j}].id", f"duplicate servo id {s.id}")
            ids.add(s.id)


def dump_description(robot: Robot) -> str:
    """YAML text of a description (keys in SPEC order, defaults kept explicit)."""
    data = robot.model_dump(mode="python", exclude_none=True)
    return yaml.safe_dump(_plain(data), sort_keys=False, default_flow_style=None)


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and obj.is_integer():
        return float(obj)
    return obj


# -- writing values back into a description file, keeping its comments and layout -------------

def _yaml_flow(value: Any) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_yaml_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_yaml_flow(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.6g}" if abs(value) >= 1e-4 or value == 0 else f"{value:.6e}"
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def update_description_text(text: str, updates: dict[str, Any], source: str = "<text>") -> str:
    """The description text with dotted keys set (``{"model.friction": 0.12}``; list items
    by index: ``"actuators.servos.0.zero"``).

    Existing values are replaced where they stand; missing keys are added to their parent
    mapping (or as a new top-level block). Everything else, comments included, is kept byte
    for byte. The result is validated.
    """
    for key, value in updates.items():
        text = _set_key(text, key.split("."), value)
    parse_description(yaml.safe_load(text), source=source)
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


def _set_key(text: str, path: list[str], value: Any) -> str:
    root = yaml.compose(text)
    parent, node = None, root
    depth = 0
    for depth, part in enumerate(path):  # noqa: B007
        parent, node = node, _node_child(node, part)
        if node is None:
            break
    if node is not None:  # replace the value where it stands
        start, end = node.start_mark.index, node.end_mark.index
        return text[:start] + _yaml_flow(value) + text[end:]
    rest = path[depth:]
    nested: Any = value
    for part in reversed(rest[1:]):
        nested = {part: nested}
    if parent is root and depth == 0 or not isinstance(parent, yaml.MappingNode) \
            or not parent.value:
        if depth != 0:
            raise DescriptionError("description", ".".join(path[:depth]),
                                   "cannot add a key to an empty or non-mapping value")
        block = yaml.safe_dump({rest[0]: nested}, sort_keys=False, default_flow_style=None)
        return text.rstrip("\n") + "\n" + block
    if parent.flow_style:
        end = parent.end_mark.index - 1
        return text[:end].rstrip() + f", {rest[0]}: {_yaml_flow(nested)}" + text[end:]
    first_key, last_value = parent.value[0][0], parent.value[-1][1]
    eol = text.find("\n", last_value.end_mark.index)
    eol = len(text) if eol < 0 else eol
    line = " " * first_key.start_mark.column + f"{rest[0]}: {_yaml_flow(nested)}"
    return text[:eol] + "\n" + line + text[eol:]
