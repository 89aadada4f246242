"""Pictures of shapes: estimated shapes in 3-D and three views, the workspace, the helix
fitted by `design routing`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.axes3d import Axes3D

from .base import (
    SAMPLE_CMAP,
    SHAPE_VIEWS,
    TENDON_COLOURS,
    box_around,
    equal_box_3d,
    sample_colours,
    save,
    view_span,
)

if TYPE_CHECKING:
    from ..shapes.forward import Shape
    from ..shapes.workspace import Workspace


def _tube_ring(radius: float, z: float, frame: np.ndarray, origin: np.ndarray) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 33)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], axis=1)
    return origin + ring @ frame.T

def shape_figure(shapes: Sequence[Shape], *, title: str = "", tube_radius: float | None = None,
                 labels: Sequence[str] | None = None,
                 targets: np.ndarray | None = None) -> Figure:
    """The figure of plot_shape (not saved): the 3-D view, axes labelled "3-D", and the
    x-z, y-z and x-y views (labelled so), equal axes in mm, base frame; several shapes are
    coloured by sample with a colour bar; ``targets`` (k, 3): tip targets, drawn as black
    crosses (a line through them when there are several: a path)."""
    colours, mappable, ticks, tick_labels = sample_colours(shapes, labels)
    fig = plt.figure(figsize=(12, 7.6))
    grid = fig.add_gridspec(2, 3, width_ratios=[1.5, 0.9, 0.9], height_ratios=[2, 1],
                            left=0.01, right=0.98, bottom=0.08, top=0.92, wspace=0.3,
                            hspace=0.25)
    ax = cast(Axes3D, fig.add_subplot(grid[:, 0], projection="3d", label="3-D"))
    views = [fig.add_subplot(grid[0, 1], label="x-z"), fig.add_subplot(grid[0, 2], label="y-z"),
             fig.add_subplot(grid[1, 1], label="x-y")]
    every = []
    for j, shape in enumerate(shapes):
        every += _draw_shape(ax, views, shape, colours[j], several=len(shapes) > 1, first=j == 0,
                             label=labels[0] if labels else None, tube_radius=tube_radius)
    goal = None if targets is None or not len(targets) else np.asarray(
        targets, dtype=float).reshape(-1, 3)
    if goal is not None:
        _draw_targets(ax, views, goal)
        every.append(goal)
    _frame_views(ax, views, np.vstack(every), least=4 * (tube_radius or 5.0))
    corner = grid[1, 2].subgridspec(2, 1, height_ratios=[4, 1], hspace=0.9)
    key = fig.add_subplot(corner[0] if mappable else grid[1, 2], label="legend")
    key.axis("off")
    handles, names = (ax.get_legend_handles_labels() if len(shapes) <= 1 else
                      _several_legend(shapes[0].names, goal))
    key.legend(handles, names, loc="center", fontsize=9, frameon=False,
               ncol=2 if len(names) > 7 else 1)
    if mappable is not None:
        cax = fig.add_subplot(corner[1], label="colour bar")
        bar = fig.colorbar(mappable, cax=cax, orientation="horizontal")
        bar.set_ticks(ticks, labels=tick_labels)
        bar.ax.tick_params(labelsize=8)
        bar.set_label("sample (backbone colour)")
    fig.suptitle(title + "   (base frame, mm)" if title else "base frame, mm")
    return fig


def _draw_shape(ax: Axes3D, views: list[Axes], shape: Shape, colour: Any, *, several: bool,
                first: bool, label: str | None, tube_radius: float | None) -> list[np.ndarray]:
    """One shape in the 3-D view (backbone, joints, link outlines, tendons, tip) and the
    orthogonal views (its tendons there only when it is the only shape); the points drawn."""
    pts = shape.backbone_mm
    ax.plot(*pts.T, "-", color=colour, lw=2.5, gid="backbone",
            label=(f"backbone ({label})" if label else "backbone") if first else None)
    ax.plot(*pts[:-1].T, "o", color=colour, ms=4, label="joints" if first else None)
    if tube_radius:
        frames, origins = shape.link_poses
        for k, length in enumerate(shape.link_lengths_mm):
            for z in (0.0, length):
                ring = _tube_ring(tube_radius, z, frames[k], origins[k])
                ax.plot(*ring.T, color="0.6", lw=0.6)
    drawn = [pts]
    for i, (name, path) in enumerate(zip(shape.names, shape.tendon_paths_mm, strict=True)):
        tendon = TENDON_COLOURS[i % len(TENDON_COLOURS)]
        tension = shape.tensions[name]
        style = "-" if tension > 0 else ":"
        tag = name if several else f"{name} ({'slack' if tension <= 0 else f'T={tension:.2f}'})"
        ax.plot(*path.T, style, color=tendon, lw=0.9 if several else 1.4,
                alpha=0.7 if several else 1.0, label=tag if first else None)
        if not several:  # one shape: its tendons in the orthogonal views too
            for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
                view.plot(path[:, a], path[:, b], style, color=tendon, lw=1.1)
        drawn.append(path)
    ax.plot(*pts[-1], "*", color="crimson", ms=12, label="tip" if first else None)
    for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
        view.plot(pts[:, a], pts[:, b], "-", color=colour, lw=2.2, gid="backbone", zorder=3)
        view.plot(pts[:-1, a], pts[:-1, b], "o", color=colour, ms=3, zorder=3)
        view.plot(pts[-1, a], pts[-1, b], "*", color="crimson", ms=10, zorder=4)
    return drawn


def _draw_targets(ax: Axes3D, views: list[Axes], goal: np.ndarray) -> None:
    """Tip targets (k, 3) as black crosses, a line through them when several (a path)."""
    marks: dict[str, Any] = dict(color="black", marker="x", ms=8, mew=1.6,
                                 ls="-" if len(goal) > 1 else "", lw=0.8, gid="target")
    ax.plot(*goal.T, label="target" if len(goal) == 1 else "target path", **marks)
    for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
        view.plot(goal[:, a], goal[:, b], zorder=5, **marks)


def _frame_views(ax: Axes3D, views: list[Axes], points: np.ndarray, least: float) -> None:
    """Equal axes around every point drawn (each side at least ``least`` mm; the 3-D box
    4 mm wider still, so no marker at its edge is cut), labels."""
    lo, hi = box_around(points, least)
    equal_box_3d(ax, lo - 4.0, hi + 4.0, fill=0.95)
    ax.set_xlabel("x (mm)", labelpad=8)  # clear of the tick labels
    ax.set_ylabel("y (mm)", labelpad=8)
    ax.set_zlabel("z (mm)", labelpad=8)
    for view, (name, a, b) in zip(views, SHAPE_VIEWS, strict=True):
        view_span(view, points, a, b, least)
        view.set_aspect("equal", adjustable="datalim")
        view.axhline(0.0, color="0.55", lw=0.7, zorder=1)
        view.axvline(0.0, color="0.55", lw=0.7, zorder=1)
        view.set_xlabel(f"{'xyz'[a]} (mm)")
        view.set_ylabel(f"{'xyz'[b]} (mm)")
        view.set_title(name, fontsize=10)
        view.grid(alpha=0.3)


def _several_legend(tendons: Sequence[str], goal: np.ndarray | None
                    ) -> tuple[list[Line2D], list[str]]:
    """The legend of several shapes: one entry per kind of line (the first shape's slack
    tendons must not make every tendon look slack)."""
    mid = SAMPLE_CMAP(0.5)
    handles = [Line2D([], [], color=mid, lw=2.5), Line2D([], [], color=mid, ls="", marker="o",
                                                         ms=4)]
    handles += [Line2D([], [], color=TENDON_COLOURS[0], lw=1.2),
                Line2D([], [], color="crimson", ls="", marker="*", ms=10)]
    names = ["backbone (colour: sample)", "joints",
             f"{len(tendons)} tendons, in 3-D (dotted: slack)", "tip"]
    if goal is not None:
        handles.append(Line2D([], [], color="black", marker="x", ms=8, lw=0.8))
        names.append("target path" if len(goal) > 1 else "target")
    return handles, names


def plot_shape(path: str | Path, shapes: Sequence[Shape], *, title: str = "",
               tube_radius: float | None = None, labels: Sequence[str] | None = None,
               targets: np.ndarray | None = None) -> Path:
    """Draw estimated shapes in 3-D beside their x-z, y-z and x-y views (equal axes, mm,
    base frame): backbone, joints, link outlines and tendon paths (dotted when slack).

    ``shapes`` are ``ujtool.Shape`` objects of one robot (drawn over each other); several are
    coloured by sample (``shape.sample``) with a colour bar, whose ticks ``labels`` names
    (default: the sample ids); a single shape's ``labels[0]`` names its backbone.
    """
    return save(shape_figure(shapes, title=title, tube_radius=tube_radius, labels=labels,
                             targets=targets), path)


def workspace_figure(ws: Workspace, *, title: str = "") -> Figure:
    """Reachable tips (``inverse.Workspace``) in the x-z, y-z and x-y views with the
    straight robot (equal axes, mm, base frame); tips with a joint on its stop in orange."""
    tips, stop = ws.tips, ws.on_stop
    straight = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, ws.length_mm]])
    # every panel at one scale (mm per inch) and as large as its own two spans: equal axes
    # without a panel left mostly empty
    pts = np.vstack([tips, straight]) if len(tips) else straight
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.06 * float((hi - lo).max()) + 2.0
    lo, hi = lo - pad, hi + pad
    spans = [(float(hi[a] - lo[a]), float(hi[b] - lo[b])) for _, a, b in SHAPE_VIEWS]
    margin_l, margin_b, gap, top = 0.75, 0.6, 0.35, 0.75
    scale = min(11.5 / sum(w for w, _ in spans), 4.6 / max(h for _, h in spans))  # in/mm
    width = sum(margin_l + w * scale + gap for w, _ in spans) + 0.2
    height = margin_b + max(h for _, h in spans) * scale + top
    fig = plt.figure(figsize=(max(width, 7.0), height))
    fw, fh = fig.get_size_inches()
    axes, x = [], margin_l + (fw - width) / 2
    for w, h in spans:
        axes.append(fig.add_axes((x / fw, margin_b / fh, w * scale / fw, h * scale / fh)))
        x += w * scale + gap + margin_l
    size = max(1.0, 6.0 / max(1.0, np.sqrt(len(tips) / 500)))
    for ax, (name, a, b) in zip(axes, SHAPE_VIEWS, strict=True):
        ax.scatter(tips[~stop, a], tips[~stop, b], s=size, color="#3a6ea5", alpha=0.5,
                   lw=0, label="reachable tip", gid="tips")
        ax.scatter(tips[stop, a], tips[stop, b], s=size, color="#e07b39", alpha=0.6, lw=0,
                   label="a joint on its stop", gid="tips on stop")
        ax.plot(straight[:, a], straight[:, b], "-", color="0.2", lw=3, label="straight robot",
                gid="straight")
        ax.set_xlim(lo[a], hi[a])
        ax.set_ylim(lo[b], hi[b])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{'xyz'[a]} (mm)")
        ax.set_ylabel(f"{'xyz'[b]} (mm)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="upper right", fontsize=8,
               markerscale=3, frameon=False, ncol=3, bbox_to_anchor=(1.0, 1.0 - 0.3 / fh))
    fig.suptitle((title + "   " if title else "") + f"reach {ws.reach_mm:.1f} mm, lateral "
                 f"{ws.lateral_reach_mm:.1f} mm, hull {ws.volume_mm3 / 1000:.1f} cm³, on a "
                 f"stop {100 * ws.on_stop_fraction:.0f}%   (base frame, mm)", fontsize=11)
    return fig


def plot_workspace(path: str | Path, ws: Workspace, *, title: str = "") -> Path:
    """Reachable tips in the x-z, y-z and x-y views (``workspace_figure``)."""
    return save(workspace_figure(ws, title=title), path)


def helix_fit_figure(backbone_mm: np.ndarray, helix_mm: np.ndarray, *,
                   axis: np.ndarray, centre: np.ndarray, tube_radius: float,
                   robot_radius: float, arc_mm: np.ndarray, radial_mm: np.ndarray,
                   title: str = "") -> Figure:
    """The estimated backbone (N, 3) and the helix fitted to it (M, 3), in the helix's frame:
    seen along its axis with the bore and the robot's cross-sections (left), from the side
    (middle); each vertex's distance from the axis plus the robot's radius against the
    bore, along the arc length (right). mm."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)

    def frame(p: np.ndarray) -> np.ndarray:
        rel = p - centre
        return np.stack([rel @ e1, rel @ e2, rel @ axis], axis=1)

    bb, hx = frame(backbone_mm), frame(helix_mm)
    fig, (end, side, wall) = plt.subplots(1, 3, figsize=(14, 5.8),
                                          gridspec_kw={"width_ratios": [1.1, 1.4, 1.4]})
    a = np.linspace(0, 2 * np.pi, 121)
    for u, v in bb[:, :2]:
        end.fill(u + robot_radius * np.cos(a), v + robot_radius * np.sin(a), color="0.6",
                 alpha=0.04)
    end.plot(tube_radius * np.cos(a), tube_radius * np.sin(a), color="crimson", lw=1.4,
             label="tube bore")
    end.plot(*hx[:, :2].T, "-", color="tab:blue", lw=1.0, label="fitted helix")
    end.plot(*bb[:, :2].T, "o", color="0.15", ms=3.5, label="backbone vertices")
    end.set_aspect("equal")
    end.set_title("along the helix axis (grey: robot sections)", fontsize=9)
    end.set_xlabel("mm")
    # each panel's legend below it: off the data
    end.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8,
               frameon=False)
    side.plot(bb[:, 2], bb[:, 0], "o-", color="0.15", lw=1.6, ms=3.5, label="estimated backbone")
    side.plot(hx[:, 2], hx[:, 0], "-", color="tab:blue", lw=1.0, label="fitted helix")
    side.set_xlabel("along the helix axis (mm)")
    side.set_ylabel("across (mm)")
    side.set_title("from the side (axes not to scale)", fontsize=9)
    side.grid(alpha=0.3)
    side.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8,
                frameon=False)
    wall.plot(arc_mm, radial_mm + robot_radius, "o-", color="0.15", ms=3,
              label="robot's outer surface")
    wall.axhline(tube_radius, color="crimson", lw=1.4, label="tube bore")
    wall.set_xlabel("arc length (mm)")
    wall.set_ylabel("distance from the helix axis (mm)")
    low = float((radial_mm + robot_radius).min())
    wall.set_ylim(min(low - 0.5, tube_radius - 1.0), tube_radius + 0.5)
    wall.set_title("envelope against the bore", fontsize=9)
    wall.grid(alpha=0.3)
    wall.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8,
                frameon=False)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_helix_fit(path: str | Path, backbone_mm: np.ndarray, helix_mm: np.ndarray,
                   **kw: Any) -> Path:
    """The helix picture of ``design routing`` (``helix_fit_figure``), saved."""
    return save(helix_fit_figure(backbone_mm, helix_mm, **kw), path)


