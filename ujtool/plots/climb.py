"""The picture of `design for-tube`: every trial's climbing speed against its servo torque
fraction, the feasible ones' Pareto front, the chosen design marked, and the infeasible
trials greyed by the check they failed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .base import save

#: Grey shades and markers of the infeasible trials, by reason (in the checks' order).
_MARKERS = "xv^<>sdp*h"


def plot_climb_search(path: str | Path, frame: Any, *, chosen: int | None, base: int | None,
                      front: list[int], margin: float, title: str) -> Path:
    """``frame``: trials.parquet's table; ``chosen`` / ``base``: trial numbers (or None);
    ``front``: the front's trial numbers; ``margin``: the torque reserve the rule keeps."""
    return save(climb_search_figure(frame, chosen=chosen, base=base, front=front,
                                    margin=margin, title=title), path)


def climb_search_figure(frame: Any, *, chosen: int | None, base: int | None, front: list[int],
                        margin: float, title: str) -> Figure:
    """The figure of plot_climb_search (not saved)."""
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    x, y = "torque_fraction", "speed_mm_s"
    measured = frame[frame[x].notna() & frame[y].notna()]
    bad = measured[~measured["feasible"].astype(bool)]
    good = measured[measured["feasible"].astype(bool)]
    floor = _floor(good[y].to_numpy(float), measured[y].to_numpy(float))
    reasons = list(dict.fromkeys(bad["reason"].fillna("error")))
    greys = np.linspace(0.35, 0.75, max(1, len(reasons)))
    for k, reason in enumerate(reasons):
        rows = bad[bad["reason"].fillna("error") == reason]
        below = int((rows[y] < floor).sum())
        ax.scatter(rows[x], rows[y].clip(lower=floor), s=22, marker=_MARKERS[k % len(_MARKERS)],
                   color=str(greys[k]), lw=1, label=f"fails {reason} ({len(rows)}"
                   + (f", {below} drawn at the frame's foot" if below else "") + ")")
    ax.scatter(good[x], good[y], s=26, color="#4c72b0", lw=0,
               label=f"feasible ({len(good)})")
    if front:
        pts = frame.set_index("trial").loc[front].sort_values(x)
        ax.plot(pts[x], pts[y], "-o", color="black", ms=6, mfc="none", lw=1.2,
                label=f"Pareto front ({len(front)})")
    ax.axvline(1 - margin, color="#c44e52", lw=1, ls="--",
               label=f"{round(margin * 100)} % torque in reserve")
    unrun = int((frame[y].isna()).sum())
    ax.set_ylim(bottom=floor - 0.02 * abs(floor) - 0.1)
    for number, style, name in ((base, ("s", "#55a868"), "base design's best"),
                                (chosen, ("*", "#dd8452"), "chosen")):
        if number is None:
            continue
        row = frame[frame["trial"] == number].iloc[0]
        ax.scatter([row[x]], [row[y]], s=220 if style[0] == "*" else 110, marker=style[0],
                   color=style[1], edgecolor="black", zorder=5,
                   label=f"{name}: trial {number}, {row[y]:.2f} mm/s")
    ax.set_xlabel("largest servo torque / its limit (less is better)")
    ax.set_ylabel("climbing speed, mm/s (more is better)")
    ax.set_title(title + (f"\n{unrun} trials without a speed (stopped before the "
                          "simulation, or unstable): not shown" if unrun else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def _floor(feasible: np.ndarray, every: np.ndarray) -> float:
    """The frame's foot (mm/s): everything when nothing is feasible; else the feasible
    trials' span and as much again below them (a trial sliding back fast would squash
    them into a line); what lies lower is drawn on the foot."""
    every = every[np.isfinite(every)]
    if not len(feasible) or not len(every):
        return float(every.min()) if len(every) else 0.0
    lo, hi = min(float(feasible.min()), 0.0), float(feasible.max())
    return max(float(every.min()), lo - max(hi - lo, 1.0))
