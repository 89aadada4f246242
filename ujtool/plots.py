"""Every picture ujtool draws, in one place (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from mpl_toolkits.mplot3d.axes3d import Axes3D  # noqa: E402

from .files import atomic_path  # noqa: E402
from .model.kinematics import link_frames, world_way_points  # noqa: E402

# tab10 is a ListedColormap whose colours are RGB tuples (the stubs type .colors loosely).
TENDON_COLOURS = cast("Sequence[tuple[float, float, float]]",
                      cast(ListedColormap, matplotlib.colormaps["tab10"]).colors)


def save(fig: plt.Figure, path: str | Path) -> Path:
    """Write a figure (creating its folder), atomically, in the format its suffix names
    (ujtool.files.PICTURE_SUFFIXES), and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path


def set_equal_3d(ax: Axes3D, points: np.ndarray) -> None:
    """Equal scale on all three axes around the given points (N, 3)."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1.0) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def _tube_ring(radius: float, z: float, frame: np.ndarray, origin: np.ndarray) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 33)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], axis=1)
    return origin + ring @ frame.T


def plot_shape(path: str | Path, shapes: Sequence, *, title: str = "",
               tube_radius: float | None = None, labels: Sequence[str] | None = None) -> Path:
    """Draw estimated shapes: backbone, link outlines and tendon paths, equal axes.

    ``shapes`` are ``ujtool.Shape`` objects of one robot (drawn over each other).
    """
    fig = plt.figure(figsize=(7.5, 7.5))
    ax = fig.add_subplot(projection="3d")
    every = []
    for j, shape in enumerate(shapes):
        eq = shape.equilibrium
        chain = eq.chain
        pts = shape.backbone_mm
        every.append(pts)
        label = labels[j] if labels else "backbone"
        ax.plot(*pts.T, "-", color="0.15", lw=2.5, label=label if j == 0 or labels else None)
        ax.plot(*pts[:-1].T, "o", color="0.15", ms=4,
                label="joints" if j == 0 else None)
        frames, origins = link_frames(eq.joint_angles, chain.link_lengths)
        if tube_radius:
            for k in range(chain.n_joints):
                for z in (0.0, chain.link_lengths[k]):
                    ring = _tube_ring(tube_radius, z, frames[k], origins[k])
                    ax.plot(*ring.T, color="0.6", lw=0.6)
        wp = world_way_points(eq.joint_angles, chain.link_lengths, chain.way_points)
        for i, name in enumerate(shape.names):
            colour = TENDON_COLOURS[i % len(TENDON_COLOURS)]
            tension = shape.tensions[name]
            style = "-" if tension > 0 else ":"
            tag = f"{name} ({'slack' if tension <= 0 else f'T={tension:.2f}'})"
            ax.plot(*wp[i].T, style, color=colour, lw=1.4, label=tag if j == 0 else None)
            every.append(wp[i])
        ax.plot(*pts[-1], "*", color="crimson", ms=12, label="tip" if j == 0 else None)
    set_equal_3d(ax, np.vstack(every))
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def plot_plan(path: str | Path, time_s: np.ndarray, displacement_mm: np.ndarray,
              tendons: Sequence[str], *, title: str = "",
              limits_mm: Sequence[float] | None = None) -> Path:
    """Planned tendon displacement (mm) over time (s), one line per tendon; dashed lines
    at each tendon's ``max_displacement`` when given."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, name in enumerate(tendons):
        colour = TENDON_COLOURS[i % len(TENDON_COLOURS)]
        ax.plot(time_s, displacement_mm[:, i], color=colour, lw=1.6, label=name)
        if limits_mm is not None:
            for sign in (1, -1):
                ax.axhline(sign * limits_mm[i], color=colour, ls="--", lw=0.8, alpha=0.6)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("displacement (mm, > 0 pulls)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return save(fig, path)


def plot_assembly(path: str | Path, vertices: np.ndarray, faces: np.ndarray, *,
                  title: str = "", max_faces: int = 60000) -> Path:
    """Shaded render of a triangle mesh (vertices (V, 3) mm, faces (F, 3)), equal axes."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris = vertices[faces[:: max(1, len(faces) // max_faces)]]
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    shade = 0.35 + 0.65 * np.clip(normal @ light, 0, 1)
    fig = plt.figure(figsize=(6, 8))
    ax = fig.add_subplot(projection="3d")
    ax.add_collection3d(Poly3DCollection(tris, facecolors=plt.cm.Greys(0.25 + 0.6 * shade),
                                         edgecolors="none"))
    set_equal_3d(ax, vertices)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(title)
    fig.tight_layout()
    return save(fig, path)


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


def plot_diagnose(folder: str | Path, report: object) -> list[Path]:
    """The diagnose report's pictures: screening scores per round, and for every accepted
    effect the residual signature it removed (error along the arc, tip error per held-out
    sample, before and after)."""
    import numpy as np

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    steps = report.steps  # type: ignore[attr-defined]
    fig, ax = plt.subplots(figsize=(8, 3.8))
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
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.append(folder / "screening.png")
    save(fig, out[-1])
    for j, step in enumerate(steps):
        if step.accepted is None or step.after is None:
            continue
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        panels = [("arc_mm", "arc_error_mm", "o-", "arc length (mm)",
                   "mean |model - measured| (mm), held-out"),
                  ("samples", "tip_mm", ".-", "held-out sample", "tip error (mm)")]
        for ax, (x, y, style, xlabel, ylabel) in zip(axes, panels, strict=True):
            for scores, colour, label in ((step.before, "tab:red", "before"),
                                          (step.after, "tab:blue",
                                           f"with {step.accepted.name}")):
                ax.plot(getattr(scores, x), getattr(scores, y), style, color=colour,
                        label=label)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"round {j + 1}: the residual signature of {step.accepted.name}")
        fig.tight_layout()
        out.append(folder / f"step{j + 1}_{step.accepted.name}.png")
        save(fig, out[-1])
    return out


def plot_alignment(path: str | Path, built: object) -> Path:
    """The run's commands over time and each instrument's measured motion on the run's
    clock once aligned: every hold shaded, its settled part darker, dropped holds red and
    holds still moving orange; the motion is the distance of the point standing for the
    instrument from where it started (so any sensor frame reads the same)."""
    from .instruments.dataset import BuiltDataset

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
