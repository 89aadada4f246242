"""The sweep file (``SWEEP.yaml``): the base design, what varies, what is measured; read,
checked against the description before anything runs, and enumerated into designs.

A varied key is a dotted key of the description (``links.count``, ``joint.bend_limit``).
Items of a list are addressed by their name (``tendons.h1.radius``; servos by their
tendon, ``actuators.servos.h1.spool_radius``), by their index (``tendons.0.radius``) or all
at once (``tendons.*.radius``, one value for all). Its values are

- a list, or ``range: [start, stop, steps]`` (both ends included): a grid axis;
- ``normal: [mean, std]`` or ``uniform: [low, high]``: drawn, ``samples`` times per grid
  point. A parameter may itself be a list (``normal: [7.15, [0.02, 0.05]]``): a grid over
  the parameter, its column named ``<key>.std`` (or ``.mean``, ``.low``, ``.high``).

The designs are the grid's product (in the file's order of keys) times the samples. Each
design's draws come from its own seed (``seed``, its grid point, its sample), so a design's
values do not depend on how the sweep is split into tasks or resumed.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MAX_SEED, ArgumentError, DescriptionError, argument, show
from ..io.description import Robot, load_description, parse_description
from ..io.keys import assign, item_name, select
from ..io.yamlio import parse_yaml, read_text
from ..shapes.workspace import MAX_SAMPLES as WORKSPACE_SAMPLES

#: What a sweep can measure, in the order of the result's columns.
MEASURES = ("workspace", "buildable", "helix", "tip_spread", "locomotion")
DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high")}
TOP_KEYS = ("base", "vary", "samples", "seed", "measure", *MEASURES)
#: Settings of each measure, with their defaults.
MEASURE_SETTINGS: dict[str, dict[str, Any]] = {
    "workspace": {"samples": 500, "seed": 0},
    "buildable": {},
    "helix": {"tube": None},
    "tip_spread": {"commands": None, "quantile": 0.95},
    "locomotion": {"tube": None, "slope": 0.0, "tube_material": "rubber",
                   "wall_friction": None, "frequency": 0.33, "amplitude_scale": 1.28,
                   "cycles": 2.0, "tether": True, "max_slope": False},
}
#: Designs a sweep runs unless asked for more (``max_designs``): about a day of the light
#: measures on one core; beyond, a study is a mistyped range more often than a plan.
DEFAULT_MAX_DESIGNS = 100_000
#: Designs a sweep runs at the most, whatever is asked.
MAX_DESIGNS = 100_000_000


class SweepError(DescriptionError):
    """A sweep file that cannot run: names the file and the key."""


@dataclass(frozen=True)
class Axis:
    """One varied key: ``values`` for a grid axis; for a distribution its ``kind`` and
    parameters, each a tuple of grid values (one value when fixed)."""

    key: str
    values: tuple[Any, ...] = ()
    kind: str | None = None
    params: tuple[tuple[float, ...], ...] = ()
    items: tuple[str, ...] = ()   # a drawn key with *: the keys drawn, one per item
    ranged: bool = False          # a grid from range: [start, stop, steps]

    @property
    def drawn(self) -> bool:
        return self.kind is not None

    def grid(self) -> list[tuple[str, tuple[Any, ...]]]:
        """(column, values) of the grid axes this key makes: itself, or the distribution's
        parameters that take several values."""
        if not self.drawn:
            return [(self.key, self.values)]
        names = DISTRIBUTIONS[self.kind]  # type: ignore[index]
        return [(f"{self.key}.{n}", p) for n, p in zip(names, self.params, strict=True)
                if len(p) > 1]

    def draw(self, rng: np.random.Generator, params: tuple[float, float]) -> float:
        a, b = params
        return float(rng.normal(a, b) if self.kind == "normal" else rng.uniform(a, b))

    def nominal(self, params: tuple[float, float]) -> float:
        """The value the distribution is centred on: the mean, or the interval's middle."""
        a, b = params
        return float(a if self.kind == "normal" else 0.5 * (a + b))


@dataclass(frozen=True)
class Design:
    """One design of the sweep: its number, grid point and sample, and the values of the
    varied keys (``values``: column -> value, including distribution parameters on the
    grid; ``updates``: dotted key -> value for the description)."""

    id: int
    point: int
    sample: int | None
    values: dict[str, Any]
    updates: dict[str, Any]
    nominal: dict[str, Any]


@dataclass
class SweepSpec:
    """A checked sweep: the base design, the axes, the samples and seed, the measures and
    their settings. ``from_file`` / ``from_mapping`` build it."""

    base: Robot
    axes: tuple[Axis, ...]
    measures: tuple[str, ...]
    settings: dict[str, dict[str, Any]]
    samples: int | None = None
    seed: int = 0
    source: str = "<sweep>"
    base_path: str = ""
    _base_data: dict[str, Any] = field(default_factory=dict, repr=False)

    # -- reading ------------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | Path, *, max_designs: int = DEFAULT_MAX_DESIGNS
                  ) -> SweepSpec:
        path = Path(path)
        doc = parse_yaml(read_text(path), str(path))
        return cls.from_mapping(doc.data, source=str(path), folder=path.parent,
                                max_designs=max_designs)

    @classmethod
    def from_mapping(cls, data: Any, *, source: str = "<sweep>", folder: Path | None = None,
                     base: Robot | None = None, max_designs: int = DEFAULT_MAX_DESIGNS
                     ) -> SweepSpec:
        """``data`` as read from SWEEP.yaml; ``base`` overrides its ``base:`` (a Robot
        already loaded); ``folder``: where a relative ``base`` path starts; a sweep of more
        than ``max_designs`` designs is refused before anything runs."""
        if isinstance(max_designs, bool) or not isinstance(max_designs, int) or not (
                1 <= max_designs <= MAX_DESIGNS):
            raise ArgumentError("max_designs", f"expected a whole number 1..{MAX_DESIGNS:,}, "
                                f"got {show(max_designs)}")
        if not isinstance(data, Mapping):
            raise SweepError(source, "", "expected a mapping with base, vary and measure")
        unknown = [k for k in data if k not in TOP_KEYS]
        if unknown:
            raise SweepError(source, str(unknown[0]), f"unknown key; valid: "
                             f"{', '.join(TOP_KEYS)}")
        base_path = ""
        if base is None:
            if "base" not in data or not isinstance(data["base"], str):
                raise SweepError(source, "base", "needed: the path of a robot description "
                                 "(YAML), relative to this file")
            resolved = Path(data["base"])
            if not resolved.is_absolute() and folder is not None:
                resolved = folder / resolved
            if not resolved.is_file():
                raise SweepError(source, "base", f"no such file: {show(str(resolved))}")
            base = load_description(resolved)
            base_path = str(resolved)
        samples = _count(data.get("samples"), source, "samples")
        seed = data.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise SweepError(source, "seed", f"expected a whole number 0..{MAX_SEED}, got "
                             f"{show(seed)}")
        measures = _measures(data.get("measure"), source)
        settings = {m: _settings(data.get(m), m, source) for m in MEASURES}
        for key in data:
            if key in MEASURES and key not in measures:
                raise SweepError(source, key, f"settings for a measure not in 'measure' "
                                 f"({', '.join(measures)})")
        base_data = base.model_dump(mode="python", exclude_none=True)
        vary = data.get("vary", {})
        if vary is None:
            vary = {}
        if not isinstance(vary, Mapping):
            raise SweepError(source, "vary", "expected a mapping of dotted keys to values")
        axes = tuple(_expand(_axis(str(k), v, source, max_designs), base_data)
                     for k, v in vary.items())
        _check_twice(axes, base_data, source)
        spec = cls(base, axes, measures, settings, samples, seed, source, base_path, base_data)
        spec._check_size(source, max_designs)
        spec._check(source)
        return spec

    # -- checks before anything runs ----------------------------------------------------------
    def _check_size(self, source: str, max_designs: int) -> None:
        """The study's size is known before anything runs: more than ``max_designs`` is
        refused with the count (before any design is made, or any value checked)."""
        total = self.size
        if total > max_designs:
            raise SweepError(source, "vary", _too_many(total, max_designs))
        if total == 0:
            raise SweepError(source, "vary", "no design: an axis has no values")

    def _check(self, source: str) -> None:
        drawn = [a for a in self.axes if a.drawn]
        if drawn and self.samples is None:
            raise SweepError(source, "samples", f"needed for the drawn key "
                             f"{drawn[0].key}: how many designs to draw per grid point")
        if self.samples is not None and not drawn:
            raise SweepError(source, "samples", "only for drawn keys (normal, uniform); "
                             "every grid point is one design")
        for axis in self.axes:
            where = f"vary.{axis.key}"
            current = self._lookup(axis.key, source)
            if axis.drawn:
                if isinstance(current, bool) or not isinstance(current, (int, float)):
                    raise SweepError(source, where, f"a distribution needs a number; the "
                                     f"description has {show(current)}")
                trial = [axis.nominal((p[0], p[1])) for p in itertools.product(*axis.params)]
            elif axis.ranged:  # a range's values lie between its ends: the ends tell
                trial = [axis.values[0], axis.values[-1]]
            else:
                trial = list(axis.values)
                if isinstance(current, int) and not isinstance(current, bool):
                    bad = [v for v in trial if isinstance(v, float) and not v.is_integer()]
                    if bad:
                        raise SweepError(source, where, f"a whole number is needed "
                                         f"(the description has {current}), got {bad[0]:g}")
            for value in trial:  # a value the key itself cannot take stops the sweep;
                try:            # one that clashes with another key is that design's error
                    self.robot({axis.key: value}, source=f"{source}: {where} = {show(value)}")
                except DescriptionError as exc:
                    if same_key(exc.key, axis.key):
                        said = (exc.message if exc.message.startswith("unknown key")
                                else f"{show(value)} is not valid: {exc.message}")
                        raise SweepError(source, where, said) from None
        if "tip_spread" in self.measures:
            self._check_commands(source)
        if "helix" in self.measures and self.settings["helix"]["tube"] is None:
            raise SweepError(source, "helix.tube", "needed: the inner diameter (mm) of the "
                             "tube the helix is measured in")
        if "locomotion" in self.measures and self.settings["locomotion"]["tube"] is None:
            raise SweepError(source, "locomotion.tube", "needed: the inner diameter (mm) of "
                             "the tube the robot rolls in")

    def _check_commands(self, source: str) -> None:
        commands = self.settings["tip_spread"]["commands"]
        names = self.base.tendon_names
        if not isinstance(commands, list) or not commands:
            raise SweepError(source, "tip_spread.commands", "needed: a list of commands, "
                             "each a mapping of tendon names to displacements (mm)")
        for k, cmd in enumerate(commands):
            where = f"tip_spread.commands[{k}]"
            if not isinstance(cmd, Mapping) or not cmd:
                raise SweepError(source, where, "expected a mapping of tendon names to mm")
            for name, value in cmd.items():
                if name not in names:
                    raise SweepError(source, f"{where}.{name}", f"unknown tendon; tendons: "
                                     f"{', '.join(names)}")
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value):
                    raise SweepError(source, f"{where}.{name}", f"expected mm, got "
                                     f"{show(value)}")
        q = self.settings["tip_spread"]["quantile"]
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not 0 < q < 1:
            raise SweepError(source, "tip_spread.quantile", f"expected a share between 0 "
                             f"and 1, got {show(q)}")

    def _lookup(self, key: str, source: str) -> Any:
        """The base description's value at ``key`` (the first, for ``*``); a key the
        description has no place for is an error naming what is there."""
        node: Any = self._base_data
        parts = key.split(".")
        for depth, part in enumerate(parts):
            where = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                items = select(node, part)
                if items is None:
                    names = [item_name(x) for x in node]
                    raise SweepError(source, f"vary.{key}", f"{where}: no such item; use a "
                                     f"name ({', '.join(n for n in names if n)}), an index "
                                     f"(0..{len(node) - 1}) or *")
                node = node[items[0]]
            elif isinstance(node, dict):
                if part not in node:
                    if depth == len(parts) - 1:
                        return None  # a key the description may add: parsing decides
                    raise SweepError(source, f"vary.{key}", f"{where}: the description has "
                                     f"no such key; there: {', '.join(map(str, node))}")
                node = node[part]
            else:
                raise SweepError(source, f"vary.{key}", f"{where}: {show(node)} has no keys")
        return node

    # -- designs ------------------------------------------------------------------------------
    @property
    def grid_axes(self) -> list[tuple[str, tuple[Any, ...], Axis]]:
        return [(col, vals, a) for a in self.axes for col, vals in a.grid()]

    @property
    def points(self) -> int:
        return math.prod(len(v) for _, v, _ in self.grid_axes)

    @property
    def size(self) -> int:
        return self.points * (self.samples or 1)

    @property
    def columns(self) -> list[str]:
        """The columns of the varied values, in order: the grid's, then the drawn keys
        (each item of a ``*`` key its own)."""
        cols = [col for col, _, _ in self.grid_axes]
        for a in self.axes:
            if a.drawn:
                cols.extend(a.items or (a.key,))
        return cols

    def designs(self) -> Iterator[Design]:
        """Every design, in order: the grid's product, each point's samples."""
        grid = self.grid_axes
        ident = 0
        for point, combo in enumerate(itertools.product(*(v for _, v, _ in grid))):
            values = dict(zip((c for c, _, _ in grid), combo, strict=True))
            fixed, params = {}, {}
            for a in self.axes:
                if not a.drawn:
                    fixed[a.key] = values[a.key]
                    continue
                names = DISTRIBUTIONS[a.kind]  # type: ignore[index]
                params[a.key] = tuple(values.get(f"{a.key}.{n}", p[0])
                                      for n, p in zip(names, a.params, strict=True))
            nominal = {**fixed, **{k: a.nominal(params[a.key]) for a in self.axes
                                   if a.drawn for k in (a.items or (a.key,))}}
            for sample in range(self.samples or 1):
                rng = np.random.default_rng([self.seed, point, sample])
                drawn = {k: a.draw(rng, params[a.key]) for a in self.axes if a.drawn
                         for k in (a.items or (a.key,))}
                yield Design(ident, point, sample if self.samples else None,
                             {**values, **drawn}, {**fixed, **drawn}, nominal)
                ident += 1

    def robot(self, updates: Mapping[str, Any], *, source: str = "<sweep>") -> Robot:
        """The base description with ``updates`` (dotted keys as in ``vary``) applied."""
        data = copy.deepcopy(self._base_data)
        for key, value in updates.items():
            assign(data, key, _plain(value))
        return parse_description(data, source=source)

    def fingerprint(self) -> str:
        """A hash of everything that decides the results (and ujtool's version): a results
        file written by another sweep, or another version, is not resumed."""
        from .. import __version__

        blob = json.dumps({"version": __version__, "base": self._base_data,
                           "axes": [vars(a) for a in self.axes],
                           "samples": self.samples, "seed": self.seed,
                           "measures": self.measures,
                           "settings": {m: self.settings[m] for m in self.measures}},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


# -- pieces ---------------------------------------------------------------------------------

def _count(value: Any, source: str, key: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_DESIGNS:
        raise SweepError(source, key, f"expected a whole number 1..{MAX_DESIGNS}, got "
                         f"{show(value)}")
    return value


def _measures(value: Any, source: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise SweepError(source, "measure", f"needed: a list of what to measure, from "
                         f"{', '.join(MEASURES)}")
    for m in value:
        if m not in MEASURES:
            raise SweepError(source, "measure", f"unknown measure {show(m)}; valid: "
                             f"{', '.join(MEASURES)}")
    if len(set(value)) != len(value):
        raise SweepError(source, "measure", "a measure is listed twice")
    return tuple(m for m in MEASURES if m in value)


def _settings(value: Any, measure: str, source: str) -> dict[str, Any]:
    known = MEASURE_SETTINGS[measure]
    if value is None:
        return dict(known)
    if not isinstance(value, Mapping):
        raise SweepError(source, measure, "expected a mapping of settings")
    for k in value:
        if k not in known:
            raise SweepError(source, f"{measure}.{k}", f"unknown setting; valid: "
                             f"{', '.join(known) or 'none'}")
    out = {**known, **value}
    if measure == "workspace":
        for k, top in (("samples", WORKSPACE_SAMPLES), ("seed", MAX_SEED)):
            v, low = out[k], 1 if k == "samples" else 0
            if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= top:
                raise SweepError(source, f"workspace.{k}", f"expected a whole number "
                                 f"{low}..{top:,}, got {show(v)}")
    if measure == "locomotion":
        _locomotion_settings(out, source)
    if measure == "helix" and out["tube"] is not None:
        v = out["tube"]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise SweepError(source, "helix.tube", f"expected a diameter in mm, got {show(v)}")
        out["tube"] = float(v)
    return out


def _locomotion_settings(out: dict[str, Any], source: str) -> None:
    """Check (in place) the locomotion measure's settings: numbers in their ranges."""
    from ..dynamics.contact import MATERIALS
    from ..dynamics.tube import MAX_BORE_MM, MAX_WALL_FRICTION

    ranges = {"tube": (0.0, MAX_BORE_MM, True), "slope": (-90.0, 90.0, False),
              "wall_friction": (0.0, MAX_WALL_FRICTION, False), "frequency": (0.0, 10.0, True),
              "amplitude_scale": (0.0, 10.0, True), "cycles": (0.0, 100.0, True)}
    for k, (low, high, open_low) in ranges.items():
        v = out[k]
        if v is None and k in ("tube", "wall_friction"):
            continue
        ok = (not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
              and (v > low if open_low else v >= low) and v <= high)
        if not ok:
            bound = f"{'>' if open_low else '>='} {low:g} and <= {high:g}"
            raise SweepError(source, f"locomotion.{k}", f"expected a number {bound}, got "
                             f"{show(v)}")
        out[k] = float(v)
    for k in ("max_slope", "tether"):
        if not isinstance(out[k], bool):
            raise SweepError(source, f"locomotion.{k}", f"expected true or false, got "
                             f"{show(out[k])}")
    if out["tube_material"] not in MATERIALS:
        raise SweepError(source, "locomotion.tube_material", f"expected one of "
                         f"{', '.join(MATERIALS)}, got {show(out['tube_material'])}")


def _too_many(total: int, max_designs: int) -> str:
    allow = (f", or allow them with {argument('max_designs')} {total}" if total <= MAX_DESIGNS
             else f" (no sweep runs more than {MAX_DESIGNS:,})")
    return f"{total:,} designs, more than the {max_designs:,} allowed; vary fewer values{allow}"


def _axis(key: str, value: Any, source: str, max_designs: int = MAX_DESIGNS) -> Axis:
    where = f"vary.{key}"
    if isinstance(value, list):
        if not value:
            raise SweepError(source, where, "an empty list: no design")
        for v in value:
            if not isinstance(v, (int, float, str)) or (isinstance(v, float)
                                                          and not math.isfinite(v)):
                raise SweepError(source, where, f"a grid value must be a number or a word, "
                                 f"got {show(v)}")
        return Axis(key, tuple(value))
    if not isinstance(value, Mapping) or len(value) != 1:
        raise SweepError(source, where, "expected a list, range: [start, stop, steps], "
                         "normal: [mean, std] or uniform: [low, high]")
    (kind, args), = value.items()
    if kind == "range":
        if not (isinstance(args, list) and len(args) == 3 and all(_number(a) for a in args)
                and float(args[2]).is_integer() and args[2] >= 1):
            raise SweepError(source, f"{where}.range", f"expected [start, stop, steps] with "
                             f"a whole number of steps >= 1, got {show(args)}")
        start, stop, steps = args[0], args[1], int(args[2])
        if steps > max_designs:  # before a value is made: 1e9 steps would not fit in memory
            raise SweepError(source, f"{where}.range", _too_many(steps, max_designs))
        values = np.linspace(start, stop, steps)
        if all(isinstance(a, int) for a in (start, stop)) and np.allclose(values,
                                                                            np.round(values)):
            return Axis(key, tuple(int(round(v)) for v in values), ranged=True)
        return Axis(key, tuple(float(v) for v in values), ranged=True)
    if kind in DISTRIBUTIONS:
        names = DISTRIBUTIONS[kind]
        if not isinstance(args, list) or len(args) != 2:
            raise SweepError(source, f"{where}.{kind}", f"expected [{', '.join(names)}], got "
                             f"{show(args)}")
        params = []
        for name, a in zip(names, args, strict=True):
            grid = a if isinstance(a, list) else [a]
            if not grid or not all(_number(x) for x in grid):
                raise SweepError(source, f"{where}.{kind}", f"{name}: expected a number or "
                                 f"a list of numbers, got {show(a)}")
            params.append(tuple(float(x) for x in grid))
        for pair in itertools.product(*params):
            if kind == "normal" and pair[1] < 0:
                raise SweepError(source, f"{where}.normal", f"std must be >= 0, got "
                                 f"{pair[1]:g}")
            if kind == "uniform" and not pair[0] <= pair[1]:
                raise SweepError(source, f"{where}.uniform", f"low must not exceed high, got "
                                 f"[{pair[0]:g}, {pair[1]:g}]")
        return Axis(key, kind=kind, params=tuple(params))
    raise SweepError(source, where, f"unknown {show(kind)}; valid: range, normal, uniform "
                     "(or a list)")


def _expand(axis: Axis, data: Any) -> Axis:
    """A drawn key with ``*``: the keys of every item it covers, each drawn on its own (a
    grid key with ``*`` sets one value for all)."""
    if not axis.drawn or "*" not in axis.key.split("."):
        return axis
    keys = [""]
    nodes = [data]
    for part in axis.key.split("."):
        nxt_keys, nxt_nodes = [], []
        for prefix, node in zip(keys, nodes, strict=True):
            if isinstance(node, list) and part == "*":
                for k, item in enumerate(node):
                    nxt_keys.append(f"{prefix}.{item_name(item) or k}")
                    nxt_nodes.append(item)
            elif isinstance(node, list):
                picked = select(node, part) or []
                nxt_keys += [f"{prefix}.{part}"] * len(picked)
                nxt_nodes += [node[k] for k in picked]
            else:
                nxt_keys.append(f"{prefix}.{part}")
                nxt_nodes.append(node.get(part) if isinstance(node, dict) else None)
        keys, nodes = nxt_keys, nxt_nodes
    return Axis(axis.key, axis.values, axis.kind, axis.params,
                tuple(k.lstrip(".") for k in keys), axis.ranged)


def _covered(key: str, data: Any) -> list[str]:
    """The concrete keys a dotted key sets in the base description (each item of a ``*``
    or a name by its index), for telling when two axes vary one key."""
    keys: list[tuple[str, ...]] = [()]
    nodes = [data]
    for part in key.split("."):
        nxt_keys, nxt_nodes = [], []
        for prefix, node in zip(keys, nodes, strict=True):
            if isinstance(node, list):
                for k in select(node, part) or []:
                    nxt_keys.append((*prefix, str(k)))
                    nxt_nodes.append(node[k])
            else:
                nxt_keys.append((*prefix, part))
                nxt_nodes.append(node.get(part) if isinstance(node, dict) else None)
        keys, nodes = nxt_keys, nxt_nodes
    return [".".join(k) for k in keys]


def _check_twice(axes: tuple[Axis, ...], data: Any, source: str) -> None:
    """No key may be varied twice, however it is named (``tendons.*.radius`` covers
    ``tendons.p0.radius``): one value would silently override the other."""
    seen: dict[str, str] = {}
    for axis in axes:
        for concrete in _covered(axis.key, data):
            if concrete in seen:
                other = seen[concrete]
                what = ("is varied twice" if other == axis.key else
                        f"is varied by vary.{other} already")
                raise SweepError(source, f"vary.{axis.key}", f"{what}; one would silently "
                                 "override the other: vary each key once")
            seen[concrete] = axis.key


def same_key(error_key: str, key: str) -> bool:
    """Whether a description error's key (``tendons[1].radius``) is the varied key
    (``tendons.h1.radius``, ``tendons.*.radius``): the same first and last part."""
    parts = error_key.replace("[", ".").replace("]", "").split(".")
    mine = key.split(".")
    return bool(error_key) and parts[0] == mine[0] and parts[-1] == mine[-1]


def _number(value: Any) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(value))


def _plain(value: Any) -> Any:
    """numpy scalars as Python numbers (the description's validators expect those)."""
    return value.item() if isinstance(value, np.generic) else value
