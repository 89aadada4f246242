"""The picture of `design for-tube`: every trial's climbing speed against its servo torque
fraction, the feasible ones' Pareto front, the chosen design marked, and the infeasible
trials greyed by the check they failed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from .base import save

#: Grey shades and markers of the infeasible trials, by reason (in the checks' order).
_MARKERS = "xv^<>sdp*h"


def plot_climb_search(path: str | Path, frame: Any, *, chosen: int | None, base: int | None,
                      front: list[int], margin: float, title: str) -> Path:
    """``frame``: trials.parquet's table; ``chosen`` / ``base``: trial numbers (or None);
    ``front``: the front's trial numbers; ``margin``: the torque reserve the rule keeps."""
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    x, y = "torque_fraction", "speed_mm_s"
    measured = frame[frame[x].notna() & frame[y].notna()]
    bad = measured[~measured["feasible"].astype(bool)]
    reasons = list(dict.fromkeys(bad["reason"].fillna("error")))
    greys = np.linspace(0.35, 0.75, max(1, len(reasons)))
    for k, reason in enumerate(reasons):
        rows = bad[bad["reason"].fillna("error") == reason]
        ax.scatter(rows[x], rows[y], s=22, marker=_MARKERS[k % len(_MARKERS)],
                   color=str(greys[k]), lw=1, label=f"fails {reason} ({len(rows)})")
    good = measured[measured["feasible"].astype(bool)]
    ax.scatter(good[x], good[y], s=26, color="#4c72b0", lw=0,
               label=f"feasible ({len(good)})")
    if front:
        pts = frame.set_index("trial").loc[front].sort_values(x)
        ax.plot(pts[x], pts[y], "-o", color="black", ms=6, mfc="none", lw=1.2,
                label=f"Pareto front ({len(front)})")
    ax.axvline(1 - margin, color="#c44e52", lw=1, ls="--",
               label=f"{round(margin * 100)} % torque in reserve")
    unrun = int((frame[y].isna()).sum())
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
    ax.set_title(title + (f"\n{unrun} trials stopped before the simulation (not shown)"
                          if unrun else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return save(fig, path)
