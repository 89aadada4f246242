"""What a reader trips on in a picture, from matplotlib's own layout: every text's window
extent after a draw (the renderer's), every legend's box and the data drawn.

``problems(fig)`` lists, in words:
- a text outside the figure (cut off when saved);
- two texts over each other (tick labels running together, a label crossing a title);
- a legend over data: a data point (a line's vertex, a scatter point) inside its box,
  for a legend inside its axes;
- a panel whose data fills too little of it (equal axes around far more than the data):
  the data's extent under ``fill`` of the panel in both directions.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import Collection
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.path import Path
from matplotlib.text import Text
from matplotlib.transforms import Bbox

SLACK_PX = 1.5


def _texts(fig: Figure) -> list[tuple[str, Text]]:
    """The texts a reader sees: titles, labels, annotations, legends, and the tick labels
    of ticks inside their axis's view (the others exist but are not drawn)."""
    ticks: set[int] = set()
    drawn: list[Text] = []
    for ax in fig.axes:
        axes = [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])
        for axis in axes:
            lo, hi = sorted(axis.get_view_interval())
            span = hi - lo
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                for label in (tick.label1, tick.label2):
                    ticks.add(id(label))
                    if (label.get_visible() and tick.get_visible()
                            and lo - 1e-9 * span <= tick.get_loc() <= hi + 1e-9 * span):
                        drawn.append(label)
    found = []
    for text in [*fig.findobj(Text), *drawn]:
        if id(text) in ticks and text not in drawn:
            continue
        if not text.get_visible() or not text.get_text().strip():
            continue
        if text.axes is not None and not text.axes.get_visible():
            continue
        found.append((text.get_text().replace("\n", " ")[:40], text))
    unique = {id(t): (n, t) for n, t in found}
    return list(unique.values())


def _outline(text: Text, box: Bbox, renderer: object) -> Path:
    """The text's own rectangle, turned as the text is (its window extent is the box
    around it, which for a turned label covers far more than its letters)."""
    angle = math.radians(text.get_rotation() % 180.0)
    if abs(math.sin(angle)) < 1e-6 or abs(math.cos(angle)) < 1e-6:
        return Path([(box.x0, box.y0), (box.x1, box.y0), (box.x1, box.y1), (box.x0, box.y1),
                     (box.x0, box.y0)], closed=True)
    lines = text.get_text().split("\n")
    sizes = [renderer.get_text_width_height_descent(  # type: ignore[attr-defined]
        line, text.get_fontproperties(), ismath=False) for line in lines]
    w = max(size[0] for size in sizes) - 2.0
    h = sum(size[1] for size in sizes) - 2.0
    cx, cy = 0.5 * (box.x0 + box.x1), 0.5 * (box.y0 + box.y1)
    turn = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h], [-w, -h]]) / 2 @ turn.T
    return Path(corners + [cx, cy], closed=True)


def _overlap(a: Bbox, b: Bbox) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def _data_points(ax: Axes) -> np.ndarray:
    """Display coordinates of the data an axes draws (lines' vertices, scatter points)."""
    pts = []
    for line in ax.get_lines():
        if line.get_visible() and line.get_gid() != "legend":
            xy = line.get_xydata()
            if len(xy):
                pts.append(line.get_transform().transform(np.asarray(xy, dtype=float)))
    for coll in ax.collections:
        if isinstance(coll, Collection) and coll.get_visible():
            offsets = coll.get_offsets()
            if len(offsets) and coll.get_offset_transform() is not None:
                pts.append(coll.get_offset_transform().transform(np.asarray(offsets)))
    if not pts:
        return np.zeros((0, 2))
    every = np.vstack(pts)
    return every[np.all(np.isfinite(every), axis=1)]


def problems(fig: Figure, *, fill: float = 0.35, skip_fill: tuple[str, ...] = ()) -> list[str]:
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    frame = fig.bbox
    found: list[str] = []
    texts = [(name, text, text.get_window_extent(renderer)) for name, text in _texts(fig)]
    for name, _, box in texts:
        if (box.x0 < frame.x0 - SLACK_PX or box.y0 < frame.y0 - SLACK_PX
                or box.x1 > frame.x1 + SLACK_PX or box.y1 > frame.y1 + SLACK_PX):
            found.append(f"text outside the figure: {name!r}")
    for (na, ta, a), (nb, tb, b) in combinations(texts, 2):
        if _overlap(a, b) > 4.0:
            shrunk = [Bbox.from_extents(x.x0 + 1, x.y0 + 1, x.x1 - 1, x.y1 - 1) for x in (a, b)]
            if _outline(ta, shrunk[0], renderer).intersects_path(
                    _outline(tb, shrunk[1], renderer), filled=True):
                found.append(f"texts over each other: {na!r} and {nb!r}")
    for ax in fig.axes:
        if not ax.get_visible() or ax.name == "3d":
            continue
        legend = ax.get_legend()
        if isinstance(legend, Legend) and legend.get_visible():
            box = legend.get_window_extent(renderer)
            if _overlap(box, ax.get_window_extent(renderer)) > 0:
                pts = _data_points(ax)
                inside = ((pts[:, 0] > box.x0) & (pts[:, 0] < box.x1) & (pts[:, 1] > box.y0)
                          & (pts[:, 1] < box.y1)).sum() if len(pts) else 0
                if inside:
                    found.append(f"legend over {inside} data points in {ax.get_label()!r}")
        if ax.get_label() in skip_fill or not ax.axison:
            continue
        pts = _data_points(ax)
        panel = ax.get_window_extent(renderer)
        if len(pts) >= 2 and panel.width > 0 and panel.height > 0:
            inside = pts[(pts[:, 0] >= panel.x0) & (pts[:, 0] <= panel.x1)
                         & (pts[:, 1] >= panel.y0) & (pts[:, 1] <= panel.y1)]
            if len(inside) >= 2:
                wide = np.ptp(inside[:, 0]) / panel.width
                high = np.ptp(inside[:, 1]) / panel.height
                if max(wide, high) < fill:
                    found.append(f"data fills {100 * wide:.0f}% x {100 * high:.0f}% of "
                                 f"panel {ax.get_label() or ax.get_title()!r}")
    return found

