"""`ujtool locomote --plot`: the robot in the cut-away tube at several instants, and its
advance and roll over time beside the no-slip line (drawn from a ``Locomotion``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.patches import Circle

from .base import plt, save

if TYPE_CHECKING:
    from ..dynamics.report import Locomotion


WALL = 1.6  # drawn thickness of the wall (mm)


def _cut(run: Locomotion, backbone: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A backbone (k, 3) cut along the vertical plane through the tube's axis: along it,
    and across it."""
    axis = run.tube.axis
    across = np.array([-axis[2], 0.0, axis[0]])
    return backbone @ axis, backbone @ across


def _wall(ax, x0: float, x1: float, centre: float, radius: float) -> None:
    """Both sides of the tube's wall about ``centre``, cut along that plane."""
    for side in (-1, 1):
        ax.fill_between([x0, x1], centre + side * radius, centre + side * (radius + WALL),
                        color="0.6", lw=0)


def _discs(ax, run: Locomotion, along: np.ndarray, up: np.ndarray) -> list[Circle]:
    """A disc of the links' radius at each link's middle."""
    discs = [Circle((cx, cy), run.contact_radius_mm, color="tab:blue", alpha=0.12, lw=0)
             for cx, cy in zip((along[1:] + along[:-1]) / 2, (up[1:] + up[:-1]) / 2,
                               strict=True)]
    for d in discs:
        ax.add_patch(d)
    return discs


def plot_locomotion(run: Locomotion, path: str | Path) -> Path:
    tube = run.tube
    axis = tube.axis
    radius = tube.inner_diameter / 2
    fig = plt.figure(figsize=(11, 8.2), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1.25, 1.0])
    ax = fig.add_subplot(grid[0, :])
    shots = run.snapshots
    gap = 2 * radius + 8.0
    alongs = np.concatenate([b @ axis for _, b in shots]) if shots else np.zeros(1)
    x0, x1 = float(alongs.min()) - 12.0, float(alongs.max()) + 12.0
    for row, (t, backbone) in enumerate(shots):
        base = -row * gap
        along, up = _cut(run, backbone)
        up = up + base
        _wall(ax, x0, x1, base, radius)
        _discs(ax, run, along, up)
        ax.plot(along, up, "-", color="tab:blue", lw=1.6)
        ax.plot(along[1:-1], up[1:-1], "o", color="tab:blue", ms=2.5)
        ax.text(x0 - 2, base, f"t = {t:.1f} s", fontsize=9, ha="right", va="center")
    ax.set_xlim(x0 - 28, x1)
    ax.set_aspect("equal")
    ax.set_xlabel("along the tube axis (mm, up the slope)")
    ax.set_ylabel("across it (mm)")
    ax.set_yticks([])
    ax.set_title(f"{run.robot} in the {tube.inner_diameter:g} mm tube (cut away, grey: the "
                 f"wall) at {tube.slope_deg:g}\N{DEGREE SIGN}, friction "
                 f"{tube.friction:g}: backbone and links (discs of their radius) at "
                 f"{len(shots)} instants", fontsize=10)
    period = 1.0 / run.gait.frequency_hz
    adv = fig.add_subplot(grid[1, 0])
    adv.plot(run.time_s, run.axial_mm, color="tab:blue", label="simulated")
    t0, t1 = run.steady
    i0 = int(np.searchsorted(run.time_s, t0))
    if i0 < len(run.time_s) and math.isfinite(run.no_slip_advance_per_cycle_mm):
        ts = np.array([t0, t1])
        adv.plot(ts, run.axial_mm[i0] + (ts - t0) / period * run.gait.sense
                 * run.no_slip_advance_per_cycle_mm,
                 "--", color="tab:orange", label="no slip")
    adv.axvspan(t0, t1, color="0.93", zorder=0, label="steady cycles")
    adv.set_xlabel("time (s)")
    adv.set_ylabel("advance of the centre of mass (mm)")
    adv.set_title(f"{run.advance_per_cycle_mm:+.2f} mm per cycle (no slip "
                  f"{run.no_slip_advance_per_cycle_mm:.2f})", fontsize=10)
    adv.legend(fontsize=8, loc="best")
    roll = fig.add_subplot(grid[1, 1])
    roll.plot(run.time_s, run.roll_deg, color="tab:green")
    roll.axvspan(t0, t1, color="0.93", zorder=0)
    roll.set_xlabel("time (s)")
    roll.set_ylabel("roll of the base about the axis (deg)")
    roll.set_title(f"{run.roll_deg_per_cycle:+.0f}\N{DEGREE SIGN} per cycle", fontsize=10)
    fig.suptitle(f"helical-roll gait, {run.gait.frequency_hz:g} Hz, amplitude "
                 f"{run.gait.amplitude_mm:g} mm" + (", reversed" if run.gait.reverse else ""),
                 fontsize=11)
    return save(fig, path)


def animate_locomotion(run: Locomotion, path: str | Path, fps: int = 12) -> Path:
    """A GIF of the run: the robot in the cut-away tube, frame by frame (``run.frames``),
    with the time and the advance so far."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    from ..io.files import atomic_path

    path = Path(path)
    tube = run.tube
    radius = tube.inner_diameter / 2
    along_all = np.concatenate([b @ tube.axis for _, b, _ in run.frames])
    x0, x1 = float(along_all.min()) - 10, float(along_all.max()) + 10
    fig, ax = plt.subplots(figsize=(8, 2.6), layout="constrained")
    ax.set_xlim(x0, x1)
    ax.set_ylim(-radius - 3, radius + 3)
    ax.set_aspect("equal")
    _wall(ax, x0, x1, 0.0, radius)
    ax.set_xlabel("along the tube axis (mm, up the slope)")
    ax.set_yticks([])
    line, = ax.plot([], [], "-o", color="tab:blue", lw=1.6, ms=2.5)
    first = _cut(run, run.frames[0][1])
    discs = _discs(ax, run, *first)
    title = ax.set_title("", fontsize=10)

    def draw(k: int) -> list:
        t, backbone, advance = run.frames[k]
        along, up = _cut(run, backbone)
        line.set_data(along, up)
        for d, cx, cy in zip(discs, (along[1:] + along[:-1]) / 2, (up[1:] + up[:-1]) / 2,
                             strict=True):
            d.center = (cx, cy)
        title.set_text(f"{run.robot}, helical roll {run.gait.frequency_hz:g} Hz in the "
                       f"{tube.inner_diameter:g} mm tube: t = {t:4.1f} s, advance "
                       f"{advance:+5.1f} mm")
        return [line, title, *discs]

    anim = FuncAnimation(fig, draw, frames=len(run.frames), blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            anim.save(str(tmp), writer=PillowWriter(fps=fps), dpi=90)
    finally:
        plt.close(fig)
    return path
