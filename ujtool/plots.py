"""Every picture ujtool draws, in one place (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import ListedColormap, Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from mpl_toolkits.mplot3d.axes3d import Axes3D  # noqa: E402

from .io.files import atomic_path  # noqa: E402
from .model.kinematics import link_frames, world_way_points  # noqa: E402

if TYPE_CHECKING:
    from .fit.diagnose import Step

# tab10 is a ListedColormap whose colours are RGB tuples (the stubs type .colors loosely).
TENDON_COLOURS = cast("Sequence[tuple[float, float, float]]",
                      cast(ListedColormap, matplotlib.colormaps["tab10"]).colors)


def save(fig: plt.Figure, path: str | Path) -> Path:
    """Write a figure (creating its folder), atomically, in the format its suffix names
    (ujtool.io.files.PICTURE_SUFFIXES), and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path


def _tube_ring(radius: float, z: float, frame: np.ndarray, origin: np.ndarray) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 33)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], axis=1)
    return origin + ring @ frame.T


# The three orthogonal views of plot_shape: (title, horizontal axis, vertical axis).
SHAPE_VIEWS = (("x-z", 0, 2), ("y-z", 1, 2), ("x-y, from above", 0, 1))
# Backbones coloured by sample: viridis without its pale yellow end (kept visible on white).
SAMPLE_CMAP = ListedColormap(matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, 256)),
                             name="ujtool-samples")


def _sample_colours(shapes: Sequence, labels: Sequence[str] | None
                    ) -> tuple[list, ScalarMappable | None, list[float], list[str]]:
    """One colour per shape: near-black for a single shape; by sample id (``shape.sample``,
    else its position) along SAMPLE_CMAP for several, with the mappable, ticks and tick
    labels of their colour bar."""
    if len(shapes) <= 1:
        return ["0.15"] * len(shapes), None, [], []
    ids = [float(s.sample) if getattr(s, "sample", None) is not None else float(j)
           for j, s in enumerate(shapes)]
    lo, hi = min(ids), max(ids)
    norm = Normalize(lo, hi if hi > lo else lo + 1.0)
    mappable = ScalarMappable(norm=norm, cmap=SAMPLE_CMAP)
    ticks = [f"{v:g}" for v in ids] if labels is None else list(labels)
    return [SAMPLE_CMAP(norm(v)) for v in ids], mappable, ids, ticks


def _equal_box_3d(ax: Axes3D, points: np.ndarray, least: float) -> None:
    """Equal scale on all three axes, the box shaped like the points (N, 3) rather than a
    cube, so a slender robot fills its panel: each side at least ``least`` mm and at least
    half the longest."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    half = (hi - lo) / 2
    centre, half = (lo + hi) / 2, np.maximum(half, max(least / 2, half.max() / 2)) * 1.05
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_zlim(centre[2] - half[2], centre[2] + half[2])
    ax.set_box_aspect(tuple(half), zoom=1.25)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))


def _view_span(view: Axes, points: np.ndarray, a: int, b: int, least: float) -> None:
    """Let one orthogonal view's data limits hold the points (N, 3) and span at least
    ``least`` mm each way (equal axes then widen the other way as the panel needs)."""
    corners = []
    for k in (a, b):
        lo, hi = float(np.nanmin(points[:, k])), float(np.nanmax(points[:, k]))
        half = max((hi - lo) / 2, least / 2)
        corners.append(((lo + hi) / 2 - half, (lo + hi) / 2 + half))
    view.update_datalim(np.array(corners).T)
    view.autoscale_view()


def shape_figure(shapes: Sequence, *, title: str = "", tube_radius: float | None = None,
                 labels: Sequence[str] | None = None,
                 targets: np.ndarray | None = None) -> Figure:
    """The figure of plot_shape (not saved): the 3-D view, axes labelled "3-D", and the
    x-z, y-z and x-y views (labelled so), equal axes in mm, base frame; several shapes are
    coloured by sample with a colour bar; ``targets`` (k, 3): tip targets, drawn as black
    crosses (a line through them when there are several: a path)."""
    several = len(shapes) > 1
    colours, mappable, ticks, tick_labels = _sample_colours(shapes, labels)
    fig = plt.figure(figsize=(12, 7.6))
    grid = fig.add_gridspec(2, 3, width_ratios=[1.5, 0.9, 0.9], height_ratios=[2, 1],
                            left=0.01, right=0.98, bottom=0.08, top=0.92, wspace=0.3,
                            hspace=0.25)
    ax = cast(Axes3D, fig.add_subplot(grid[:, 0], projection="3d", label="3-D"))
    views = [fig.add_subplot(grid[0, 1], label="x-z"), fig.add_subplot(grid[0, 2], label="y-z"),
             fig.add_subplot(grid[1, 1], label="x-y")]
    every = []
    for j, shape in enumerate(shapes):
        eq = shape.equilibrium
        chain = eq.chain
        pts = shape.backbone_mm
        colour = colours[j]
        every.append(pts)
        ax.plot(*pts.T, "-", color=colour, lw=2.5, gid="backbone",
                label=(f"backbone ({labels[0]})" if labels else "backbone") if j == 0 else None)
        ax.plot(*pts[:-1].T, "o", color=colour, ms=4, label="joints" if j == 0 else None)
        frames, origins = link_frames(eq.joint_angles, chain.link_lengths)
        if tube_radius:
            for k in range(chain.n_joints):
                for z in (0.0, chain.link_lengths[k]):
                    ring = _tube_ring(tube_radius, z, frames[k], origins[k])
                    ax.plot(*ring.T, color="0.6", lw=0.6)
        wp = world_way_points(eq.joint_angles, chain.link_lengths, chain.way_points)
        for i, name in enumerate(shape.names):
            tendon = TENDON_COLOURS[i % len(TENDON_COLOURS)]
            tension = shape.tensions[name]
            style = "-" if tension > 0 else ":"
            tag = (name if several else
                   f"{name} ({'slack' if tension <= 0 else f'T={tension:.2f}'})")
            ax.plot(*wp[i].T, style, color=tendon, lw=0.9 if several else 1.4,
                    alpha=0.7 if several else 1.0, label=tag if j == 0 else None)
            if not several:  # one shape: its tendons in the orthogonal views too
                for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
                    view.plot(wp[i][:, a], wp[i][:, b], style, color=tendon, lw=1.1)
            every.append(wp[i])
        ax.plot(*pts[-1], "*", color="crimson", ms=12, label="tip" if j == 0 else None)
        for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
            view.plot(pts[:, a], pts[:, b], "-", color=colour, lw=2.2, gid="backbone",
                      zorder=3)
            view.plot(pts[:-1, a], pts[:-1, b], "o", color=colour, ms=3, zorder=3)
            view.plot(pts[-1, a], pts[-1, b], "*", color="crimson", ms=10, zorder=4)
    if targets is not None and len(targets):
        goal = np.asarray(targets, dtype=float).reshape(-1, 3)
        marks: dict[str, Any] = dict(color="black", marker="x", ms=8, mew=1.6,
                                     ls="-" if len(goal) > 1 else "", lw=0.8, gid="target")
        ax.plot(*goal.T, label="target" if len(goal) == 1 else "target path", **marks)
        for view, (_, a, b) in zip(views, SHAPE_VIEWS, strict=True):
            view.plot(goal[:, a], goal[:, b], zorder=5, **marks)
        every.append(goal)
    points = np.vstack(every)
    least = 4 * (tube_radius or 5.0)
    _equal_box_3d(ax, points, least)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    for view, (name, a, b) in zip(views, SHAPE_VIEWS, strict=True):
        _view_span(view, points, a, b, least)
        view.set_aspect("equal", adjustable="datalim")
        view.axhline(0.0, color="0.55", lw=0.7, zorder=1)
        view.axvline(0.0, color="0.55", lw=0.7, zorder=1)
        view.set_xlabel(f"{'xyz'[a]} (mm)")
        view.set_ylabel(f"{'xyz'[b]} (mm)")
        view.set_title(name, fontsize=10)
        view.grid(alpha=0.3)
    corner = grid[1, 2].subgridspec(2, 1, height_ratios=[4, 1], hspace=0.9)
    key = fig.add_subplot(corner[0] if mappable else grid[1, 2], label="legend")
    key.axis("off")
    handles, names = ax.get_legend_handles_labels()
    if several:  # the first shape's slack tendons must not make every tendon look slack
        mid = SAMPLE_CMAP(0.5)
        handles = [Line2D([], [], color=mid, lw=2.5), Line2D([], [], color=mid, ls="", marker="o",
                                                             ms=4)]
        handles += [Line2D([], [], color=TENDON_COLOURS[i % len(TENDON_COLOURS)], lw=1.2)
                    for i in range(len(shapes[0].names))]
        handles += [Line2D([], [], color="crimson", ls="", marker="*", ms=10),
                    Line2D([], [], color="0.3", ls=":", lw=1.2)]
        names = (["backbone (colour: sample)", "joints", *shapes[0].names, "tip",
                  "dotted: slack tendon"])
        if targets is not None and len(targets):
            handles.append(Line2D([], [], color="black", marker="x", ms=8, lw=0.8))
            names.append("target path" if len(targets) > 1 else "target")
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


def plot_shape(path: str | Path, shapes: Sequence, *, title: str = "",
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


def workspace_figure(ws: Any, robot: Any, *, title: str = "") -> Figure:
    """Reachable tips (``inverse.Workspace``) in the x-z, y-z and x-y views with the
    straight robot (equal axes, mm, base frame); tips with a joint on its stop in orange."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 5.2), gridspec_kw={"wspace": 0.3})
    tips, stop = ws.tips, ws.on_stop
    straight = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, robot.length_mm]])
    size = max(1.0, 6.0 / max(1.0, np.sqrt(len(tips) / 500)))
    for ax, (name, a, b) in zip(axes, SHAPE_VIEWS, strict=True):
        ax.scatter(tips[~stop, a], tips[~stop, b], s=size, color="#3a6ea5", alpha=0.5,
                   lw=0, label="reachable tip", gid="tips")
        ax.scatter(tips[stop, a], tips[stop, b], s=size, color="#e07b39", alpha=0.6, lw=0,
                   label="a joint on its stop", gid="tips on stop")
        ax.plot(straight[:, a], straight[:, b], "-", color="0.2", lw=3, label="straight robot",
                gid="straight")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{'xyz'[a]} (mm)")
        ax.set_ylabel(f"{'xyz'[b]} (mm)")
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower left", fontsize=8, markerscale=3)
    fig.suptitle((title + "   " if title else "") + f"reach {ws.reach_mm:.1f} mm, lateral "
                 f"{ws.lateral_reach_mm:.1f} mm, hull {ws.volume_mm3 / 1000:.1f} cm³, on a "
                 f"stop {100 * ws.on_stop_fraction:.0f}%   (base frame, mm)", fontsize=11)
    return fig


def plot_workspace(path: str | Path, ws: Any, robot: Any, *, title: str = "") -> Path:
    return save(workspace_figure(ws, robot, title=title), path)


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
    if limits_mm is not None:  # one thin grey pair per distinct limit, named at the right
        by_limit: dict[float, list[str]] = {}
        for name, limit in zip(tendons, limits_mm, strict=True):
            by_limit.setdefault(float(limit), []).append(name)
        edge = ax.get_yaxis_transform()  # x in axes fractions, y in mm
        for limit, names in by_limit.items():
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
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False,
              handlelength=3.5)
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


def plot_calibration(folder: str | Path, report: object) -> list[Path]:
    """The calibration report's pictures: measured vs model shapes for a few test samples,
    tip error per sample (before / after / frictionless), error along the arc length."""
    import numpy as np

    from .model.kinematics import euler_xyz

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cal = report.calibrator  # type: ignore[attr-defined]
    params, split = report.params, report.split  # type: ignore[attr-defined]
    out = []
    # 1. shapes
    test = split.test
    pick = test[np.linspace(0, len(test) - 1, min(4, len(test))).astype(int)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.5))
    view = cal.view(params)
    rot = euler_xyz(np.radians(view.sensor_rotation_deg))
    for j, (k, eq) in enumerate(zip(pick, cal.shapes(params, pick), strict=True)):
        colour = TENDON_COLOURS[j % len(TENDON_COLOURS)]
        model = eq.backbone
        sample = int(cal.dataset.samples[k])
        if cal.dataset.fbg is not None:
            s, pts = cal.dataset.fbg[sample]
            meas = pts @ rot.T + view.sensor_position
        else:
            meas = (rot @ cal.dataset.tip[sample] + view.sensor_position)[None, :]
        for ax, (a, b, la, lb) in zip(axes, [(0, 2, "x", "z"), (1, 2, "y", "z")], strict=True):
            ax.plot(model[:, a], model[:, b], "-o", color=colour, ms=3, lw=1.8,
                    label=f"model, sample {sample}")
            ax.plot(meas[:, a], meas[:, b], ".", color=colour, ms=3, alpha=0.6,
                    label=f"measured, sample {sample}")
            ax.set_xlabel(f"{la} (mm)")
            ax.set_ylabel(f"{lb} (mm)")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("held-out shapes: measured (dots) vs calibrated model (lines), base frame")
    fig.tight_layout()
    out.append(folder / "shapes.png")
    save(fig, out[-1])
    # 2. tip error per sample
    fig, ax = plt.subplots(figsize=(10, 4))
    for name, scores, style in [("before", report.before, "0.6"),  # type: ignore[attr-defined]
                                ("frictionless baseline", report.baseline, "tab:orange"),  # type: ignore[attr-defined]
                                ("calibrated", report.after, "tab:blue")]:  # type: ignore[attr-defined]
        if not scores:
            continue
        xs = np.concatenate([scores["train"].samples, scores["test"].samples])
        ys = np.concatenate([scores["train"].tip_mm, scores["test"].tip_mm])
        order = np.argsort(xs)
        ax.plot(xs[order], ys[order], ".-", color=style, lw=1, ms=4, label=name)
    samples = cal.dataset.samples
    for i in split.test_blocks:
        b = split.blocks[i]
        ax.axvspan(samples[b[0]] - 0.5, samples[b[-1]] + 0.5, color="tab:green", alpha=0.12)
    ax.set_xlabel("sample (shaded: held-out test blocks)")
    ax.set_ylabel("tip error (mm)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(folder / "tip_error.png")
    save(fig, out[-1])
    # 3. error along the arc
    if cal.dataset.fbg is not None:
        fig, ax = plt.subplots(figsize=(7, 4))
        for name, scores, style in [("calibrated", report.after, "tab:blue"),  # type: ignore[attr-defined]
                                    ("frictionless baseline", report.baseline, "tab:orange")]:  # type: ignore[attr-defined]
            if scores:
                sc = scores["test"]
                ax.plot(sc.arc_mm, sc.arc_error_mm, "o-", color=style, label=name)
        ax.set_xlabel("arc length along the backbone (mm)")
        ax.set_ylabel("mean |model - measured| (mm), test samples")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        out.append(folder / "arc_error.png")
        save(fig, out[-1])
    return out


def plot_helix_fit(path: str | Path, backbone_mm: np.ndarray, helix_mm: np.ndarray, *,
                   axis: np.ndarray, centre: np.ndarray, tube_radius: float,
                   robot_radius: float, arc_mm: np.ndarray, radial_mm: np.ndarray,
                   title: str = "") -> Path:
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
    fig, (end, side, wall) = plt.subplots(1, 3, figsize=(14, 5.2),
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
    end.legend(loc="upper right", fontsize=7)
    side.plot(bb[:, 2], bb[:, 0], "o-", color="0.15", lw=1.6, ms=3.5, label="estimated backbone")
    side.plot(hx[:, 2], hx[:, 0], "-", color="tab:blue", lw=1.0, label="fitted helix")
    side.set_xlabel("along the helix axis (mm)")
    side.set_ylabel("across (mm)")
    side.set_title("from the side (axes not to scale)", fontsize=9)
    side.grid(alpha=0.3)
    side.legend(loc="upper right", fontsize=7)
    wall.plot(arc_mm, radial_mm + robot_radius, "o-", color="0.15", ms=3,
              label="robot's outer surface")
    wall.axhline(tube_radius, color="crimson", lw=1.4, label="tube bore")
    wall.set_xlabel("arc length (mm)")
    wall.set_ylabel("distance from the helix axis (mm)")
    low = float((radial_mm + robot_radius).min())
    wall.set_ylim(min(low - 0.5, tube_radius - 1.0), tube_radius + 0.5)
    wall.set_title("envelope against the bore", fontsize=9)
    wall.grid(alpha=0.3)
    wall.legend(loc="lower right", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, path)


def break_at_gaps(samples: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples in order with their values, a NaN pair inserted wherever the next sample id
    is not the next integer, so a line drawn through them stops between held-out blocks."""
    order = np.argsort(samples, kind="stable")
    xs, ys = np.asarray(samples, dtype=float)[order], np.asarray(values, dtype=float)[order]
    gaps = np.flatnonzero(np.diff(xs) != 1) + 1
    return np.insert(xs, gaps, np.nan), np.insert(ys, gaps, np.nan)


def screening_figure(steps: Sequence[Step]) -> Figure:
    """screening.png of plot_diagnose (not saved): every candidate's screening score per
    round, the legend outside the axes (right) so no bar is hidden."""
    fig, ax = plt.subplots(figsize=(10, 3.8))
    width = 0.8 / max(len(steps), 1)
    names = sorted({k for s in steps for k in s.screened})
    for j, step in enumerate(steps):
        vals = [max(step.screened.get(k, 0.0), 1e-3) for k in names]
        label = f"round {j + 1}" + (f": {step.accepted.name} added" if step.accepted else
                                    ": nothing passes")
        ax.bar(np.arange(len(names)) + j * width, vals, width, label=label)
    ax.set_xticks(np.arange(len(names)) + 0.4 - width / 2)
    ax.set_xticklabels(names, rotation=20)
    ax.set_yscale("log")
    ax.set_ylabel("screening score")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    fig.tight_layout()
    return fig


def step_figure(j: int, step: Step) -> Figure:
    """One step picture of plot_diagnose (not saved): the residual signature the accepted
    effect removed, error along the arc (left) and tip error per held-out sample (right; the
    line broken between blocks that are not consecutive, every sample marked)."""
    assert step.accepted is not None and step.after is not None
    accepted = step.accepted.name
    fig, (arc, tip) = plt.subplots(1, 2, figsize=(11, 4))
    for scores, colour, label in ((step.before, "tab:red", "before"),
                                  (step.after, "tab:blue", f"with {accepted}")):
        arc.plot(scores.arc_mm, scores.arc_error_mm, "o-", color=colour, label=label)
        tip.plot(*break_at_gaps(scores.samples, scores.tip_mm), ".-", color=colour, ms=6,
                 label=label)
    for ax, xlabel, ylabel in ((arc, "arc length (mm)", "mean |model - measured| (mm), held-out"),
                               (tip, "held-out sample (line broken between blocks)",
                                "tip error (mm)")):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle(f"round {j + 1}: the residual signature of {accepted}")
    fig.tight_layout()
    return fig


def plot_diagnose(folder: str | Path, report: object) -> list[Path]:
    """The diagnose report's pictures: screening scores per round, and for every accepted
    effect the residual signature it removed (error along the arc, tip error per held-out
    sample, before and after)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    steps = report.steps  # type: ignore[attr-defined]
    out = [save(screening_figure(steps), folder / "screening.png")]
    for j, step in enumerate(steps):
        if step.accepted is None or step.after is None:
            continue
        out.append(save(step_figure(j, step), folder / f"step{j + 1}_{step.accepted.name}.png"))
    return out


def plot_alignment(path: str | Path, built: object) -> Path:
    """The run's commands over time and each instrument's measured motion on the run's
    clock once aligned: every hold shaded, its settled part darker, dropped holds red and
    holds still moving orange; the motion is the distance of the point standing for the
    instrument from where it started (so any sensor frame reads the same)."""
    from .instruments.build import BuiltDataset

    assert isinstance(built, BuiltDataset)
    rows = 1 + len(built.traces)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.6 + 2.2 * rows), sharex=True,
                             squeeze=False)
    ax0 = axes[0, 0]
    for j, name in enumerate(built.tendons):
        colour = TENDON_COLOURS[j % len(TENDON_COLOURS)]
        ax0.plot(built.run_time, built.run_command[:, j], color=colour, lw=1.2,
                 ls=("-", "--", ":", "-.")[j % 4], label=name)
    ax0.set_ylabel("command, mm")
    ax0.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    titles = {"fbgs": "FBGS shape", "mocap": "motion-capture tip"}
    for row, (name, (tau, motion)) in enumerate(built.traces.items(), start=1):
        ax = axes[row, 0]
        ok = np.all(np.isfinite(motion), axis=1)
        first = motion[ok][0] if ok.any() else np.zeros(3)
        ax.plot(tau[ok], np.linalg.norm(motion[ok] - first, axis=1), color="0.15", lw=0.7)
        align = next(a for a in built.alignments if a.instrument == name)
        ax.set_ylabel("moved, mm")
        text = align.describe().replace(" (", "\n(", 1)
        ax.set_title(f"{titles.get(name, name)}: {text}", fontsize=8, loc="left")
    for ax in axes[:, 0]:
        for hold in built.holds:
            shade = ("tab:red" if hold.index in built.dropped else
                     "tab:orange" if hold.index in built.unsettled else "tab:green")
            ax.axvspan(hold.start_s, hold.end_s, color=shade, alpha=0.08, lw=0)
            ax.axvspan(min(hold.start_s + built.settle_s, hold.end_s), hold.end_s,
                       color=shade, alpha=0.18, lw=0)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("run time, s")
    fig.suptitle(f"{len(built.actuation)} samples from {len(built.holds)} holds (green: "
                 f"settled part of each, after {built.settle_s:g} s; orange: still moving; "
                 "red: dropped)", fontsize=9)
    fig.tight_layout()
    return save(fig, path)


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
            for _, p in pts.iterrows():
                text = ", ".join(f"{c.split('.')[-1]} {_short(p[c])}" for c in shown_cols)
                ax.annotate(text, (p[x], p[y]), xytext=(6, -3), textcoords="offset points",
                            fontsize=7, color="0.25")
    failed = int((~frame["error"].isna()).sum())
    ax.set_xlabel(f"{x} ({'more' if maximize[0] else 'less'} is better)")
    ax.set_ylabel(f"{y} ({'more' if maximize[1] else 'less'} is better)")
    ax.set_title(title or f"{len(frame)} designs" + (f", {failed} failed" if failed else ""))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    return fig


def _short(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def plot_pareto(path: str | Path, frame: Any, x: str, y: str, front: np.ndarray, *,
                maximize: tuple[bool, bool] = (True, True), title: str = "",
                label_columns: Sequence[str] = ()) -> Path:
    """Two measures of a sweep's designs against each other, buildable ones coloured, the
    Pareto front drawn through, its designs named by ``label_columns`` (the varied keys)."""
    return save(pareto_figure(frame, x, y, front, maximize=maximize, title=title,
                              label_columns=label_columns), path)
