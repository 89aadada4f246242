"""Pictures of runs: a planned sequence of tendon displacements, and a run's instruments
aligned on its clock (`ujtool dataset`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .base import TENDON_COLOURS, save

if TYPE_CHECKING:
    from ..instruments.build import BuiltDataset, Hold

# One line style per tendon in plot_plan, solid and widest first, so tendons that share a
# trajectory show through each other: (dash pattern, width).
PLAN_STYLES: tuple[tuple[str | tuple[float, tuple[float, ...]], float], ...] = (
    ("-", 3.2), ("--", 2.3), (":", 1.8), ("-.", 1.5), ((0, (8.0, 2.5, 1.5, 2.5, 1.5, 2.5)), 1.3),
    ((0, (12.0, 3.0)), 1.1))
PLAN_TITLE = "planned tendon displacement"


def plan_figure(time_s: np.ndarray, displacement_mm: np.ndarray, tendons: Sequence[str], *,
                title: str = "", limits_mm: Sequence[float] | None = None) -> Figure:
    """The figure of plot_plan (not saved)."""
    fig, ax = plt.subplots(figsize=(9, 4.2))
    for i, name in enumerate(tendons):
        style, width = PLAN_STYLES[i % len(PLAN_STYLES)]
        ax.plot(time_s, displacement_mm[:, i], color=TENDON_COLOURS[i % len(TENDON_COLOURS)],
                ls=style, lw=width, zorder=2 + 0.1 * i, label=name)
    far: list[str] = []
    if limits_mm is not None:  # one thin grey pair per distinct limit, named at the right
        by_limit: dict[float, list[str]] = {}
        for name, limit in zip(tendons, limits_mm, strict=True):
            by_limit.setdefault(float(limit), []).append(name)
        edge = ax.get_yaxis_transform()  # x in axes fractions, y in mm
        reach = float(np.nanmax(np.abs(displacement_mm), initial=0.0))
        for limit, names in by_limit.items():
            if limit > 2.0 * max(reach, 0.5):  # drawn, it would squeeze the plan flat
                far.append(f"{', '.join(names)} \N{PLUS-MINUS SIGN}{limit:g} mm")
                continue
            for sign in (1, -1):
                ax.axhline(sign * limit, color="0.45", lw=0.9, zorder=1)
                ax.text(0.995, sign * limit, f"max_displacement {', '.join(names)}: "
                        f"{sign * limit:+g} mm", transform=edge, ha="right",
                        va="bottom" if sign > 0 else "top", fontsize=8, color="0.3")
    ax.axhline(0.0, color="0.5", lw=0.6, zorder=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("displacement (mm, > 0 pulls)")
    ax.set_title(title or PLAN_TITLE)
    ax.grid(alpha=0.3)
    legend = ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9,
                       frameon=False, handlelength=3.5)
    if far:  # limits far off the plan: said over the legend instead of drawn
        legend.set_title("servo limits (off the scale):\n" + "\n".join(far))
        legend.get_title().set_fontsize(8)
        legend.get_title().set_horizontalalignment("left")
    fig.tight_layout()
    return fig


def plot_plan(path: str | Path, time_s: np.ndarray, displacement_mm: np.ndarray,
              tendons: Sequence[str], *, title: str = "",
              limits_mm: Sequence[float] | None = None) -> Path:
    """Planned tendon displacement (mm) over time (s), one line per tendon, each its own
    colour, dash pattern and width (so tendons on the same trajectory all show), legend
    outside on the right; thin grey lines at each tendon's ``max_displacement`` when given.
    The title is the plan's source (``title``), "planned tendon displacement" without one."""
    return save(plan_figure(time_s, displacement_mm, tendons, title=title, limits_mm=limits_mm),
                path)


def plot_alignment(path: str | Path, built: BuiltDataset) -> Path:
    """The alignment picture (``alignment_figure``), saved."""
    return save(alignment_figure(built), path)


def alignment_figure(built: BuiltDataset) -> Figure:
    """The run's commands over time and each instrument's measured motion on the run's
    clock once aligned. Every hold's settled part (where its median is taken) is a thick
    bar over the traces, at the command and at the median motion there: green when used,
    orange when it still moved, red when dropped; a hold's steps that miss their bars show
    a misaligned clock at a glance. The motion is the distance of the point standing for
    the instrument from where it started (so any sensor frame reads the same)."""
    rows = 1 + len(built.traces)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.6 + 2.2 * rows), sharex=True,
                             squeeze=False)
    ax0 = axes[0, 0]
    for j, name in enumerate(built.tendons):
        colour = TENDON_COLOURS[j % len(TENDON_COLOURS)]
        ax0.plot(built.run_time, built.run_command[:, j], color=colour, lw=1.0,
                 ls=("-", "--", ":", "-.")[j % 4], label=name)
    ax0.set_ylabel("command, mm")
    ax0.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)

    def shade(hold: Hold) -> str:
        index = hold.index
        return ("tab:red" if index in built.dropped else
                "tab:orange" if index in built.unsettled else "tab:green")

    windows = [(min(h.start_s + built.settle_s, h.end_s), h.end_s, shade(h))
               for h in built.holds]
    for a, b, mark in windows:
        level = built.run_command[np.searchsorted(built.run_time, 0.5 * (a + b)).clip(
            0, len(built.run_time) - 1)]
        for value in np.unique(np.round(level, 6)):
            ax0.plot([a, b], [value, value], color=mark, lw=5, alpha=0.45,
                     solid_capstyle="butt")
    titles = {"fbgs": "FBGS shape", "mocap": "motion-capture tip"}
    for row, (name, (tau, motion)) in enumerate(built.traces.items(), start=1):
        ax = axes[row, 0]
        ok = np.all(np.isfinite(motion), axis=1)
        first = motion[ok][0] if ok.any() else np.zeros(3)
        moved = np.linalg.norm(motion[ok] - first, axis=1)
        ax.plot(tau[ok], moved, color="0.15", lw=0.7)
        for a, b, mark in windows:
            inside = (tau[ok] >= a) & (tau[ok] <= b)
            if inside.any():
                value = float(np.median(moved[inside]))
                ax.plot([a, b], [value, value], color=mark, lw=5, alpha=0.45,
                        solid_capstyle="butt")
        align = next(a for a in built.alignments if a.instrument == name)
        ax.set_ylabel("moved, mm")
        text = align.describe().replace(" (", "\n(", 1)
        ax.set_title(f"{titles.get(name, name)}: {text}", fontsize=8, loc="left")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("run time, s")
    fig.suptitle(f"{len(built.actuation)} samples from {len(built.holds)} holds (bars: the "
                 f"settled part of each, after {built.settle_s:g} s, at its median; green "
                 "used, orange still moving, red dropped)", fontsize=9)
    fig.tight_layout()
    return fig


