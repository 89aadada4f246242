"""What every picture shares: the non-interactive backend, the colours, atomic saving and
equal-scale axes."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import ListedColormap, Normalize  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
from mpl_toolkits.mplot3d import proj3d  # noqa: E402
from mpl_toolkits.mplot3d.axes3d import Axes3D  # noqa: E402

from ..io.files import atomic_path  # noqa: E402

# tab10 is a ListedColormap whose colours are RGB tuples (the stubs type .colors loosely).
TENDON_COLOURS = cast("Sequence[tuple[float, float, float]]",
                      cast(ListedColormap, matplotlib.colormaps["tab10"]).colors)
# The three orthogonal views of a shape: (title, horizontal axis, vertical axis).
SHAPE_VIEWS = (("x-z", 0, 2), ("y-z", 1, 2), ("x-y, from above", 0, 1))
# Backbones coloured by sample: viridis without its pale yellow end (kept visible on white).
SAMPLE_CMAP = ListedColormap(matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, 256)),
                             name="ujtool-samples")
DPI = 110


def save(fig: Figure, path: str | Path) -> Path:
    """Write a figure (creating its folder), atomically, in the format its suffix names
    (ujtool.io.files.PICTURE_SUFFIXES), and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path


def sample_colours(shapes: Sequence[Any], labels: Sequence[str] | None
                   ) -> tuple[list[Any], ScalarMappable | None, list[float], list[str]]:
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


def box_around(points: np.ndarray, least: float) -> tuple[np.ndarray, np.ndarray]:
    """Limits (lo, hi) of a box around the points (N, 3), shaped like them rather than a
    cube so a slender robot fills its panel: each side at least ``least`` mm and at least
    half the longest, with a 5 % margin."""
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    half = (hi - lo) / 2
    centre, half = (lo + hi) / 2, np.maximum(half, max(least / 2, half.max() / 2)) * 1.05
    return centre - half, centre + half


def equal_box_3d(ax: Axes3D, lo: np.ndarray, hi: np.ndarray, fill: float = 0.9) -> None:
    """The one equal-scale rule of every 3-D view: limits lo..hi on the three axes and a box
    of the same proportions, zoomed so that its picture fills ``fill`` of the axes' width or
    height (mplot3d would fit the box's diagonal, which leaves a long robot small); a few
    round ticks per axis, fewer on a short one, so their labels do not run together."""
    ax.set_xlim(float(lo[0]), float(hi[0]))
    ax.set_ylim(float(lo[1]), float(hi[1]))
    ax.set_zlim(float(lo[2]), float(hi[2]))
    size = tuple(float(v) for v in hi - lo)
    ax.set_box_aspect(size, zoom=1.0)
    ax.apply_aspect()
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))), dtype=float)
    x, y, _ = proj3d.proj_transform(*corners.T, ax.get_proj())
    shown = np.ptp(ax.transData.transform(np.column_stack([x, y])), axis=0)
    zoom = fill * min(ax.bbox.width / shown[0], ax.bbox.height / shown[1])
    ax.set_box_aspect(size, zoom=float(zoom))
    longest = max(size)
    for axis, extent in zip((ax.xaxis, ax.yaxis, ax.zaxis), size, strict=True):
        bins = int(np.clip(round(4 * extent / max(longest, 1e-9)), 2, 4))
        axis.set_major_locator(MaxNLocator(nbins=bins, steps=[1, 2, 5, 10]))


def view_span(view: Axes, points: np.ndarray, a: int, b: int, least: float) -> None:
    """Let one orthogonal view's data limits hold the points (N, 3) and span at least
    ``least`` mm each way (equal axes then widen the other way as the panel needs)."""
    corners = []
    for k in (a, b):
        lo, hi = float(np.nanmin(points[:, k])), float(np.nanmax(points[:, k]))
        half = max((hi - lo) / 2, least / 2)
        corners.append(((lo + hi) / 2 - half, (lo + hi) / 2 + half))
    view.update_datalim(np.array(corners).T)
    view.autoscale_view()
