"""The effect registry: one record per physical effect the model can hold (SPEC section 5
names, and more), and the one place effects enter the model (``apply``).

A record (``Effect``) holds everything about one effect: what it means on a real robot,
its parameters as a description stores them under ``model.effects.<name>``, the range a
description may give them (``valid``), the range a fit searches and a typical size
(``lower``, ``upper``, ``typical``), how it changes the model (``applies``), how each
parameter enters the equilibrium for calibration's analytic Jacobian (``enters``), when a
fitted value is that effect rather than something it was borrowed for (``plausible``),
what separates it from the parameters it trades off against (``separate_by``), which
effects it would only repeat (``excludes``) and whether diagnose screens it by a secant
(``secant``). The description's checks, calibration's bounds and analytic columns,
diagnose's candidates and its advice are all read from here:
a new effect is one record plus its physics.

Units are the model's: lengths in mm, loads divided by the joint stiffness (so a weight W
in N over a stiffness k in N mm/rad is ``W / k`` in rad/mm: the joint angle per mm of lever
arm it causes).

Segments are the groups of tendons that end at the same link (``end_link``), base to tip;
segment s holds the links up to its end link. Per-segment parameters are named ``seg1``,
``seg2``, ...; a robot whose tendons all end at the tip has one segment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from .chain import Chain
from .commands import CommandEffects

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)

#: How an effect's parameters are laid out: fixed names, one per tendon (named by the
#: tendon), one per segment (seg1..), or one per segment after the first (seg2..: segment
#: 1 is the reference of the others).
Layout = Literal["fixed", "per_tendon", "per_segment", "per_later_segment"]
#: How one parameter enters the equilibrium (``ujtool.model.solve.sensitivities``): a
#: command offset (m,), a tendon compliance (m,), a joint stiffness (n,), a unit external
#: load (the chain key and its base-frame vector), a rest angle (2n,), the joints' friction
#: angle (``lag``) or the tracked marker's axis.
Entry = tuple[Literal["offsets", "extra_stretch", "stiffness", "loads", "rest", "lag",
                      "marker"], Any]

# Softest a joint may become under a stiffness gradient (relative to the uniform 1).
MIN_RELATIVE_STIFFNESS = 0.05
# Plausibility (docs/diagnose.md): a fitted value smaller than these is scatter the fit
# borrowed the effect for, not the effect.
MIN_GRADIENT = 0.25           # stiffness gradient base to tip
MIN_LATERAL = 0.3             # a fitted load vector must bend the robot: lateral share
MIN_SEGMENT_STIFFNESS = 0.15  # a segment softer or stiffer than segment 1
MIN_MARKER_MM = 0.5           # a marker offset (mm)
MIN_REST_BEND_DEG = 0.02      # a rest bend per joint (deg)
MIN_JOINT_FRICTION_DEG = 0.01  # a joint's friction angle (deg)


@dataclass(frozen=True)
class Context:
    """What an effect's parameters depend on: the robot's tendons and segments (segment of
    every tendon (m,) and link (n,), 0-based), and the data (a known gravity direction in
    the base frame, a tracked tip instead of a fibre)."""

    tendons: tuple[str, ...]
    tendon_segment: Array
    link_segment: Array
    gravity: Array | None = None
    tip_only: bool = False

    @property
    def segments(self) -> int:
        return int(self.tendon_segment.max(initial=0)) + 1 if len(self.tendon_segment) else 1

    @classmethod
    def of(cls, chain: Chain, gravity: Array | None = None, tip_only: bool = False) -> Context:
        tendon, link = segment_index(chain.end_links, chain.n_joints)
        g = None if gravity is None else np.asarray(gravity, float) / np.linalg.norm(gravity)
        return cls(tuple(chain.tendon_names), tendon, link, g, tip_only)


@dataclass
class Build:
    """A model being built by ``apply``: the chain and the changes the effects make."""

    chain: Chain
    context: Context
    rescale: Callable[[float], Chain] | None
    stiffness: Array | None = None
    changes: dict[str, object] = field(default_factory=dict)
    dead_band: Array | None = None
    backlash: float = 0.0
    pretension: Array | None = None


@dataclass(frozen=True)
class EffectSpec:
    """One effect as a fit sees it: its parameters (names, bounds, typical size) and
    meaning (a view of its ``Effect`` record for one robot and dataset)."""

    name: str
    params: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    typical: tuple[float, ...]
    unit: str
    meaning: str

    @property
    def size(self) -> int:
        return len(self.params)


def _inside(vals: Array, lo: Array, hi: Array) -> bool:
    """Inside the fit bounds, not pinned on one (a bound at 0 of a one-sided parameter may
    be touched)."""
    span = hi - lo
    return bool(np.all(vals < hi - 0.01 * span) and np.all(vals > lo + 0.01 * span * (lo < 0)))


def _some_positive(vals: Array, lo: Array, hi: Array) -> bool:
    return _inside(vals, lo, hi) and bool(np.any(vals > 0))


@dataclass(frozen=True)
class Effect:
    """One physical effect (see the module docstring for the fields' roles).

    ``keys``: for a base parameter, the description keys of its parameters (it lives in
    ``model``/``sensor``, not under ``model.effects``). ``along_gravity``: fitted as one
    number along a known gravity direction, else as a vector (stored as the vector).
    ``applies(build, values)`` changes the model; ``enters(context, values)`` lists how
    each fitted parameter enters the equilibrium (None: the fit takes finite differences).
    """

    name: str
    meaning: str
    unit: str = ""
    spec: bool = False
    layout: Layout = "fixed"
    params: tuple[str, ...] = ()
    keys: tuple[str, ...] = ()
    valid: tuple[float, float] = (-1e6, 1e6)
    lower: tuple[float, ...] | float = -np.inf
    upper: tuple[float, ...] | float = np.inf
    typical: tuple[float, ...] | float = 1.0
    along_gravity: bool = False
    applies: Callable[[Build, Array], None] | None = None
    enters: Callable[[Context, Array], list[Entry]] | None = None
    plausible: Callable[[Array, Array, Array], bool] = _inside
    separate_by: tuple[tuple[str, str], ...] = ()
    excludes: tuple[str, ...] = ()
    min_segments: int = 1
    tip_only: bool = False
    #: Screened by the change its typical size makes (a secant), not the derivative at
    #: zero: an effect whose response is not linear near zero (a joint that sticks once
    #: its friction exceeds the change of its load) is invisible to the tangent there.
    secant: bool = False

    @property
    def base(self) -> bool:
        """A base parameter of the model (``model.friction``, ``model.stretch``, the sensor
        registration): fitted by every calibration unless left out."""
        return bool(self.keys)

    def stored_keys(self, tendons: tuple[str, ...] | list[str], segments: int
                    ) -> tuple[str, ...]:
        """The parameter keys under ``model.effects.<name>`` for this robot."""
        if self.layout == "per_tendon":
            return tuple(tendons)
        if self.layout == "per_segment":
            return segment_names(segments, 1)
        if self.layout == "per_later_segment":
            return segment_names(segments, 2)
        return self.params

    def fit_params(self, context: Context) -> tuple[str, ...]:
        """The parameters a fit gives this effect (a load along a known gravity: one)."""
        if self.along_gravity and context.gravity is not None:
            return (self.params[0][0],)
        if self.base:
            return self.params
        return self.stored_keys(context.tendons, context.segments)

    def fit_spec(self, context: Context) -> EffectSpec:
        params = self.fit_params(context)
        k = len(params)

        def per(v: tuple[float, ...] | float) -> tuple[float, ...]:
            values = tuple(v) if isinstance(v, tuple) else (float(v),) * k
            return values[:k] if len(values) >= k else values * k

        lower = per(self.lower)
        if self.along_gravity and context.gravity is not None:
            lower = (0.0,) * k  # along the known direction: the load can only pull that way
        meaning = self.meaning + (" along the known gravity direction"
                                  if self.along_gravity and context.gravity is not None
                                  else ", a vector" if self.along_gravity else "")
        return EffectSpec(self.name, params, lower, per(self.upper), per(self.typical),
                          self.unit, meaning)

    def candidate(self, context: Context) -> bool:
        """Whether diagnose may try this effect on this robot and data."""
        return (not self.base and context.segments >= self.min_segments
                and (context.tip_only or not self.tip_only))


# -- the physics of each effect ----------------------------------------------------------------

def stiffness_profile(gradient: float, n: int) -> Array:
    """Relative joint stiffness ``1 + g x`` (x = 0 at joint 1, 1 at joint n), kept above
    MIN_RELATIVE_STIFFNESS; shape (n,)."""
    x = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    return np.maximum(1.0 + gradient * x, MIN_RELATIVE_STIFFNESS)


def _load_vector(build: Build, values: Array) -> Array:
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        if build.context.gravity is None:
            raise ValueError("a load as one number needs the gravity direction")
        v = float(v[0]) * build.context.gravity
    return v


def _gravity(build: Build, values: Array) -> None:
    build.changes["link_weight"] = _load_vector(build, values)


def _payload(build: Build, values: Array) -> None:
    build.changes["tip_force"] = _load_vector(build, values)


def _dead_band(build: Build, values: Array) -> None:
    build.dead_band = np.asarray(values, dtype=float)


def _backlash(build: Build, values: Array) -> None:
    build.backlash = float(values[0])


def _stiffness_gradient(build: Build, values: Array) -> None:
    profile = stiffness_profile(float(values[0]), build.chain.n_joints)
    build.stiffness = profile if build.stiffness is None else profile * build.stiffness


def _link_length(build: Build, values: Array) -> None:
    if build.rescale is None:
        raise ValueError("link_length needs rescale")
    build.chain = build.rescale(1.0 + float(values[0]))


def _pretension(build: Build, values: Array) -> None:
    build.pretension = np.asarray(values, dtype=float)[build.context.tendon_segment]


def _segment_stiffness(build: Build, values: Array) -> None:
    scale = np.concatenate([[0.0], np.asarray(values, float)])[build.context.link_segment]
    k = np.ones(build.chain.n_joints) if build.stiffness is None else build.stiffness
    build.stiffness = np.maximum(k * (1.0 + scale), MIN_RELATIVE_STIFFNESS)


def _segment_stretch(build: Build, values: Array) -> None:
    extra = np.concatenate([[0.0], np.asarray(values, float)])
    build.changes["extra_stretch"] = extra[build.context.tendon_segment]


def _rest_bend(build: Build, values: Array) -> None:
    build.changes["rest_angles"] = np.tile(np.radians(np.asarray(values, float)),
                                           build.chain.n_joints)


def _rest_entries(context: Context, values: Array) -> list[Entry]:
    n = len(context.link_segment)
    return [("rest", np.tile(np.radians(np.eye(2)[a]), n)) for a in range(2)]


def _joint_friction(build: Build, values: Array) -> None:
    build.changes["joint_friction"] = float(np.radians(values[0]))


def _tip_marker(build: Build, values: Array) -> None:
    build.changes["marker"] = np.asarray(values, dtype=float)


def _units(context: Context, values: Array) -> list[Array]:
    """Unit loads of a load effect's parameters: along gravity, or the three axes."""
    return [context.gravity] if len(values) == 1 and context.gravity is not None else list(
        np.eye(3))


def _load_entries(key: str) -> Callable[[Context, Array], list[Entry]]:
    return lambda c, v: [("loads", (key, u)) for u in _units(c, v)]


def _vector_plausible(vals: Array, lo: Array, hi: Array) -> bool:
    """A load along gravity must pull; a fitted vector must bend the robot (lateral)."""
    if len(vals) != 3:
        return _some_positive(vals, lo, hi)
    norm = float(np.linalg.norm(vals))
    return _inside(vals, lo, hi) and norm > 0 and float(np.hypot(vals[0], vals[1])) >= (
        MIN_LATERAL * norm)


# -- the records ----------------------------------------------------------------------------------

REGISTRY: dict[str, Effect] = {e.name: e for e in (
    Effect("friction", "Capstan coefficient mu of the tendons on their guides", spec=True,
           params=("mu",), keys=("model.friction",), valid=(0.0, 10.0), lower=0.0,
           upper=2.0, typical=0.05),
    Effect("stretch", "tendon compliance: elongation per tension scale", "mm^2", spec=True,
           params=("c",), keys=("model.stretch",), valid=(0.0, 1e6), lower=0.0, upper=1e5,
           typical=1.0),
    Effect("sensor_pose", "registration of the sensor frame to the base frame", "mm, deg",
           spec=True, params=("x", "y", "z", "rx", "ry", "rz", "arc_offset"),
           keys=("sensor.position.x", "sensor.position.y", "sensor.position.z",
                 "sensor.rotation.x", "sensor.rotation.y", "sensor.rotation.z",
                 "sensor.arc_offset"),
           lower=(-100.0, -100.0, -100.0, -180.0, -180.0, -180.0, -50.0),
           upper=(100.0, 100.0, 100.0, 180.0, 180.0, 180.0, 50.0), typical=1.0),
    Effect("gravity", "link weight / joint stiffness", "rad/mm", spec=True,
           params=("wx", "wy", "wz"), valid=(-1.0, 1.0), lower=-5e-3, upper=5e-3,
           typical=1e-4, along_gravity=True, applies=_gravity,
           enters=_load_entries("link_weight"), plausible=_vector_plausible,
           separate_by=(("sensor.rotation", "a second recording with the base turned "
                         "(another mounting orientation)"),
                        ("effects.payload", "a second base orientation or a known payload"))),
    Effect("payload", "tip force / joint stiffness", "rad/mm", spec=True,
           params=("px", "py", "pz"), valid=(-1.0, 1.0), lower=-5e-3, upper=5e-3,
           typical=1e-4, along_gravity=True, applies=_payload,
           enters=_load_entries("tip_force"), plausible=_vector_plausible,
           separate_by=(("sensor.rotation", "a second recording with the base turned"),)),
    Effect("dead_band", "slack each tendon takes up before it engages", "mm", spec=True,
           layout="per_tendon", valid=(0.0, 100.0), lower=0.0, upper=5.0, typical=0.2,
           applies=_dead_band,
           enters=lambda c, v: [("offsets", -np.eye(len(c.tendons))[p]) for p in range(len(v))],
           plausible=_some_positive, excludes=("pretension",),
           separate_by=(("sensor.rotation", "pulls of every tendon from zero"),)),
    Effect("backlash", "actuator play on reversal", "mm", spec=True, params=("width",),
           valid=(0.0, 100.0), lower=0.0, upper=5.0, typical=0.2, applies=_backlash,
           plausible=_some_positive),
    Effect("stiffness_gradient", "joint stiffness 1 + g x, base to tip", spec=True,
           params=("g",), valid=(-0.95, 100.0), lower=-0.9, upper=4.0, typical=0.1,
           applies=_stiffness_gradient,
           plausible=lambda v, lo, hi: _inside(v, lo, hi) and abs(float(v[0])) >= MIN_GRADIENT,
           separate_by=(("effects.segment_stiffness", "a segment's shape along the fibre "
                         "(FBG), not only the tip"),)),
    Effect("link_length", "links (1 + e) times their nominal length", spec=True,
           params=("e",), valid=(-0.5, 0.5), lower=-0.3, upper=0.3, typical=0.01,
           applies=_link_length,
           separate_by=(("sensor.position", "a tip at a known arc length (meta.yaml "
                         "fibre_ends_at_tip) or a measured marker stalk"),
                        ("sensor.arc_offset", "a fibre whose end is at the tip (meta.yaml "
                         "fibre_ends_at_tip)"),
                        ("effects.tip_marker", "an FBG along the robot, or a measured "
                         "stalk"))),
    Effect("pretension", "preload x compliance of each segment's tendons at zero "
           "displacement: the length each is pulled past its free length; it acts only "
           "through model.stretch (an inextensible pretensioned tendon would lock the "
           "robot)", "mm", layout="per_segment", valid=(0.0, 100.0), lower=0.0, upper=20.0,
           typical=0.2, applies=_pretension,
           enters=lambda c, v: [("offsets", (c.tendon_segment == p).astype(float))
                                for p in range(len(v))],
           plausible=_some_positive, excludes=("dead_band",),
           separate_by=(("model.stretch", "pay-outs beyond the preload (negative "
                         "displacements that slacken a tendon)"),
                        ("effects.dead_band", "pay-outs and pulls of the same tendon"))),
    Effect("segment_stiffness", "joint stiffness of segment s, (1 + e) times segment 1's",
           layout="per_later_segment", valid=(-0.95, 100.0), lower=-0.9, upper=9.0,
           typical=0.1, applies=_segment_stiffness, min_segments=2,
           enters=lambda c, v: [("stiffness", (c.link_segment == p + 1) / (1.0 + v[p]))
                                for p in range(len(v))],
           plausible=lambda v, lo, hi: _inside(v, lo, hi) and float(np.abs(v).max()) >= (
               MIN_SEGMENT_STIFFNESS),
           separate_by=(("model.stretch", "pulls of one segment with the others held"),)),
    Effect("segment_stretch", "tendon compliance of segment s beyond model.stretch "
           "(longer, distal tendons stretch more)", "mm^2", layout="per_later_segment",
           valid=(-1e6, 1e6), lower=-1e4, upper=1e4, typical=1.0, applies=_segment_stretch,
           min_segments=2,
           enters=lambda c, v: [("extra_stretch", (c.tendon_segment == p + 1).astype(float))
                                for p in range(len(v))],
           separate_by=(("effects.segment_stiffness", "shapes at the same bend under "
                         "different loads (antagonists pulled together)"),)),
    Effect("rest_bend", "the unloaded robot's bend: every joint's angle with no tendon "
           "pulling (a backbone that has taken a set, disks stacked askew), about its x "
           "and y axes", "deg per joint", params=("x", "y"), valid=(-45.0, 45.0),
           lower=-2.0, upper=2.0, typical=0.05, applies=_rest_bend, enters=_rest_entries,
           plausible=lambda v, lo, hi: _inside(v, lo, hi) and float(np.hypot(*v)) >= (
               MIN_REST_BEND_DEG),
           separate_by=(("sensor.rotation", "shapes bent both ways from straight (a turned "
                         "sensor turns every shape alike; a rest bend adds the same joint "
                         "angles to each)"),
                        ("effects.gravity", "a second base orientation"))),
    Effect("joint_friction", "Coulomb friction in every universal joint: its friction "
           "torque over the joint stiffness, the angle a joint lags its load by; along a "
           "sequence a joint sticks where it was until its load moves further (hysteresis "
           "with no tendon involved)", "deg", params=("lag",), valid=(0.0, 45.0), lower=0.0,
           upper=3.0, typical=0.2, applies=_joint_friction, secant=True,
           enters=lambda c, v: [("lag", None)],
           plausible=lambda v, lo, hi: _some_positive(v, lo, hi) and float(v[0]) >= (
               MIN_JOINT_FRICTION_DEG),
           separate_by=(("model.friction", "slow pulls at low tension, where tendon "
                         "friction (proportional to tension) vanishes and joint friction "
                         "does not"),
                        ("effects.backlash", "reversals of one tendon with the others "
                         "slack"))),
    Effect("tip_marker", "tracked marker offset from the tip, last link's frame (only "
           "tip-only data see it; their calibration fits it with the registration)", "mm",
           params=("x", "y", "z"), valid=(-1000.0, 1000.0), lower=-50.0, upper=50.0,
           typical=0.5, applies=_tip_marker, tip_only=True,
           enters=lambda c, v: [("marker", a) for a in range(3)],
           plausible=lambda v, lo, hi: _inside(v, lo, hi) and float(np.linalg.norm(v)) >= (
               MIN_MARKER_MM),
           separate_by=(("sensor.position", "shapes bent in several directions (the stalk "
                         "turns with the last link)"),)),
)}

#: Effect names of SPEC section 5 (the registry knows more).
SPEC_EFFECTS = tuple(name for name, e in REGISTRY.items() if e.spec)
#: Base parameters (``model.friction``, ``model.stretch``, the sensor registration).
BASE_EFFECTS = tuple(name for name, e in REGISTRY.items() if e.base)
#: Effects whose fitted parameters enter the equilibrium in closed form.
ANALYTIC = tuple(name for name, e in REGISTRY.items() if e.enters is not None)


def segment_index(end_links: Array, n: int) -> tuple[Array, Array]:
    """Segments from the tendons' end links (1-based): each tendon's segment (m,) and each
    link's (n,), 0-based, base to tip. Links past the last end belong to the last segment."""
    ends = np.unique(np.asarray(end_links, dtype=int))
    tendon = np.searchsorted(ends, np.asarray(end_links, dtype=int))
    link = np.minimum(np.searchsorted(ends, np.arange(1, n + 1), side="left"), len(ends) - 1)
    return tendon, link


def segment_names(count: int, first: int = 1) -> tuple[str, ...]:
    return tuple(f"seg{s}" for s in range(first, count + 1))


def apply(chain: Chain, values: dict[str, Array], *, gravity: Array | None = None,
          rescale: Callable[[float], Chain] | None = None) -> tuple[Chain, CommandEffects]:
    """The one place effects enter the model: ``chain`` (a ``Chain`` without effects) with
    the effects ``values`` applied, and the command-side effects.

    ``values[name]`` holds the effect's parameters in the order of its record's stored keys
    (per tendon for ``dead_band``); ``gravity`` and ``payload`` take a base-frame vector (3,)
    or one number along the unit ``gravity`` direction. ``rescale(factor)`` returns the
    chain with every link ``factor`` times as long (the way points follow the links, which
    only the description knows), for ``link_length``, which is applied first.
    """
    unknown = [name for name in values if name not in REGISTRY]
    if unknown:
        raise ValueError(f"unknown effect {unknown[0]!r}")
    build = Build(chain, Context.of(chain, gravity), rescale)
    order = sorted((name for name in values if REGISTRY[name].applies is not None),
                   key=lambda name: name != "link_length")  # geometry first: the rest is on it
    for name in order:
        applies = REGISTRY[name].applies
        assert applies is not None
        applies(build, np.asarray(values[name], dtype=float))
    if build.stiffness is not None:
        build.changes["joint_stiffness"] = build.stiffness
    m = len(build.chain.tendon_names) or build.chain.n_tendons
    commands = CommandEffects(np.zeros(m) if build.dead_band is None else build.dead_band,
                              build.backlash, build.pretension)
    out = build.chain.replace(**build.changes) if build.changes else build.chain
    return out, commands


def from_description(effects: dict[str, dict[str, float]], tendons: tuple[str, ...] | list[str],
                     segments: int = 1) -> dict[str, Array]:
    """``model.effects`` of a description -> parameter vectors for ``apply`` (a stored
    parameter left out is 0)."""
    out: dict[str, Array] = {}
    for name, params in effects.items():
        record = REGISTRY[name]
        keys = record.stored_keys(tendons, segments)
        out[name] = np.array([float(params.get(k, 0.0)) for k in keys])
    return out


def library(tendons: tuple[str, ...], gravity_known: bool, segments: int = 1,
            tip_only: bool = False) -> dict[str, EffectSpec]:
    """The candidate effects (fit views) for a robot with these tendons and segments;
    ``tip_marker`` only for tip-only data (an FBG has no marker)."""
    context = _context(tendons, gravity_known, segments, tip_only)
    return {name: e.fit_spec(context) for name, e in REGISTRY.items() if e.candidate(context)}


def fit_spec(name: str, tendons: tuple[str, ...], gravity_known: bool = False,
             segments: int = 1, tip_only: bool = False) -> EffectSpec:
    """One effect's fit view (``library``'s entry), whether or not it is a candidate."""
    return REGISTRY[name].fit_spec(_context(tendons, gravity_known, segments, tip_only))


def _context(tendons: tuple[str, ...], gravity_known: bool, segments: int, tip_only: bool
             ) -> Context:
    # Only the counts matter to the fit views: a segment per tendon group, gravity along z.
    seg = np.minimum(np.arange(len(tendons)), segments - 1)
    return Context(tuple(tendons), seg, np.arange(segments),
                   np.array([0.0, 0.0, -1.0]) if gravity_known else None, tip_only)
