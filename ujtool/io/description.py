"""The robot description: one YAML file shared by every subcommand (SPEC section 1).

Typed, frozen objects validated with pydantic (unknown keys are errors); every error
names the file, the dotted key path (and its line) and what would be valid. The file is
read strictly (``ujtool.io.yamlio``: YAML 1.2, no duplicate keys, no anchors, size and depth
limits); every number must be finite and within the range its key documents
(docs/description.md), sizes are bounded (``MAX_LINKS``, ``MAX_TENDONS``) and geometry
that would make the model singular is refused at load. ``Robot.to_model()`` turns a
description into the plain arrays the model core works on (radians inside).
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Callable
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
)

from ..errors import DescriptionError, show
from ..model.effects import REGISTRY, apply, from_description, segment_index
from .keys import assign
from .yamlio import YamlDocument, format_key_path, parse_yaml, read_text

if TYPE_CHECKING:
    from ..model.chain import Chain
    from ..model.effects import CommandEffects

TENDON_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: Effects a description may hold under ``model.effects`` (the registry's, less the base
#: parameters, which have keys of their own).
STORED_EFFECTS = tuple(name for name, e in REGISTRY.items() if not e.base)

# -- limits (docs/description.md) -----------------------------------------------------------
#: Most links a description may have (``links.count``, ``links.lengths``, way point lists).
MAX_LINKS = 1000
#: Most tendons (and servos) a description may have.
MAX_TENDONS = 64
#: Longest tendon name (characters).
MAX_NAME = 64
#: Every length, radius, coordinate and offset lies within +-10 m.
MAX_MM = 10_000.0
#: Every angle (azimuth, twist per link, sensor rotation) lies within +-360 deg.
MAX_DEG = 360.0
#: Consecutive way points of a tendon at least this far apart (mm), in the straight robot.
MIN_SEGMENT_MM = 1e-3
#: Baud rates a Dynamixel X-series servo can be set to (its Baud Rate register).
BAUDRATES = (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)


def _number(value: Any) -> Any:
    # YAML gives int or float for numbers; a quoted '3' or a bool is a user mistake.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a number, got {show(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond any float
        raise ValueError("expected a finite number, got an integer too large for any "
                         "float (beyond 1.8e308)") from None
    if not math.isfinite(number):
        raise ValueError(f"expected a finite number (nan and inf are not allowed), got "
                         f"{show(value)}")
    return number


def _integer(value: Any) -> Any:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"expected a whole number, got {show(value)}")
    return value


def _range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool,
                unit: str) -> str:
    parts = []
    if lo is not None:
        parts.append(f"greater than {lo:g}" if lo_open else f"greater than or equal to {lo:g}")
    if hi is not None:
        parts.append(f"less than {hi:g}" if hi_open else f"at most {hi:g}")
    return " and ".join(parts) + unit


def _in(lo: float | None, hi: float | None, *, lo_open: bool = False, hi_open: bool = False,
        unit: str = "", note: str = "") -> AfterValidator:
    """A range check whose message names the whole valid range."""
    text = _range_text(lo, hi, lo_open, hi_open, unit) + note

    def check(value: Any) -> Any:
        below = lo is not None and (value <= lo if lo_open else value < lo)
        above = hi is not None and (value >= hi if hi_open else value > hi)
        if below or above:
            got = f"{value:g}" if isinstance(value, float) else show(value)
            raise ValueError(f"must be {text}, got {got}")
        return value

    return AfterValidator(check)


def _baudrate(value: int) -> int:
    if value not in BAUDRATES:
        raise ValueError(f"must be one of the Dynamixel baud rates "
                         f"{', '.join(map(str, BAUDRATES))}, got {show(value)}")
    return value


Num = Annotated[float, BeforeValidator(_number)]
Int = Annotated[int, BeforeValidator(_integer)]
#: A length or radius: positive, at most 10 m.
Length = Annotated[Num, _in(0, MAX_MM, lo_open=True, unit=" mm")]
#: A coordinate or offset: within +-10 m.
Coord = Annotated[Num, _in(-MAX_MM, MAX_MM, unit=" mm")]
Angle = Annotated[Num, _in(-MAX_DEG, MAX_DEG, unit=" deg")]
LinkIndex = Annotated[Int, _in(1, MAX_LINKS, note=" (ujtool's limit on links)")]
Vec3 = tuple[Coord, Coord, Coord]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Tube(_Strict):
    """Stock tube the universal joints are laser-cut from (mm)."""

    outer_diameter: Length
    inner_diameter: Length


class Joint(_Strict):
    """Universal joint: per-axis bend limit (deg) and centre-to-link-face distance (mm).

    ``half_gap`` must be positive: at 0 the tendon's crossing segment has no length in the
    straight robot and the model is singular."""

    bend_limit: Annotated[Num, _in(0, 90, lo_open=True, hi_open=True, unit=" deg")]
    half_gap: Length


class Links(_Strict):
    """Either ``count`` + ``length`` or ``lengths`` (mm, joint centre to next joint centre)."""

    count: Annotated[Int, _in(1, MAX_LINKS, note=" (ujtool's limit)")] | None = None
    length: Length | None = None
    lengths: Annotated[list[Length], Field(max_length=MAX_LINKS)] | None = None


class HelicalTendon(_Strict):
    """Tendon at constant radius whose azimuth advances by ``twist`` per link (0: parallel)."""

    name: str
    routing: Literal["helical"]
    radius: Length
    azimuth: Angle = 0.0
    twist: Angle = 0.0
    end_link: LinkIndex | None = None


class WaypointTendon(_Strict):
    """Tendon through explicit way points: base point, then (proximal, distal) per link."""

    name: str
    routing: Literal["waypoints"]
    base: Vec3
    links: Annotated[list[tuple[Vec3, Vec3]], Field(max_length=MAX_LINKS)]
    end_link: LinkIndex | None = None


Tendon = Annotated[HelicalTendon | WaypointTendon, Field(discriminator="routing")]


class ModelParams(_Strict):
    """Parameters of the shape model (SPEC 3): Capstan mu, stretch (mm^2), added effects."""

    friction: Annotated[Num, _in(*REGISTRY["friction"].valid)] = 0.0
    stretch: Annotated[Num, _in(*REGISTRY["stretch"].valid, unit=" mm^2")] = 0.0
    effects: dict[str, dict[str, Any]] = Field(default_factory=dict)


class Sensor(_Strict):
    """FBG registration: sensor frame -> base frame (mm, deg extrinsic x-y-z), arc offset (mm)."""

    position: Vec3 = (0.0, 0.0, 0.0)
    rotation: tuple[Angle, Angle, Angle] = (0.0, 0.0, 0.0)
    arc_offset: Coord = 0.0


Density = Annotated[Num, _in(0, 100, lo_open=True, unit=" g/cm^3")]


class Manufacturing(_Strict):
    """Project extension (docs/design.md): laser and printing constraints for `design`."""

    kerf: Length = 0.03
    min_web: Length = 0.25
    tendon_channel_diameter: Length = 0.8
    min_wall: Length = 0.4
    joint_density: Density = 7.9
    link_density: Density = 1.2
    # Joint geometry of `design parts` (docs/design.md): pivot lobe radius (mm),
    # lobe-to-socket and neck-to-slot clearance (mm), material left above each socket (mm),
    # width of the printed neck carrying a lobe (mm), extra swing the neck slots allow past
    # the bend limit so the relieved edges, not the pivots, are the stop (deg).
    pivot_radius: Length = 1.2
    pivot_clearance: Length = 0.05
    socket_web: Length = 1.0
    neck_width: Length = 1.8
    stop_margin: Annotated[Num, _in(0, 10, unit=" deg")] = 2.0
    # Bore of the printed links (mm; default: the tube's inner diameter). Smaller than the
    # tube's, it gives tendons in the joint module's open centre a printed channel wall.
    link_inner_diameter: Length | None = None
    # Outer diameter of the printed links (mm; default: the tube's outer diameter). Wider
    # than the tube, the links are tendon guide discs whose channels may run outside the
    # joint module (docs/design.md, "Where the tendons cross a joint").
    link_outer_diameter: Length | None = None
    # How tendons cross each joint: ``bore`` (through the joint module's open centre) or
    # ``outside`` (in free space outside the module, between two wide link faces). Default:
    # inferred from the radii (``passage_of``).
    tendon_passage: Literal["bore", "outside"] | None = None


class Servo(_Strict):
    """One Dynamixel servo pulling one tendon over a spool (mm, mA).

    ``zero``: present position (ticks) at zero displacement, written by ``actuate --zero``
    (unless ``actuators.zero_file`` names a file for it); ``current_limit``: written to the
    servo's Current Limit and checked against Present Current every cycle (mA);
    ``max_displacement``: no command pulls this tendon further, nor releases it further
    than its negative (mm).
    """

    tendon: str
    id: Annotated[Int, _in(0, 252)]
    spool_radius: Length
    direction: Literal[1, -1] = 1
    zero: Annotated[Int, _in(-2**31, 2**31 - 1, unit=" ticks")] = 0
    current_limit: Annotated[Num, _in(0, 10_000, lo_open=True, unit=" mA")] = 600.0
    max_displacement: Length = 20.0
    # The servo's stall torque and the current it draws there (datasheet; default the
    # XC330-T288-T at its recommended 11.1 V: 0.92 N m at 0.80 A). Torque is taken as
    # proportional to current (stall_torque / stall_current per mA): the tendon tension a
    # servo can hold is min(stall_torque, current_limit * that) / spool_radius.
    stall_torque: Annotated[Num, _in(0, 100, lo_open=True, unit=" N m")] = 0.92
    stall_current: Annotated[Num, _in(0, 100_000, lo_open=True, unit=" mA")] = 800.0

    @property
    def torque_limit_nm(self) -> float:
        """Largest torque (N m) the servo applies: its stall torque or its current limit's."""
        return min(self.stall_torque, self.current_limit * self.stall_torque / self.stall_current)


class Actuators(_Strict):
    """Servo bus for `actuate`, with the project extensions documented in docs/actuate.md.

    ``mode``: servo operating mode; ``profile_velocity``: the servo's own speed cap (0.229
    rpm units, 0 = none); ``zero_file``: YAML file (relative to the description, inside its
    folder) holding ``{tendon: zero ticks}`` instead of ``servos[].zero``;
    ``max_axes_at_stop``: joint axes a planned shape may rest on their mechanical stop;
    ``approach_speed``: mm/s of the move from where the tendons are to the first target;
    ``retries``: extra tries of a cycle's bus exchange before a communication timeout stops
    the run.
    """

    port: str = "/dev/ttyUSB0"
    baudrate: Annotated[Int, AfterValidator(_baudrate)] = 57600
    mode: Literal["extended_position", "current_based_position"] = "current_based_position"
    profile_velocity: Annotated[Int, _in(0, 32767)] = 0
    zero_file: str | None = None
    max_axes_at_stop: Annotated[Int, _in(0, 2 * MAX_LINKS)] = 0
    approach_speed: Annotated[Num, _in(0, 1000, lo_open=True, unit=" mm/s")] = 5.0
    retries: Annotated[Int, _in(0, 10)] = 2
    servos: Annotated[list[Servo], Field(max_length=MAX_TENDONS)] = Field(default_factory=list)


class Physics(_Strict):
    """Project extension (docs/description.md): the physical numbers behind the model's
    dimensionless stiffness, for `export` and `locomote` and tensions in newtons.

    ``joint_stiffness``: bending stiffness of each joint axis (N mm/rad); when absent it is
    a central elastic backbone's ``E I / l`` over the mean link length l, of a rod of
    ``backbone_diameter`` (mm) and ``backbone_modulus`` (GPa; default superelastic NiTi's
    austenite, 75 GPa, a 1 mm rod). ``joint_damping``: N mm s/rad per axis (default the
    stiffness times 0.1 s). ``tendon_stiffness``: N/mm of a tendon with its servo, used when
    ``model.stretch`` is 0 (20 N/mm: a braided line about half a metre from spool to
    anchor, with its servo).
    """

    joint_stiffness: Annotated[Num, _in(0, 1e6, lo_open=True, unit=" N mm/rad")] | None = None
    backbone_diameter: Annotated[Num, _in(0, 100, lo_open=True, unit=" mm")] = 1.0
    backbone_modulus: Annotated[Num, _in(0, 1000, lo_open=True, unit=" GPa")] = 75.0
    joint_damping: Annotated[Num, _in(0, 1e6, unit=" N mm s/rad")] | None = None
    tendon_stiffness: Annotated[Num, _in(0, 1e7, lo_open=True, unit=" N/mm")] = 20.0


class Tether(_Strict):
    """Project extension (docs/description.md): the tether that leaves the base and runs down
    the tube to the servos (for `locomote`). ``length``: mm of it in the tube (default: the
    simulated tube behind the robot); ``mass_per_length``: g/m; ``friction``: its friction
    coefficient on the tube's wall; ``torsional_stiffness``: the torque (N mm) one metre of
    it returns per radian of twist (a length L returns that times 1 m / L). The defaults are
    a bundle of three tendons in PTFE Bowden sheaths (docs/locomote.md, "The tether")."""

    length: Annotated[Num, _in(0, MAX_MM, unit=" mm")] | None = None
    mass_per_length: Annotated[Num, _in(0, 10_000, unit=" g/m")] = 16.0
    friction: Annotated[Num, _in(0, 100)] = 0.3
    torsional_stiffness: Annotated[Num, _in(0, 1e6, unit=" N mm/rad for a metre")] = 0.9


class Robot(_Strict):
    """A whole robot description (SPEC section 1)."""

    name: str
    tube: Tube
    joint: Joint
    links: Links
    tendons: Annotated[list[Tendon], Field(min_length=1, max_length=MAX_TENDONS)]
    model: ModelParams = Field(default_factory=ModelParams)
    sensor: Sensor = Field(default_factory=Sensor)
    manufacturing: Manufacturing = Field(default_factory=Manufacturing)
    actuators: Actuators | None = None
    physics: Physics = Field(default_factory=Physics)
    tether: Tether = Field(default_factory=Tether)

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
    def outer_diameter(self) -> float:
        """Widest diameter of the straight robot (mm): the links' or the tube's."""
        return max(self.tube.outer_diameter, self.manufacturing.link_outer_diameter or 0.0)

    @property
    def joint_stiffness_nmm(self) -> float:
        """Bending stiffness of each joint axis (N mm/rad): ``physics.joint_stiffness``, or
        its backbone's ``E I / l`` (docs/description.md)."""
        p = self.physics
        if p.joint_stiffness is not None:
            return float(p.joint_stiffness)
        inertia = math.pi * p.backbone_diameter ** 4 / 64.0          # mm^4
        return p.backbone_modulus * 1e3 * inertia / float(self.link_lengths.mean())

    @property
    def joint_damping_nmms(self) -> float:
        """Damping of each joint axis (N mm s/rad)."""
        p = self.physics
        return 0.1 * self.joint_stiffness_nmm if p.joint_damping is None else p.joint_damping

    @property
    def length_mm(self) -> float:
        """Backbone length of the straight robot (mm)."""
        return float(self.link_lengths.sum())

    @property
    def segments(self) -> list[tuple[int, list[int]]]:
        """The robot's segments, base to tip: (the link they end at, 1-based; indices of the
        tendons that end there). A robot whose tendons all end at the tip has one."""
        ends = [_end_link(t, self.n_joints) for t in self.tendons]
        return [(e, [i for i, x in enumerate(ends) if x == e]) for e in sorted(set(ends))]

    @property
    def tendon_segment(self) -> np.ndarray:
        """Segment index (0-based) of every tendon (m,)."""
        return self._segment_index()[0]

    @property
    def link_segment(self) -> np.ndarray:
        """Segment index (0-based) of every link (n,): a link belongs to the first segment
        that ends at or beyond it (links past the last tendon end belong to the last)."""
        return self._segment_index()[1]

    def _segment_index(self) -> tuple[np.ndarray, np.ndarray]:
        ends = [_end_link(t, self.n_joints) for t in self.tendons]
        return segment_index(np.array(ends), self.n_joints)

    def to_model(self) -> Chain:
        """The plain-array model (``ujtool.model.Chain``) this description defines, with the
        geometric and load effects of ``model.effects`` applied (the actuator-side ones act
        on the commands: ``model_and_commands``)."""
        return self.model_and_commands()[0]

    def model_and_commands(self) -> tuple[Chain, CommandEffects]:
        """The model with ``model.effects`` applied (``ujtool.model.effects.apply``) and the
        command-side effects (dead band, backlash)."""
        values = from_description(self.model.effects, self.tendon_names, len(self.segments))
        return apply(self.base_model(), values, rescale=self.base_model)

    def base_model(self, link_scale: float = 1.0) -> Chain:
        """The model without ``model.effects``; every link ``link_scale`` times as long
        (the tendons' way points follow their links)."""
        from ..model.chain import Chain

        robot = self
        if link_scale != 1.0:
            robot = self.with_updates({"links": {"lengths": [
                float(v) * link_scale for v in self.link_lengths]}, "model.effects": {}})
        n = robot.n_joints
        return Chain(
            link_lengths=robot.link_lengths,
            way_points=tendon_way_points(robot),
            end_links=np.array([_end_link(t, n) for t in robot.tendons]),
            bend_limit=math.radians(self.joint.bend_limit),
            friction=self.model.friction,
            stretch=self.model.stretch,
            tendon_names=tuple(self.tendon_names),
        )

    def with_updates(self, updates: dict[str, Any]) -> Robot:
        """A copy with dotted-key updates applied (``ujtool.io.keys``), e.g.
        ``{"model.friction": 0.1}`` or ``{"tendons.h1.radius": 5.0}``."""
        data = self.model_dump(mode="python", exclude_none=True)
        for key, value in updates.items():
            assign(data, key, value)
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
    """Read and validate a robot description YAML file (read strictly: ``ujtool.io.yamlio``).

    Errors name the file, the key path, the line where the key stands and what is valid;
    ``actuators.zero_file`` must resolve to a file inside the description's folder.
    """
    path = Path(path)
    doc = parse_yaml(read_text(path), str(path))
    return validate_document(doc, str(path), path)


def load(path: str | Path) -> Robot:
    """Read and validate a robot description (YAML): ``load_description``."""
    return load_description(path)


def parse_description(data: Any, source: str = "<description>") -> Robot:
    """Validate a mapping (as read from YAML) into a ``Robot``."""
    return validate_document(YamlDocument(data), source, None)


def validate_document(doc: YamlDocument, source: str, path: Path | None = None) -> Robot:
    """Validate a read YAML document (``ujtool.io.yamlio``) into a ``Robot``; errors name
    ``source`` and the line of the key."""
    data = doc.data
    try:
        if not isinstance(data, dict):
            raise DescriptionError(source, "", "expected a mapping of keys (name, tube, joint, "
                                   "...)")
        _check_keys(doc, source)
        try:
            robot = Robot.model_validate(data)
        except ValidationError as exc:
            raise _describe(source, exc) from None
        _check(robot, source)
        if path is not None:
            _check_zero_file(robot, source, path)
    except DescriptionError as exc:
        if exc.line is not None or not doc.lines:
            raise
        line = doc.line_of(_key_path(exc.key))
        raise DescriptionError(exc.source, exc.key, exc.message, line=line) from None
    return robot


_KEY_PART = re.compile(r"\[(\d+)\]|\.?([^.\[\]]+)")


def _key_path(key: str) -> tuple[Any, ...]:
    """``"tendons[0].radius"`` -> ``("tendons", 0, "radius")`` (best effort)."""
    return tuple(int(i) if i else name for i, name in _KEY_PART.findall(key))


def _check_keys(doc: YamlDocument, source: str) -> None:
    """Every key of a description is a name (text): ``1:`` or ``true:`` is a mistake."""
    todo: list[tuple[tuple[Any, ...], Any]] = [((), doc.data)]
    while todo:
        path, node = todo.pop()
        if isinstance(node, dict):
            for key, value in node.items():
                if not isinstance(key, str):
                    raise DescriptionError(source, format_key_path((*path, key)), "a key must "
                                           "be a name (text), not a number, true/false or "
                                           "null", line=doc.line_of((*path, key)))
                todo.append(((*path, key), value))
        elif isinstance(node, list):
            todo.extend(((*path, i), v) for i, v in enumerate(node))


def _describe(source: str, exc: ValidationError) -> DescriptionError:
    errors = exc.errors()
    # A misspelt key explains the "missing" error of the key it meant: report it first.
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    raw = list(err["loc"])
    # Discriminated unions put the tag into the path: tendons.1.helical.radius
    loc = [p for i, p in enumerate(raw) if not (i and isinstance(raw[i - 1], int)
                                                 and p in ("helical", "waypoints"))]
    key = format_key_path(tuple(loc))
    kind, msg = err["type"], err["msg"]
    ctx = err.get("ctx") or {}
    if kind == "extra_forbidden":
        parent = _model_at(raw[:-1])
        valid = list(parent.model_fields) if parent else []
        close = difflib.get_close_matches(str(loc[-1]), valid, n=1, cutoff=0.6)
        msg = "unknown key" + (f" (did you mean {close[0]!r}?)" if close else "") + (
            f"; valid keys here: {', '.join(valid)}" if valid else "")
    elif kind == "missing" and loc and isinstance(loc[-1], int):
        msg = f"missing entry: expected at least {loc[-1] + 1} values here"
    elif kind == "missing":
        msg = "missing required key"
    elif kind == "union_tag_invalid" or kind == "union_tag_not_found":
        msg = "routing must be 'helical' or 'waypoints'"
    elif kind == "value_error":
        msg = msg.removeprefix("Value error, ")
    elif kind == "literal_error":
        msg = msg.replace("Input should be", "must be") + f", got {show(err.get('input'))}"
    elif kind == "too_long":
        what = " (ujtool's limit)" if ctx.get("max_length") in (MAX_LINKS, MAX_TENDONS) else ""
        msg = (f"too many entries: at most {ctx.get('max_length')}{what}, got "
               f"{ctx.get('actual_length')}")
    elif kind == "too_short":
        msg = f"too few entries: at least {ctx.get('min_length')}, got {ctx.get('actual_length')}"
    else:
        got = err.get("input")
        msg = msg.replace("Input should be", "must be") + (
            f", got {show(got)}" if not isinstance(got, dict | list) else "")
    return DescriptionError(source, key, msg)


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation holds (through Annotated, list, Union, ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    out: list[type[BaseModel]] = []
    for arg in getattr(annotation, "__args__", ()) or ():
        out += [m for m in _models_in(arg) if m not in out]
    return out


_ROUTINGS: dict[str, type[BaseModel]] = {"helical": HelicalTendon, "waypoints": WaypointTendon}


def _model_at(loc: list[Any]) -> type[BaseModel] | None:
    """The model at a raw pydantic location (with the union tag: tendons.0.waypoints)."""
    candidates: list[type[BaseModel]] = [Robot]
    for part in loc:
        if isinstance(part, int):
            continue
        if len(candidates) > 1:  # a tagged union: this part is the tag
            candidates = [_ROUTINGS[part]] if part in _ROUTINGS else []
            continue
        if not candidates:
            return None
        field = candidates[0].model_fields.get(part)
        if field is None:
            return None
        candidates = _models_in(field.annotation)
    return candidates[0] if len(candidates) == 1 else None


def _check(robot: Robot, source: str) -> None:
    """Cross-key checks pydantic cannot express field by field."""

    def fail(key: str, msg: str) -> None:
        raise DescriptionError(source, key, msg)

    ro, ri = robot.tube.outer_diameter / 2, robot.tube.inner_diameter / 2
    if ri >= ro:
        fail("tube.inner_diameter", f"must be smaller than tube.outer_diameter "
             f"({robot.tube.outer_diameter:g} mm), got {robot.tube.inner_diameter:g}")
    man = robot.manufacturing
    if man.link_outer_diameter is not None and man.link_outer_diameter < 2 * ro:
        fail("manufacturing.link_outer_diameter", f"must be at least tube.outer_diameter "
             f"({2 * ro:g} mm): the links carry the joint module's pivots in the tube's wall, "
             f"got {man.link_outer_diameter:g}")
    if man.tendon_passage == "outside" and not (man.link_outer_diameter or 0.0) > 2 * ro:
        fail("manufacturing.tendon_passage", f"outside needs links wider than the "
             f"{2 * ro:g} mm tube (manufacturing.link_outer_diameter) to carry the tendons "
             "outside the joint module; give link_outer_diameter or use bore")
    # Tendons run in the printed links: in the tube's wall, through the open centre channel
    # or, on links wider than the tube, outside it (`design parts` checks the way through).
    reach = robot.outer_diameter / 2
    within = ("the outer radius of the links (manufacturing.link_outer_diameter)"
              if reach > ro else "the outer radius")
    lk = robot.links
    if lk.lengths is not None and (lk.count is not None or lk.length is not None):
        fail("links", "give either count + length or lengths, not both")
    if lk.lengths is None and (lk.count is None or lk.length is None):
        fail("links", "give count and length (mm), or lengths: [mm, ...]")
    if lk.lengths is not None and not lk.lengths:
        fail("links.lengths", "must list at least one link length")
    lengths, n = robot.link_lengths, robot.n_joints
    hg = robot.joint.half_gap
    if 2 * hg >= lengths.min():
        fail("joint.half_gap", f"2 x half_gap must be shorter than the shortest link "
             f"({lengths.min():g} mm), got {hg:g}")
    seen: set[str] = set()
    for i, t in enumerate(robot.tendons):
        key = f"tendons[{i}]"
        if not TENDON_NAME.match(t.name) or len(t.name) > MAX_NAME:
            fail(f"{key}.name", f"must match [A-Za-z][A-Za-z0-9_]* (at most {MAX_NAME} "
                 f"characters), got {show(t.name)}")
        if t.name in seen:
            fail(f"{key}.name", f"duplicate tendon name {show(t.name)}")
        seen.add(t.name)
        if t.end_link is not None and t.end_link > n:
            fail(f"{key}.end_link", f"must be 1..{n} (the robot has {n} links), got {t.end_link}")
        if isinstance(t, HelicalTendon):
            if not t.radius <= reach:
                fail(f"{key}.radius", f"must lie within the robot (0 < radius <= {reach:g} "
                     f"mm, {within}), got {t.radius:g}")
        else:
            _check_way_points(t, key, lengths, reach, within, fail)
    _check_effects(robot, source, lengths)
    if robot.actuators is not None:
        ids: dict[int, int] = {}
        pulled: dict[str, int] = {}
        for j, s in enumerate(robot.actuators.servos):
            if s.tendon not in seen:
                fail(f"actuators.servos[{j}].tendon", f"no tendon named {show(s.tendon)}; "
                     f"tendons: {', '.join(robot.tendon_names)}")
            if s.tendon in pulled:
                fail(f"actuators.servos[{j}].tendon", f"tendon {s.tendon!r} already has a servo "
                     f"(actuators.servos[{pulled[s.tendon]}]); one servo per tendon")
            pulled[s.tendon] = j
            if s.id in ids:
                fail(f"actuators.servos[{j}].id", f"duplicate servo id {s.id} (also "
                     f"actuators.servos[{ids[s.id]}]); each servo needs its own id")
            ids[s.id] = j
        zf = robot.actuators.zero_file
        if zf is not None:
            pure = PurePath(zf)
            escapes = os.path.normpath(zf).split(os.sep)[0] == ".." if zf else False
            if not zf.strip() or pure.name in ("", ".", "..") or escapes:
                fail("actuators.zero_file", f"must name a file inside the description's "
                     f"folder (e.g. zeros.yaml), got {show(zf)}")


def _check_way_points(t: WaypointTendon, key: str, lengths: np.ndarray, ro: float,
                      within: str, fail: Callable[[str, str], None]) -> None:
    n = len(lengths)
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
            fail(f"{key}.{sub}", f"way point must lie within the robot (radius <= "
                 f"{ro:g} mm, {within}), got radius {r:.3g}")
    # Consecutive way points, all in the frame of the link before each joint (the straight
    # robot): a segment of no length, or crossings that never pass beside a joint centre,
    # make the model singular.
    previous: np.ndarray = np.asarray(t.base, dtype=float)
    prev_name = "base"
    lever = 0.0
    for k, (prox, dist) in enumerate(t.links[:e]):
        before, q, d = previous, np.asarray(prox, dtype=float), np.asarray(dist, dtype=float)
        for a, b, name_a, name_b in ((before, q, prev_name, f"links[{k}][0]"),
                                     (q, d, f"links[{k}][0]", f"links[{k}][1]")):
            gap = float(np.linalg.norm(b - a))
            if gap < MIN_SEGMENT_MM:
                fail(f"{key}.{name_b}", f"way point coincides with {key}.{name_a} ({gap:.3g} mm "
                     f"apart in the straight robot); consecutive way points must be at least "
                     f"{MIN_SEGMENT_MM:g} mm apart")
        # distance of the crossing segment's line from the joint centre (the origin)
        lever = max(lever, float(np.linalg.norm(np.cross(before, q)) / np.linalg.norm(q - before)))
        previous = d - np.array([0.0, 0.0, lengths[k]])
        prev_name = f"links[{k}][1]"
    if lever < MIN_SEGMENT_MM:
        fail(f"{key}", "crosses every joint through the joint's centre (no lever arm): "
             "pulling it cannot bend the robot; move its way points off the backbone axis")


def _check_effects(robot: Robot, source: str, lengths: np.ndarray) -> None:
    for name, params in robot.model.effects.items():
        where = f"model.effects.{name}"
        record = REGISTRY.get(name)
        if record is not None and record.base:
            keys = ", ".join(dict.fromkeys(re.sub(r"\.[xyz]$", "", k) for k in record.keys))
            raise DescriptionError(source, where, f"{name} is a base parameter of the model, "
                                   f"not an effect: set {keys}")
        if record is None:
            close = difflib.get_close_matches(name, STORED_EFFECTS, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise DescriptionError(source, where, f"unknown effect; {hint}valid: "
                                   f"{', '.join(STORED_EFFECTS)}")
        valid = record.stored_keys(robot.tendon_names, len(robot.segments))
        if not valid:
            raise DescriptionError(source, where, "needs a robot of several segments "
                                   "(tendons ending at different links, end_link)")
        lo, hi = record.valid
        unit = f" {record.unit}" if record.unit and record.unit != "-" else ""
        for key, value in (params or {}).items():
            if key not in valid:
                close = difflib.get_close_matches(str(key), valid, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise DescriptionError(source, f"{where}.{key}", f"unknown parameter; {hint}"
                                       f"valid: {', '.join(valid)}")
            try:
                number = _number(value)
            except ValueError as exc:
                raise DescriptionError(source, f"{where}.{key}", str(exc)) from None
            if not lo <= number <= hi:
                raise DescriptionError(source, f"{where}.{key}", f"must be "
                                       f"{_range_text(lo, hi, False, False, unit)}, got "
                                       f"{number:g}")
    e = float(robot.model.effects.get("link_length", {}).get("e", 0.0))
    shortest = (1.0 + e) * float(lengths.min())
    if 2 * robot.joint.half_gap >= shortest:
        raise DescriptionError(source, "model.effects.link_length.e", f"makes the shortest "
                               f"link {shortest:g} mm, not longer than 2 x joint.half_gap "
                               f"({2 * robot.joint.half_gap:g} mm)")


def _check_zero_file(robot: Robot, source: str, path: Path) -> None:
    """``actuators.zero_file`` resolves (symlinks followed) to a file inside the folder of
    the description at ``path``, and is not the description itself."""
    zf = robot.actuators.zero_file if robot.actuators is not None else None
    if zf is None:
        return
    folder = path.resolve().parent
    target = (folder / zf).resolve()
    if target == path.resolve() or target == folder:
        raise DescriptionError(source, "actuators.zero_file", f"must name a file of its own "
                               f"inside the description's folder (e.g. zeros.yaml), got "
                               f"{show(zf)}")
    try:
        target.relative_to(folder)
    except ValueError:
        raise DescriptionError(source, "actuators.zero_file", f"must name a file inside the "
                               f"description's folder {show(str(folder))} (e.g. zeros.yaml); "
                               f"{show(zf)} resolves to {show(str(target))}") from None
    if target.is_dir():
        raise DescriptionError(source, "actuators.zero_file", f"{show(zf)} is a folder; "
                               "expected a YAML file (e.g. zeros.yaml)")
