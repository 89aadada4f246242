"""The picture of a sweep: two measures of its designs against each other and their Pareto
front."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .base import save


def pareto_figure(frame: Any, x: str, y: str, front: np.ndarray, *,
                  maximize: tuple[bool, bool] = (True, True), title: str = "",
                  label_columns: Sequence[str] = ()) -> Figure:
    """The figure of plot_pareto (not saved)."""
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    ok = frame["error"].isna() & frame[x].notna() & frame[y].notna()
    shown = frame[ok]
    if "buildable.ok" in frame:
        built = shown["buildable.ok"].fillna(False).astype(bool)
        ax.scatter(shown.loc[~built, x], shown.loc[~built, y], s=18, color="#c44e52",
                   alpha=0.6, lw=0, label=f"not buildable ({int((~built).sum())})")
        ax.scatter(shown.loc[built, x], shown.loc[built, y], s=18, color="#4c72b0",
                   alpha=0.8, lw=0, label=f"buildable ({int(built.sum())})")
    else:
        ax.scatter(shown[x], shown[y], s=18, color="#4c72b0", alpha=0.8, lw=0,
                   label=f"designs ({len(shown)})")
    if len(front):
        pts = frame.iloc[front]
        ax.plot(pts[x], pts[y], "-o", color="black", ms=5, mfc="none", lw=1.2,
                label=f"Pareto front ({len(front)}"
                + (", buildable" if "buildable.ok" in frame else "") + ")")
        shown_cols = [c for c in label_columns if c in frame][:3]
        if shown_cols and len(front) <= 25:  # each front design named by its varied values
            _name_points(fig, ax, [(float(p[x]), float(p[y]), ", ".join(
                f"{c.split('.')[-1]} {_short(p[c])}" for c in shown_cols))
                for _, p in pts.iterrows()], float(shown[x].min()), float(shown[x].max()))
    failed = int((~frame["error"].isna()).sum())
    ax.set_xlabel(f"{x} ({'more' if maximize[0] else 'less'} is better)")
    ax.set_ylabel(f"{y} ({'more' if maximize[1] else 'less'} is better)")
    ax.set_title(title or f"{len(frame)} designs" + (f", {failed} failed" if failed else ""))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    return fig


def _name_points(fig: Figure, ax: Any, points: list[tuple[float, float, str]], lo: float,
                 hi: float) -> None:
    """Each point's name beside it, toward the middle (none past the frame), moved to the
    next free place around the point where it would cover a name already placed."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    frame = ax.get_window_extent(renderer)
    placed: list[Any] = []
    middle = 0.5 * (lo + hi)
    for px, py, text in points:
        side = -1 if px > middle else 1
        places = [(6 * side, -3, "top"), (6 * side, 4, "bottom"), (6 * side, -12, "top"),
                  (6 * side, 13, "bottom"), (6 * side, -21, "top")]
        for dx, dy, va in places:
            note = ax.annotate(text, (px, py), xytext=(dx, dy), textcoords="offset points",
                               fontsize=7, color="0.25", ha="right" if side < 0 else "left",
                               va=va)
            box = note.get_window_extent(renderer)
            clear = not any(box.overlaps(other) for other in placed) and (
                frame.x0 <= box.x0 and box.x1 <= frame.x1)
            if clear or (dx, dy, va) == places[-1]:
                placed.append(box)
                break
            note.remove()


def _short(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def plot_pareto(path: str | Path, frame: Any, x: str, y: str, front: np.ndarray, *,
                maximize: tuple[bool, bool] = (True, True), title: str = "",
                label_columns: Sequence[str] = ()) -> Path:
    """Two measures of a sweep's designs against each other, buildable ones coloured, the
    Pareto front drawn through, its designs named by ``label_columns`` (the varied keys)."""
    return save(pareto_figure(frame, x, y, front, maximize=maximize, title=title,
                              label_columns=label_columns), path)
