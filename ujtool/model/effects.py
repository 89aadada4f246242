"""The discrepancy library's terms in the estimation model (SPEC section 5 names).

Each effect is a small, named term with its parameters, bounds and the model change it
makes. Units are the model's: lengths in mm, loads divided by the joint stiffness (so a
weight W in N over a stiffness k in N mm/rad is ``W / k`` in rad/mm: the joint angle per
mm of lever arm it causes).

- ``gravity``: every link's weight at its centre, ``w * g_hat`` (w in rad/mm);
  the direction from meta.yaml, or fitted as a vector when unknown.
- ``payload``: a force at the tip, ``p * g_hat`` (or a fitted vector), rad/mm.
- ``dead_band``: slack each tendon takes up before it engages, mm per tendon.
- ``backlash``: actuator play on reversal, mm (a play operator of that width).
- ``stiffness_gradient``: joint stiffness ``1 + g x`` along the chain (x = 0 base, 1 tip).
- ``link_length``: every link ``(1 + e)`` times its nominal length.
- ``pretension``: per segment, the length (mm) each of its tendons is pulled past its free
  length at zero displacement, i.e. preload force x tendon compliance. It is the negative
  side of ``dead_band``: a paid-out tendon stays taut until the offset is used up. It acts
  only through ``model.stretch`` (an inextensible pretensioned tendon would lock the robot).
- ``segment_stiffness``: joint stiffness of segment s (2..S) ``(1 + e_s)`` times segment
  1's (segment 1 is the reference: a common scale of all joints only rescales tensions).
- ``segment_stretch``: compliance (mm^2) added to the tendons of segment s (2..S), beyond
  ``model.stretch`` (longer, distal tendons stretch more).
- ``tip_marker``: a tracked marker on a stalk, offset (mm) in the last link's frame from the
  tip; only tip-only data see it (tip-only calibration fits it with the registration).
- ``friction``, ``stretch``, ``sensor_pose``: the base parameters, candidates only when the
  base calibration left them out.

Segments are the groups of tendons that end at the same link (``end_link``), base to tip;
segment s holds the links up to its end link. Per-segment parameters are named ``seg1``,
``seg2``, ...; a robot whose tendons all end at the tip has one segment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .kinematics import cross, joint_axes, joint_torques, link_frames

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)


def load_torques(chain: object, qs: Array) -> Array:
    """Generalized torques of the external loads for a batch of states (B, 2n) -> (B, 2n)."""
    lengths: Array = np.asarray(chain.link_lengths, dtype=np.float64)  # type: ignore[attr-defined]
    B, n = qs.shape[0], len(lengths)
    if B == 1:  # one state (every Newton step): the lean single-state kinematics
        frames, origins = (a[None] for a in link_frames(qs[0], lengths))
    else:
        frames, origins = link_frames(qs, lengths)
    per_link = np.zeros((B, n, 3))
    per_force = np.zeros((B, n, 3))
    weight = chain.link_weight  # type: ignore[attr-defined]
    if weight is not None:
        centres = origins[:, :-1] + 0.5 * frames[:, :, :, 2] * lengths[None, :, None]
        per_link += cross(centres, weight)
        per_force += weight
    tip = chain.tip_force  # type: ignore[attr-defined]
    if tip is not None:
        per_link[:, -1] += cross(origins[:, -1], tip)
        per_force[:, -1] += tip
    moment = (np.cumsum(per_link[:, ::-1], axis=1)[:, ::-1]
              - cross(origins[:, :-1], np.cumsum(per_force[:, ::-1], axis=1)[:, ::-1]))
    return joint_torques(moment, qs, frames)


def external_torque(chain: object, q: Array) -> tuple[Array, Callable[[], Array]]:
    """Generalized torques (2n,) of the link weights and tip force (rad, per stiffness), and
    a deferred analytic Jacobian d/dq (see ``load_jacobian``)."""
    q = np.asarray(q, dtype=float)
    return load_torques(chain, q[None, :])[0], lambda: load_jacobian(chain, q)


@lru_cache(maxsize=8)
def _upper(size: int) -> Array:
    """Mask of the upper triangle with its diagonal (u <= v), (size, size)."""
    return np.triu(np.ones((size, size), dtype=bool))


def load_jacobian(chain: object, q: Array) -> Array:
    """d(generalized load torques)/dq (2n, 2n), in closed form.

    The loads are constant world-frame forces f_i at points c_i (link centres, the tip), so
    ``tau_j = sum_i f_i . dc_i/dq_j`` (the Jacobian transpose) and its derivative is
    ``sum_i f_i . d2c_i/dq_l dq_j``. For a serial chain with axis a_j through p_j,
    ``d2c/dq_l dq_j = a_u x (a_v x (c - p_v))`` with u the proximal and v the distal axis of
    the two (the distal axis turns with the proximal one; both of a joint's axes pass
    through its centre, the second turning with the first), which makes the matrix
    symmetric. Expanding the double cross product, the sum over the points distal to v
    needs only suffix sums of f, f c' and f . c: three (2n x 3)(3 x 2n) products instead of
    4n more kinematic passes.
    """
    lengths: Array = np.asarray(chain.link_lengths, dtype=float)  # type: ignore[attr-defined]
    n = len(lengths)
    frames, origins = link_frames(q, lengths)
    forces = np.zeros((n, 3))         # per link (the tip force rides on link n)
    points_f = np.zeros((n, 3, 3))    # sum f c' per link
    f_dot_c = np.zeros(n)
    weight = chain.link_weight  # type: ignore[attr-defined]
    if weight is not None:
        w = np.asarray(weight, dtype=float)
        centres = origins[:-1] + 0.5 * frames[:, :, 2] * lengths[:, None]
        forces += w
        points_f += w[None, :, None] * centres[:, None, :]
        f_dot_c += centres @ w
    tip = chain.tip_force  # type: ignore[attr-defined]
    if tip is not None:
        f = np.asarray(tip, dtype=float)
        forces[-1] += f
        points_f[-1] += np.outer(f, origins[-1])
        f_dot_c[-1] += f @ origins[-1]
    # suffix sums: everything on links k..n (distal to joint k, 0-based)
    S_f = np.cumsum(forces[::-1], axis=0)[::-1]
    S_fc = np.cumsum(points_f[::-1], axis=0)[::-1]
    S_fdc = np.cumsum(f_dot_c[::-1])[::-1]
    axis_a, axis_b = joint_axes(q, frames)
    axes = np.empty((2 * n, 3))
    axes[0::2], axes[1::2] = axis_a, axis_b
    k = np.repeat(np.arange(n), 2)   # axis v belongs to joint k[v]: links k..n are distal
    p = origins[:-1][k]              # (2n, 3) the centre each axis passes through
    # For the pair (u proximal, v distal), with the suffix sums taken from v's joint:
    # sum_i f_i . (a_u x (a_v x (c_i - p_v)))
    #   = a_u . (S_fc' a_v) - (S_f . a_v)(a_u . p_v) - (a_u . a_v)(S_fdc - S_f . p_v)
    X = np.einsum("vji,vj->vi", S_fc[k], axes)           # S_fc' a_v: (2n, 3)
    along = np.einsum("vi,vi->v", S_f[k], axes)           # S_f . a_v
    rest = S_fdc[k] - np.einsum("vi,vi->v", S_f[k], p)    # S_fdc - S_f . p_v
    upper = axes @ X.T - (axes @ p.T) * along - (axes @ axes.T) * rest  # valid for u <= v
    return np.where(_upper(2 * n), upper, upper.T)


def segment_index(end_links: Array, n: int) -> tuple[Array, Array]:
    """Segments from the tendons' end links (1-based): each tendon's segment (m,) and each
    link's (n,), 0-based, base to tip. Links past the last end belong to the last segment."""
    ends = np.unique(np.asarray(end_links, dtype=int))
    tendon = np.searchsorted(ends, np.asarray(end_links, dtype=int))
    link = np.minimum(np.searchsorted(ends, np.arange(1, n + 1), side="left"), len(ends) - 1)
    return tendon, link


def segment_names(count: int, first: int = 1) -> tuple[str, ...]:
    return tuple(f"seg{s}" for s in range(first, count + 1))


# Softest a joint may become under a stiffness gradient (relative to the uniform 1).
MIN_RELATIVE_STIFFNESS = 0.05


def stiffness_profile(gradient: float, n: int) -> Array:
    """Relative joint stiffness ``1 + g x`` (x = 0 at joint 1, 1 at joint n), kept above
    MIN_RELATIVE_STIFFNESS; shape (n,)."""
    x = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
    return np.maximum(1.0 + gradient * x, MIN_RELATIVE_STIFFNESS)


@dataclass(frozen=True)
class CommandEffects:
    """The actuator-side effects: what of a commanded displacement reaches the tendons."""

    dead_band: Array  # (m,) mm taken up before each tendon engages
    backlash: float   # mm of play, taken up on every reversal
    pretension: Array | None = None  # (m,) mm each tendon is pulled past its free length

    @property
    def offset(self) -> Array:
        """What every command is shifted by (m,), mm: pretension minus dead band."""
        return (0.0 if self.pretension is None else self.pretension) - self.dead_band

    def sequence(self, commanded: Array) -> Array:
        """Commands (N, m) in time order -> what reaches the robot (the play in memory)."""
        return play_operator(commanded, self.backlash) + self.offset

    def single(self, commanded: Array, gamma: Array) -> Array:
        """One command (m,) reached in the direction ``gamma`` (+1 pulling, -1 releasing):
        the play is taken up in that direction."""
        return commanded - 0.5 * self.backlash * gamma + self.offset


def apply(chain: Any, values: dict[str, Array], *, gravity: Array | None = None,
          rescale: Callable[[float], Any] | None = None) -> tuple[Any, CommandEffects]:
    """The one place effects enter the model: ``chain`` (a ``Chain`` without effects) with
    the effects ``values`` applied, and the command-side effects.

    ``values[name]`` holds the effect's parameters in the order of ``EFFECT_PARAMS`` (per
    tendon for ``dead_band``); ``gravity`` and ``payload`` take a base-frame vector (3,) or
    one number along the unit ``gravity`` direction. ``rescale(factor)`` returns the chain
    with every link ``factor`` times as long (the way points follow the links, which only
    the description knows), for ``link_length``.
    """
    changes: dict[str, object] = {}
    if "link_length" in values:
        if rescale is None:
            raise ValueError("link_length needs rescale")
        chain = rescale(1.0 + float(values["link_length"][0]))
    tendon_seg, link_seg = segment_index(chain.end_links, chain.n_joints)
    if "stiffness_gradient" in values or "segment_stiffness" in values:
        k = stiffness_profile(float(values.get("stiffness_gradient", [0.0])[0]), chain.n_joints)
        if "segment_stiffness" in values:
            scale = np.concatenate([[0.0], np.asarray(values["segment_stiffness"], float)])
            k = np.maximum(k * (1.0 + scale[link_seg]), MIN_RELATIVE_STIFFNESS)
        changes["joint_stiffness"] = k
    if "segment_stretch" in values:
        extra = np.concatenate([[0.0], np.asarray(values["segment_stretch"], float)])
        changes["extra_stretch"] = extra[tendon_seg]
    if "tip_marker" in values:
        changes["marker"] = np.asarray(values["tip_marker"], dtype=float)
    for name, key in (("gravity", "link_weight"), ("payload", "tip_force")):
        if name in values:
            v = np.asarray(values[name], dtype=float)
            if v.size == 1:
                if gravity is None:
                    raise ValueError(f"{name} as one number needs the gravity direction")
                v = float(v[0]) * np.asarray(gravity, dtype=float)
            changes[key] = v
    m = len(chain.tendon_names)
    dead = np.asarray(values.get("dead_band", np.zeros(m)), dtype=float)
    backlash = float(values["backlash"][0]) if "backlash" in values else 0.0
    pre = (np.asarray(values["pretension"], dtype=float)[tendon_seg] if "pretension" in values
           else None)
    return ((chain.replace(**changes) if changes else chain),
            CommandEffects(dead, backlash, pre))


#: Parameters of each effect as a description stores them under ``model.effects``
#: (dead_band: one per tendon, named by the tendon; the per-segment ones: see PER_SEGMENT).
EFFECT_PARAMS: dict[str, tuple[str, ...]] = {
    "gravity": ("wx", "wy", "wz"), "payload": ("px", "py", "pz"), "dead_band": (),
    "backlash": ("width",), "stiffness_gradient": ("g",), "link_length": ("e",),
    "pretension": (), "segment_stiffness": (), "segment_stretch": (),
    "tip_marker": ("x", "y", "z"),
}
#: Per-segment effects and their first segment (segment 1 is the reference of the others).
PER_SEGMENT = {"pretension": 1, "segment_stiffness": 2, "segment_stretch": 2}


def param_names(name: str, tendons: tuple[str, ...] | list[str], segments: int
                ) -> tuple[str, ...]:
    """The parameter keys of effect ``name`` for a robot with these tendons and segments."""
    if name in PER_SEGMENT:
        return segment_names(segments, PER_SEGMENT[name])
    return EFFECT_PARAMS[name] or tuple(tendons)


def from_description(effects: dict[str, dict[str, float]], tendons: tuple[str, ...] | list[str],
                     segments: int = 1) -> dict[str, Array]:
    """``model.effects`` of a description -> parameter vectors for ``apply``."""
    out: dict[str, Array] = {}
    for name, params in effects.items():
        if name not in EFFECT_PARAMS:
            continue  # base parameters (friction, stretch, sensor_pose) live elsewhere
        keys = param_names(name, tendons, segments)
        out[name] = np.array([float(params.get(k, 0.0)) for k in keys])
    return out


def play_operator(commanded: Array, width: float) -> Array:
    """Actuator output through play of ``width`` (mm): lags width/2 behind while moving,
    holds on reversal until the play is taken up. (N, m) -> (N, m)."""
    table = np.asarray(commanded, dtype=float)
    if width <= 0 or len(table) == 0:
        return table.copy()
    out = np.empty_like(table)
    half = width / 2.0
    state = np.where(np.isfinite(table[0]), table[0] - half, 0.0)
    for k, row in enumerate(table):
        finite = np.isfinite(row)
        state = np.where(finite, np.clip(state, row - half, row + half), state)
        out[k] = np.where(finite, state, row)
    return out


@dataclass(frozen=True)
class EffectSpec:
    """One candidate effect: its parameters (names, bounds, typical size) and meaning."""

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


def library(tendons: tuple[str, ...], gravity_known: bool, segments: int = 1,
            tip_only: bool = False) -> dict[str, EffectSpec]:
    """The candidate effects for a robot with these tendons and segments; ``tip_marker``
    only for tip-only data (an FBG has no marker)."""
    m = len(tendons)
    S = segments
    vec = ("x", "y", "z")
    grav = (EffectSpec("gravity", ("w",), (0.0,), (5e-3,), (1e-4,), "rad/mm",
                       "link weight / joint stiffness along the known gravity direction")
            if gravity_known else
            EffectSpec("gravity", tuple(f"w{a}" for a in vec), (-5e-3,) * 3, (5e-3,) * 3,
                       (1e-4,) * 3, "rad/mm", "link weight / joint stiffness, a vector"))
    pay = (EffectSpec("payload", ("p",), (0.0,), (5e-3,), (1e-4,), "rad/mm",
                      "tip force / joint stiffness along the gravity direction")
           if gravity_known else
           EffectSpec("payload", tuple(f"p{a}" for a in vec), (-5e-3,) * 3, (5e-3,) * 3,
                      (1e-4,) * 3, "rad/mm", "tip force / joint stiffness, a vector"))
    out = {
        "gravity": grav,
        "payload": pay,
        "dead_band": EffectSpec("dead_band", tendons, (0.0,) * m, (5.0,) * m, (0.2,) * m,
                                "mm", "slack each tendon takes up before it engages"),
        "backlash": EffectSpec("backlash", ("width",), (0.0,), (5.0,), (0.2,), "mm",
                               "actuator play on reversal"),
        "stiffness_gradient": EffectSpec("stiffness_gradient", ("g",), (-0.9,), (4.0,),
                                         (0.1,), "-", "joint stiffness 1 + g x, base to tip"),
        "link_length": EffectSpec("link_length", ("e",), (-0.3,), (0.3,), (0.01,), "-",
                                  "links (1 + e) times their nominal length"),
        "pretension": EffectSpec("pretension", segment_names(S), (0.0,) * S, (20.0,) * S,
                                 (0.2,) * S, "mm", "preload x compliance of each segment's "
                                 "tendons at zero displacement"),
    }
    if S > 1:
        k = S - 1
        out["segment_stiffness"] = EffectSpec(
            "segment_stiffness", segment_names(S, 2), (-0.9,) * k, (9.0,) * k, (0.1,) * k, "-",
            "joint stiffness of segment s, (1 + e) times segment 1's")
        out["segment_stretch"] = EffectSpec(
            "segment_stretch", segment_names(S, 2), (-1e4,) * k, (1e4,) * k, (1.0,) * k,
            "mm^2", "tendon compliance of segment s beyond model.stretch")
    if tip_only:
        out["tip_marker"] = TIP_MARKER
    return out


#: The marker offset (tip-only calibration fits it as part of the registration).
TIP_MARKER = EffectSpec("tip_marker", ("x", "y", "z"), (-50.0,) * 3, (50.0,) * 3, (0.5,) * 3,
                        "mm", "tracked marker offset from the tip, last link's frame")
