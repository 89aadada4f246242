"""Built-in command sequences (trajectory presets): what `simulate` and `actuate
--trajectory` run, each with pulls and releases so that friction shows."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentError

Array = NDArray[Any]
#: Most control samples (poses) any planned sequence may hold.
MAX_SAMPLES = 5_000_000

def _ramp(peak: float, steps: int) -> Array:
    up = np.linspace(0.0, peak, steps)
    return np.concatenate([up, up[-2::-1]])


def _path(knots: Iterable[float], steps: int) -> Array:
    """Piecewise-linear profile through ``knots``, ``steps`` samples per leg (shared ends)."""
    k = list(knots)
    legs = [np.linspace(k[i], k[i + 1], steps)[1 if i else 0:] for i in range(len(k) - 1)]
    return np.concatenate(legs)


def trajectory_preset(name: str, tendons: list[str], peak: float, steps: int = 8,
                      segments: list[list[int]] | None = None) -> Array:
    """Built-in displacement sequences (N, m) in mm, each with pulls and releases.

    ``single``: each tendon pulled to ``peak`` and released in turn; ``combined``: pairs
    of neighbouring tendons and then all together, with reversals; ``mixed``: both, plus
    a partial reversal (pull, release half way, pull again) that separates friction from
    stretch; ``pull``: monotonic pulls only (no reversal: friction and stretch look alike).

    ``segments`` moves a multi-segment robot as its operators do, antagonistically: each
    tendon of each segment in turn pulled to ``peak`` while the segment's other tendons
    are paid out by half as much (they lengthen by about that as the segment bends, so
    they neither fight the pull nor go far slack), released back through zero into a
    small opposite bend and partly reversed; then one tendon of every segment together
    (a different azimuth in each, shifting round), with reversals. Tendons of the other
    segments stay at 0. ``segments`` (the argument) lists each segment's tendon indices,
    base to tip (``Robot.segments``); without it every tendon is one segment's.
    """
    m = len(tendons)
    blocks: list[Array] = []

    def block(weights: Iterable[float], profile: Array) -> None:
        blocks.append(np.outer(profile, np.asarray(list(weights), dtype=float)))

    if name in ("single", "mixed"):
        for i in range(m):
            block(np.eye(m)[i], _ramp(peak, steps))
    if name in ("combined", "mixed"):
        for i in range(m):
            if m > 1:
                block(np.eye(m)[i] + np.eye(m)[(i + 1) % m], _ramp(0.6 * peak, steps))
        block(np.full(m, 0.5), _ramp(0.6 * peak, steps))
    if name == "mixed":
        zig = np.concatenate([np.linspace(0, peak, steps), np.linspace(peak, 0.4 * peak, steps)[1:],
                              np.linspace(0.4 * peak, 0.8 * peak, steps)[1:],
                              np.linspace(0.8 * peak, 0, steps)[1:]])
        block(np.eye(m)[-1] * 0.8 + np.eye(m)[0] * 0.2 if m > 1 else [1.0], zig)
    if name == "pull":
        # Monotonic: each tendon in turn rises to half the peak and stays there.
        held = np.zeros(m)
        for i in range(m):
            rise = np.outer(np.linspace(0, 0.5 * peak, steps), np.eye(m)[i])
            blocks.append(rise + held)
            held = held + 0.5 * peak * np.eye(m)[i]
    if name == "segments":
        groups = [list(g) for g in segments] if segments else [list(range(m))]

        def antagonistic(pulled: dict[int, int]) -> Array:
            """Weights: +1 on each segment's pulled tendon, -1/2 on its others."""
            w = np.zeros(m)
            for s, j in pulled.items():
                w[groups[s]] = -0.5
                w[j] = 1.0
            return w

        turn = _path([0.0, peak, -0.25 * peak, 0.35 * peak, 0.0], steps)
        for s, group in enumerate(groups):
            for j in group:
                block(antagonistic({s: j}), turn)
        together = _path([0.0, 0.6 * peak, 0.25 * peak, 0.5 * peak, 0.0], steps)
        for c in range(max(len(g) for g in groups)):
            block(antagonistic({s: g[(c + s) % len(g)] for s, g in enumerate(groups) if g}),
                  together)
    if not blocks:
        raise ArgumentError("trajectory", f"unknown preset; presets: {', '.join(PRESETS)} "
                            "(or a CSV file with time and tendon columns)", name)
    return np.vstack(blocks)


PRESETS = ("single", "combined", "mixed", "pull", "segments")
MAX_STEPS = 1000  # samples (poses) per ramp of a preset
