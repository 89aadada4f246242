"""What `design for-tube` searches: its variables, their bounds, and the user's narrowing of
them (``--vary KEY=LOW..HIGH``, ``--fix KEY=VALUE``), checked before any trial runs.

A variable is a dotted key of the robot description (``links.count``,
``actuators.servos.*.spool_radius``: one value for every servo, as in `sweep`) or one of the
search's own keys, which are not in the description:

- ``pitch_in_window``: where the helix pitch lies in the window of pitches the design can
  form pressing on the bore (``design.routing.pitch_window``): 0 the lowest pitch, where
  the joints reach their bend limit; 1 the highest, where the robot's length makes one turn.
  The window moves with the links, so a pitch in degrees would be out of reach for most
  designs; ``helix_pitch`` (deg) takes its place when varied or fixed;
- ``amplitude_factor``: the gait's amplitude over the pull whose helix just fits the bore
  (the one `design routing` finds);
- ``frequency``: the gait's frequency (Hz).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..errors import DescriptionError, InputError
from ..io.description import Robot

#: The search's own keys: the valid range of each (exclusive ends marked by the check).
OWN_KEYS: dict[str, tuple[float, float]] = {
    "pitch_in_window": (0.0, 1.0),
    "helix_pitch": (0.0, 90.0),
    "amplitude_factor": (0.5, 3.0),
    "frequency": (0.01, 5.0),
}
#: Keys `design routing` sets for every design: neither varied nor fixed by hand.
ROUTED = ("tendons", "manufacturing.tendon_passage")
SPOOL = "actuators.servos.*.spool_radius"
#: The robot's length stays within this factor of the base's, unless the links are fixed
#: or given bounds of the user's own.
LENGTH_FACTOR = (0.5, 1.5)


@dataclass(frozen=True)
class Variable:
    """One searched key, from ``low`` to ``high``; ``integer`` for a whole-number key;
    ``log`` searched on a log scale."""

    key: str
    low: float
    high: float
    integer: bool = False
    log: bool = False

    def distribution(self) -> Any:
        from optuna.distributions import FloatDistribution, IntDistribution

        if self.integer:
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(self.low, self.high, log=self.log)

    def to_json(self) -> dict[str, Any]:
        return {"key": self.key, "low": self.low, "high": self.high,
                "integer": self.integer, "log": self.log}


@dataclass(frozen=True)
class Space:
    """The variables searched, the keys held fixed (``fixed``: key -> value, description
    keys and the search's own), and the robot-length bounds (mm) that apply, if any."""

    variables: tuple[Variable, ...]
    fixed: dict[str, Any]
    length_mm: tuple[float, float] | None

    @property
    def keys(self) -> list[str]:
        return [v.key for v in self.variables]

    def distributions(self) -> dict[str, Any]:
        return {v.key: v.distribution() for v in self.variables}

    def values(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """A trial's values: its sampled ``params`` and the fixed keys."""
        return {**self.fixed, **{k: params[k] for k in self.keys}}

    def to_json(self) -> dict[str, Any]:
        return {"variables": [v.to_json() for v in self.variables], "fixed": dict(self.fixed),
                "robot_length_mm": None if self.length_mm is None else list(self.length_mm)}


def default_space(base: Robot) -> Space:
    """The variables searched unless narrowed: links count and length within ±50 % of the
    base's (and the robot's length too), where the pitch lies in its window, the spool
    radius from half to twice the base's, the amplitude factor 1.0..1.6 (1.28 presses the
    bundled robot's helix on the wall) and the frequency 0.1..1 Hz (log scale)."""
    count = base.links.count if base.links.count is not None else len(base.link_lengths)
    length = float(base.link_lengths.mean())
    spool = spool_radius(base)
    variables = [
        Variable("links.count", max(2, math.floor(count * 0.5)), math.ceil(count * 1.5),
                 integer=True),
        Variable("links.length", round(length * 0.5, 3), round(length * 1.5, 3)),
        Variable("pitch_in_window", 0.0, 1.0),
        Variable("amplitude_factor", 1.0, 1.6),
        Variable("frequency", 0.1, 1.0, log=True),
    ]
    if spool is not None:
        variables.insert(3, Variable(SPOOL, round(spool * 0.5, 3), round(spool * 2.0, 3)))
    lo, hi = LENGTH_FACTOR
    return Space(tuple(variables), {}, (base.length_mm * lo, base.length_mm * hi))


def spool_radius(base: Robot) -> float | None:
    """The base's spool radius (mm; its first servo's), or None without servos."""
    servos = base.actuators.servos if base.actuators is not None else []
    return float(servos[0].spool_radius) if servos else None


def parse_bounds(text: str) -> tuple[str, float, float]:
    """``KEY=LOW..HIGH`` -> (key, low, high); one-line InputError otherwise."""
    key, sep, rest = text.partition("=")
    low_text, dots, high_text = rest.partition("..")
    try:
        if not sep or not dots or not key.strip():
            raise ValueError
        low, high = float(low_text), float(high_text)
    except ValueError:
        raise InputError(f"--vary {text}: expected KEY=LOW..HIGH, e.g. "
                         "links.count=12..30") from None
    return key.strip(), low, high


def parse_fixed(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` -> (key, value: a number where it reads as one)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise InputError(f"--fix {text}: expected KEY=VALUE, e.g. links.count=20")
    try:
        number = float(value)
    except ValueError:
        return key.strip(), value.strip()
    return key.strip(), int(number) if number.is_integer() and "." not in value else number


def narrowed(base: Robot, space: Space, vary: Sequence[str], fix: Sequence[str]) -> Space:
    """``space`` with the user's ``--vary`` and ``--fix`` applied, each checked: a known
    key, its bounds in order and within the key's valid range. A link key the user bounds
    or fixes takes the robot-length bound away (the user's bounds rule)."""
    variables = {v.key: v for v in space.variables}
    fixed: dict[str, Any] = dict(space.fixed)
    length = space.length_mm
    for text in vary:
        key, low, high = parse_bounds(text)
        _check_key(key, f"--vary {text}")
        if not low < high:
            raise InputError(f"--vary {text}: LOW must be below HIGH (got {low:g}..{high:g}); "
                             f"to hold {key}, use --fix {key}=VALUE")
        integer = _integer(base, key)
        if integer and not (low.is_integer() and high.is_integer()):
            raise InputError(f"--vary {text}: {key} is a whole number; give whole bounds")
        for value in (low, high):
            _check_value(base, key, int(value) if integer else value, f"--vary {text}")
        variables.pop(_twin(key), None)
        fixed.pop(key, None)
        fixed.pop(_twin(key), None)
        old = variables.get(key)
        variables[key] = Variable(key, low, high, integer=integer,
                                  log=old.log if old is not None else False)
        if key.startswith("links."):
            length = None
    for text in fix:
        key, value = parse_fixed(text)
        _check_key(key, f"--fix {text}")
        _check_value(base, key, value, f"--fix {text}")
        variables.pop(key, None)
        variables.pop(_twin(key), None)
        fixed[key] = value
        if key.startswith("links."):
            length = None
    return replace(space, variables=tuple(variables.values()), fixed=fixed, length_mm=length)


def _twin(key: str) -> str:
    """The other form of the pitch: ``helix_pitch`` (deg) and ``pitch_in_window``."""
    return {"helix_pitch": "pitch_in_window", "pitch_in_window": "helix_pitch"}.get(key, "")


def _check_key(key: str, where: str) -> None:
    for routed in ROUTED:
        if key == routed or key.startswith(routed + "."):
            raise InputError(f"{where}: {key} is set by the routing of each design (design "
                             "routing); vary pitch_in_window or helix_pitch instead")


def _integer(base: Robot, key: str) -> bool:
    if key in OWN_KEYS:
        return False
    current = _lookup(base.model_dump(mode="python", exclude_none=True), key)
    return isinstance(current, int) and not isinstance(current, bool)


def _lookup(data: Any, key: str) -> Any:
    from ..io.keys import select

    node = data
    for part in key.split("."):
        if isinstance(node, list):
            picked = select(node, part)
            if not picked:
                return None
            node = node[picked[0]]
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            return None
    return node


def _check_value(base: Robot, key: str, value: Any, where: str) -> None:
    """A value the key itself cannot take is refused; one that clashes with another key
    of the base is that trial's reason (the search may move the other key)."""
    if key in OWN_KEYS:
        low, high = OWN_KEYS[key]
        if isinstance(value, str) or not low <= value <= high or not math.isfinite(value):
            raise InputError(f"{where}: {key} must be within {low:g}..{high:g}, got "
                             f"{value}")
        if key == "helix_pitch" and value in (low, high):
            raise InputError(f"{where}: helix_pitch must be between 0 and 90 deg (0 a flat "
                             f"circle, 90 straight), got {value:g}")
        return
    from .spec import same_key

    try:
        base.with_updates({key: value})
    except DescriptionError as exc:
        if exc.message.startswith("unknown key") or same_key(exc.key, key):
            raise InputError(f"{where}: {exc.key}: {exc.message}") from None
    except InputError as exc:  # a list part that picks no item
        raise InputError(f"{where}: {exc}") from None
