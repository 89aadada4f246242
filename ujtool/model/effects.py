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
- ``friction``, ``stretch``, ``sensor_pose``: the base parameters, candidates only when the
  base calibration left them out.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .kinematics import cross, joint_torques, link_frames

Array = NDArray[Any]  # float arrays; masks share the alias (numpy dtypes are not the point here)


def _load_torques(chain: object, qs: Array) -> Array:
    """Generalized torques of the external loads for a batch of states (B, 2n) -> (B, 2n)."""
    lengths: Array = np.asarray(chain.link_lengths, dtype=np.float64)  # type: ignore[attr-defined]
    B, n = qs.shape[0], len(lengths)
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
    a deferred Jacobian d/dq by central differences, all perturbations in one batch (the
    loads need forward kinematics; the tendon terms do not)."""
    q = np.asarray(q, dtype=float)

    def jacobian() -> Array:
        h = 1e-7
        eye = np.eye(len(q)) * h
        both = _load_torques(chain, np.concatenate([q + eye, q - eye]))
        return ((both[: len(q)] - both[len(q):]) / (2 * h)).T

    return _load_torques(chain, q[None, :])[0], jacobian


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


def library(tendons: tuple[str, ...], gravity_known: bool) -> dict[str, EffectSpec]:
    """The candidate effects for a robot with these tendons."""
    m = len(tendons)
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
    return {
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
    }
