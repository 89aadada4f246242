"""The pictures of `design parts` a person can check: ``assembly.png`` and ``joint.png``.

Both are drawn from the objects the other files are written from, not from a separate
drawing:

- ``assembly.png``: the parts' solids placed as ``parts.pose_assembly`` places them (one
  colour per part kind, Lambert-shaded), from a 3-D view and two orthographic side views
  with equal axes, and a close-up of one joint (the most bent one; joint 1 when straight)
  cut open toward the viewer. The tendon paths are the model's way points posed by
  ``model.kinematics.world_way_points``, one colour per tendon, drawn through the parts
  (they run inside the links' channels).
- ``joint.png``: the unrolled cut pattern ``JointGeometry.outline`` (what ``joint.dxf``
  holds, in its coordinates) with its dimensions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import manifold3d as mf
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch, Rectangle
from matplotlib.path import Path as MplPath
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from mpl_toolkits.mplot3d.axes3d import Axes3D

from ..io.description import tendon_way_points
from ..model.kinematics import link_frames, world_way_points
from ..plots.base import equal_box_3d, save
from .joint import SEAM, TUBE_SEGMENTS, JointGeometry
from .parts import Design, Part, Placement, placements

Array = np.ndarray

# One colour per part kind: laser-cut steel module, printed link, base adapter.
PART_COLOURS: dict[str, tuple[float, float, float]] = {
    "joint": (0.50, 0.60, 0.76), "link": (0.93, 0.84, 0.62), "base": (0.45, 0.45, 0.48)}
PART_LABELS = {"joint": "joint module (laser-cut tube)", "link": "printed link",
               "base": "base adapter"}
TENDON_COLOURS = cast("Sequence[tuple[float, float, float]]",
                      cast(ListedColormap, matplotlib.colormaps["tab10"]).colors)
# Meshes are simplified within this (mm) for the picture: far below a pixel of the whole
# robot (~0.3 mm), and it keeps the render at ~35k triangles for the 10-link prototype.
RENDER_TOLERANCE_MM = 0.03
CLOSE_UP_TOLERANCE_MM = 0.005
CLOSE_UP_REACH_MM = 2.5      # how far past each link face the close-up shows the links
VIEW_3D = (18.0, -58.0)      # elevation, azimuth (deg) of the 3-D views
AMBIENT, DIFFUSE, HEADLIGHT = 0.32, 0.50, 0.22
PANEL_HEIGHT_IN = 5.6        # the views' height in assembly.png
CLOSE_UP_WIDTH_IN = 4.4
ORTHO_WIDTH_IN = 6.5         # most the two side views may take together
VIEW_MARGIN_IN = (0.5, 0.45, 0.3)  # left (tick labels), bottom (label), top (title)
Z_LABELS_IN = 0.35  # room right of the 3-D view for its z tick labels and label


# -- the parts, placed as pose_assembly places them -------------------------------------------

def _state(design: Design, joint_angles: Array | None) -> Array:
    n = design.robot.n_joints
    return np.zeros(2 * n) if joint_angles is None else np.asarray(joint_angles, dtype=float)


class _Meshes:
    """Triangles of each distinct part, simplified once, in the part's own frame."""

    def __init__(self, tolerance: float) -> None:
        self.tolerance = tolerance
        self._cache: dict[int, Array] = {}

    def triangles(self, part: Part) -> Array:
        key = id(part.solid)
        if key not in self._cache:
            mesh = part.solid.simplify(self.tolerance).to_mesh()
            vertices = np.asarray(mesh.vert_properties)[:, :3].astype(float)
            self._cache[key] = vertices[np.asarray(mesh.tri_verts)]
        return self._cache[key]


@dataclass
class _Scene:
    """World triangles (F, 3, 3), their outward unit normals and base colours (F, 3)."""

    triangles: Array
    normals: Array
    colours: Array

    @classmethod
    def of(cls, pieces: list[tuple[Array, str]]) -> _Scene:
        tris = np.concatenate([t for t, _ in pieces]) if pieces else np.zeros((0, 3, 3))
        colours = np.concatenate([np.tile(PART_COLOURS[kind], (len(t), 1))
                                  for t, kind in pieces]) if pieces else np.zeros((0, 3))
        normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
        return cls(tris, normal, colours)

    def shaded(self, toward: Array, light: Array, mask: Array | None = None) -> Array:
        """Lambert shading: ambient, a key light and a headlight (from the viewer)."""
        n = self.normals if mask is None else self.normals[mask]
        c = self.colours if mask is None else self.colours[mask]
        level = (AMBIENT + DIFFUSE * np.clip(n @ light, 0, None)
                 + HEADLIGHT * np.abs(n @ toward))
        return np.clip(c * level[:, None], 0.0, 1.0)


def _posed(p: Placement, meshes: _Meshes) -> Array:
    return meshes.triangles(p.part) @ p.rotation.T + p.origin


def _eye(elevation_deg: float, azimuth_deg: float) -> Array:
    """Unit vector from the scene toward the viewer of an mplot3d view."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def _key_light(toward: Array, up: Array) -> Array:
    """Light from the viewer's upper left."""
    right = np.cross(up, toward)
    right /= np.linalg.norm(right)
    light = 0.55 * toward + 0.65 * up - 0.5 * right
    return light / np.linalg.norm(light)


# -- the assembly picture ---------------------------------------------------------------------

def close_up_joint(joint_angles: Array) -> int:
    """The joint the close-up shows (1-based): the most bent one, hypot(alpha, beta); joint
    1 when the robot is straight."""
    q = np.asarray(joint_angles, dtype=float)
    return int(np.argmax(np.hypot(q[0::2], q[1::2]))) + 1


def posed_tendons(design: Design, joint_angles: Array | None = None) -> dict[str, Array]:
    """Every tendon's posed way points (world, mm): the model's, NaN rows dropped."""
    q = _state(design, joint_angles)
    robot = design.robot
    wp = world_way_points(q, robot.link_lengths, tendon_way_points(robot))
    return {t.name: wp[i][~np.isnan(wp[i]).any(axis=1)] for i, t in enumerate(robot.tendons)}


def assembly_figure(design: Design, joint_angles: Array | None = None) -> Figure:
    """The posed assembly: a 3-D view (label ``view-3d``), a front view along +y
    (``view-front``: x-z), a side view along -x (``view-side``: y-z), all with equal axes,
    and a close-up (``close-up``) of joint ``close_up_joint``; tendons drawn in each (lines
    with gid ``tendon:NAME``, the posed way points)."""
    q = _state(design, joint_angles)
    robot = design.robot
    placed = placements(design, q)
    meshes = _Meshes(RENDER_TOLERANCE_MM)
    scene = _Scene.of([(_posed(p, meshes), p.kind) for p in placed])
    tendons = posed_tendons(design, q)
    joint = close_up_joint(q)
    origins = link_frames(q, robot.link_lengths)[1]
    centre = origins[joint - 1]

    half = _close_up_half(design)
    up = np.array([0.0, 0.0, 1.0])
    views = {"view-front": (np.array([1.0, 0, 0]), "front (along +y)"),
             "view-side": (np.array([0, 1.0, 0]), "side (along -x)")}
    corners = {name: np.array([float(centre @ right) - half, float(centre[2]) - half])
               for name, (right, _) in views.items()}
    limits = {name: _ortho_limits(scene, tendons, right, up,
                                  np.vstack([corners[name], corners[name] + 2 * half]))
              for name, (right, _) in views.items()}
    every = np.vstack([scene.triangles.reshape(-1, 3), *tendons.values()])
    lo3, hi3 = every.min(axis=0) - 3.0, every.max(axis=0) + 3.0

    fig, boxes = _layout(hi3 - lo3, {name: hi - lo for name, (lo, hi) in limits.items()})
    ax3 = cast(Axes3D, fig.add_axes(boxes["view-3d"], projection="3d", label="view-3d"))
    ax3.patch.set_visible(False)
    _view_3d(ax3, scene, tendons, lo3, hi3)
    ax3.set_title("3-D view", fontsize=10)
    for name, (right, title) in views.items():
        ax = fig.add_axes(boxes[name], label=name)
        _view_ortho(ax, scene, tendons, right, up, limits[name])
        ax.set_title(title, fontsize=10)
        ax.add_patch(Rectangle(tuple(corners[name]), 2 * half, 2 * half, fill=False,
                               ec="crimson", lw=1.0, zorder=6))
        ax.annotate(f"joint {joint}", (float(corners[name][0]), float(centre[2]) + half),
                    xytext=(0, 2), textcoords="offset points", color="crimson", fontsize=8,
                    va="bottom", zorder=7,
                    bbox=dict(fc="white", ec="none", alpha=0.85, pad=0.5))
    close = cast(Axes3D, fig.add_axes(boxes["close-up"], projection="3d", label="close-up"))
    _close_up(close, design, placed, joint, tendons)

    legend = fig.add_axes(boxes["legend"])
    legend.axis("off")
    handles: list[Any] = [Patch(fc=PART_COLOURS[k], ec="0.3", label=PART_LABELS[k])
                          for k in ("joint", "link", "base")]
    handles += [Line2D([], [], color=TENDON_COLOURS[i % len(TENDON_COLOURS)], lw=2,
                       label=f"tendon {name}") for i, name in enumerate(tendons)]
    legend.legend(handles=handles, loc="center", ncol=len(handles), fontsize=9,
                  frameon=False, title="tendon paths: the model's posed way points, drawn "
                  "through the parts (they run in the links' channels)", title_fontsize=8)
    bend = np.degrees(np.hypot(q[0::2], q[1::2]))
    pose = ("straight" if not bend.any() else
            f"posed: largest bend {bend.max():.2f}\N{DEGREE SIGN} (joint {joint}), "
            f"tip at ({origins[-1][0]:.1f}, {origins[-1][1]:.1f}, {origins[-1][2]:.1f}) mm")
    fig.suptitle(f"{robot.name}: {robot.n_joints} joints, {len(design.links)} distinct links; "
                 f"{pose}", fontsize=12)
    return fig


def plot_assembly_views(path: str | Path, design: Design,
                        joint_angles: Array | None = None) -> Path:
    """Write ``assembly_figure`` (atomically)."""
    return save(assembly_figure(design, joint_angles), path)


def _projected_aspect(size: Array, elevation_deg: float, azimuth_deg: float) -> float:
    """Width over height of a box of ``size`` (mm) in an orthographic mplot3d view."""
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    right = np.array([-math.sin(a), math.cos(a), 0.0])
    up = np.array([-math.sin(e) * math.cos(a), -math.sin(e) * math.sin(a), math.cos(e)])
    return float(np.abs(size * right).sum() / np.abs(size * up).sum())


Box = tuple[float, float, float, float]


def _layout(size_3d: Array, ortho: dict[str, Array]) -> tuple[Figure, dict[str, Box]]:
    """A figure sized to its content and the box (figure fractions) of every panel: the 3-D
    view as wide as its box looks, the two side views at one scale (mm per inch), the
    close-up, and the legend below."""
    hp, (ml, mb, mt) = PANEL_HEIGHT_IN, VIEW_MARGIN_IN
    gap, edge, top_band, bottom_band = 0.3, 0.15, 0.55, 0.75
    w3 = float(np.clip((hp - 0.6) * _projected_aspect(size_3d, *VIEW_3D) + 0.9, 1.8, 5.0))
    sizes = list(ortho.values())
    height = max(float(v[1]) for v in sizes)
    scale = min((hp - mb - mt) / height, ORTHO_WIDTH_IN / sum(float(v[0]) for v in sizes))
    widths = [float(v[0]) * scale for v in sizes]
    fw = (edge + w3 + Z_LABELS_IN + sum(ml + w + gap for w in widths) + gap
          + CLOSE_UP_WIDTH_IN + edge)
    fh = top_band + hp + bottom_band
    fig = plt.figure(figsize=(fw, fh))

    def box(x: float, y: float, w: float, h: float) -> Box:
        return (x / fw, y / fh, w / fw, h / fh)

    # mplot3d draws in the largest square of its axes: a square as high as the panel,
    # centred on the column (its background is not drawn, so it may overhang)
    boxes = {"view-3d": box(edge + w3 / 2 - hp / 2, bottom_band, hp, hp)}
    x = edge + w3 + gap + Z_LABELS_IN
    for (name, v), w in zip(ortho.items(), widths, strict=True):
        h = float(v[1]) * scale
        y = bottom_band + mb + (hp - mb - mt - h) / 2
        boxes[name] = box(x + ml, y, w, h)
        x += ml + w + gap
    boxes["close-up"] = box(x, bottom_band, CLOSE_UP_WIDTH_IN, hp)
    boxes["legend"] = box(edge, 0.05, fw - 2 * edge, bottom_band - 0.15)
    return fig, boxes


def _style_3d(ax: Axes3D) -> None:
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((0.97, 0.97, 0.97, 1.0))
        axis._axinfo["grid"]["color"] = (0.85, 0.85, 0.85, 1.0)
    ax.tick_params(labelsize=7, pad=0)
    ax.computed_zorder = False  # tendons drawn over the parts, in the order added


def _view_3d(ax: Axes3D, scene: _Scene, tendons: dict[str, Array], lo: Array,
             hi: Array) -> None:
    elev, azim = VIEW_3D
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim)
    toward = _eye(elev, azim)
    visible = scene.normals @ toward > 0
    colours = scene.shaded(toward, _key_light(toward, np.array([0, 0, 1.0])), visible)
    ax.add_collection3d(Poly3DCollection(scene.triangles[visible], facecolors=colours,
                                         edgecolors=colours, linewidths=0.15, zorder=1))
    for i, (name, pts) in enumerate(tendons.items()):
        ax.plot(*pts.T, color=TENDON_COLOURS[i % len(TENDON_COLOURS)], lw=1.4, zorder=3,
                gid=f"tendon:{name}")
    equal_box_3d(ax, lo, hi, fill=0.9)
    _style_3d(ax)
    # few ticks on the short axes: at 7 pt, five labels on a 25 mm wide robot run together
    from matplotlib.ticker import MaxNLocator

    for axis, count, (a, b) in ((ax.xaxis, 3, (lo[0], hi[0])), (ax.yaxis, 2, (lo[1], hi[1])),
                                (ax.zaxis, 4, (lo[2], hi[2]))):
        ticks = MaxNLocator(count, steps=[1, 2, 5, 10]).tick_values(a, b)
        axis.set_ticks([t for t in ticks if a <= t <= b and (b - a > 60 or t % 20 == 0)])
    ax.tick_params(axis="z", pad=3)  # clear of the tick marks (pad 0 overlaps "150")
    ax.set_xlabel("x (mm)", fontsize=8, labelpad=-4)
    ax.set_ylabel("y (mm)", fontsize=8, labelpad=-4)
    ax.set_zlabel("z (mm)", fontsize=8, labelpad=-2)


def _ortho_limits(scene: _Scene, tendons: dict[str, Array], right: Array, up: Array,
                  also: Array) -> tuple[Array, Array]:
    """Lower and upper corner (mm, in the view's plane) that take in the parts, the tendons
    and the points ``also``, 2 mm to spare."""
    pts = np.vstack([scene.triangles.reshape(-1, 3), *tendons.values()])
    shown = np.vstack([np.column_stack([pts @ right, pts @ up]), also])
    return shown.min(axis=0) - 2.0, shown.max(axis=0) + 2.0


def _view_ortho(ax: Axes, scene: _Scene, tendons: dict[str, Array], right: Array,
                up: Array, limits: tuple[Array, Array]) -> None:
    """Orthographic view on a 2-D axes: back faces culled, far triangles painted first."""
    toward = np.cross(right, up)
    visible = scene.normals @ toward > 0
    tris = scene.triangles[visible]
    colours = scene.shaded(toward, _key_light(toward, up), visible)
    order = np.argsort(tris.mean(axis=1) @ toward)
    flat = np.stack([tris @ right, tris @ up], axis=-1)[order]
    ax.add_collection(PolyCollection(cast(Any, flat), facecolors=colours[order],
                                     edgecolors=colours[order], linewidths=0.2, zorder=1))
    for i, (name, pts) in enumerate(tendons.items()):
        ax.plot(pts @ right, pts @ up, color=TENDON_COLOURS[i % len(TENDON_COLOURS)], lw=1.2,
                zorder=3, gid=f"tendon:{name}")
    lo, hi = limits
    ax.set_xlim(float(lo[0]), float(hi[0]))
    ax.set_ylim(float(lo[1]), float(hi[1]))
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_xlabel(f"{'xyz'[int(np.argmax(np.abs(right)))]} (mm)", fontsize=8)
    ax.set_ylabel("z (mm)", fontsize=8, labelpad=0)
    ax.grid(alpha=0.25, lw=0.5)


def _close_up_half(design: Design) -> float:
    """Half the side of the square (mm) that marks the close-up in the side views: the
    module and the link ends within ``CLOSE_UP_REACH_MM`` of its faces fit in it at any
    orientation."""
    g = design.geometry
    return math.hypot(g.r_link_outer, g.face + CLOSE_UP_REACH_MM) * 1.02


def _close_up(ax: Axes3D, design: Design, placed: list[Placement], joint: int,
              tendons: dict[str, Array]) -> None:
    """Joint ``joint``'s module with the two link ends next to it (within
    ``CLOSE_UP_REACH_MM`` of its faces), the quarter facing the viewer cut away between the
    planes through two pivots: the lobes show in section in their sockets, and the
    tendons' crossing inside the module is in plain view."""
    g = design.geometry
    module = next(p for p in placed if p.kind == "joint" and p.number == joint)
    near = [p for p in placed if (p.kind != "joint" and p.number in (joint - 1, joint))]
    centre, frame = module.origin, module.rotation
    elev, azim = VIEW_3D
    toward = _eye(elev, azim)
    # the quarter of the module (between two pivots) that faces the viewer
    seen = frame.T @ toward
    quarter = int(math.floor(math.degrees(math.atan2(seen[1], seen[0])) / 90.0)) % 4
    reach = g.face + CLOSE_UP_REACH_MM
    big = 2 * (g.r_link_outer + 1)
    keep = (mf.Manifold.cylinder(2 * reach, g.r_link_outer + 1, quality=TUBE_SEGMENTS)
            .translate((0, 0, -reach))
            - mf.Manifold.cube((big, big, 2 * reach + 2)).translate((0, 0, -reach - 1))
            .rotate((0, 0, 90.0 * quarter)))
    keep = keep.transform(np.column_stack([frame, centre]))
    pieces = []
    for p in [module, *near]:
        solid = p.part.solid.transform(np.column_stack([p.rotation, p.origin])) ^ keep
        mesh = solid.simplify(CLOSE_UP_TOLERANCE_MM).to_mesh()
        vertices = np.asarray(mesh.vert_properties)[:, :3].astype(float)
        pieces.append((vertices[np.asarray(mesh.tri_verts)], p.kind))
    scene = _Scene.of(pieces)
    visible = scene.normals @ toward > 0
    colours = scene.shaded(toward, _key_light(toward, frame[:, 2]), visible)
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim)
    ax.add_collection3d(Poly3DCollection(scene.triangles[visible], facecolors=colours,
                                         edgecolors=colours, linewidths=0.1, zorder=1))
    k = joint - 1  # the crossing: link k-1's distal way point (the base point) to link k's
    shown = [scene.triangles.reshape(-1, 3), centre[None]]
    for i, (name, pts) in enumerate(tendons.items()):
        colour = TENDON_COLOURS[i % len(TENDON_COLOURS)]
        if len(pts) < 2 * k + 2:
            continue
        segment = _clipped_crossing(pts, k, centre, frame, reach)
        ax.plot(*segment.T, color=colour, lw=2.2, zorder=3, gid=f"tendon:{name}")
        ax.plot(*pts[2 * k: 2 * k + 2].T, "o", color=colour, ms=4, zorder=4)
        shown.append(segment)
    every = np.vstack(shown)
    equal_box_3d(ax, every.min(axis=0) - 1.0, every.max(axis=0) + 1.0, fill=0.8)
    _style_3d(ax)
    ax.set_title(f"close-up: joint {joint}, a quarter cut away", fontsize=10)
    ax.text2D(0.5, -0.02, f"sections through the {90 * quarter}\N{DEGREE SIGN} and "
              f"{90 * (quarter + 1) % 360}\N{DEGREE SIGN} pivots\n"
              "dots: the tendons' way points on the link faces",
              transform=ax.transAxes, ha="center", fontsize=8)
    ax.set_xlabel("x (mm)", fontsize=8, labelpad=-4)
    ax.set_ylabel("y (mm)", fontsize=8, labelpad=-4)
    ax.set_zlabel("z (mm)", fontsize=8, labelpad=-2)


def _clipped_crossing(pts: Array, k: int, centre: Array, frame: Array, reach: float) -> Array:
    """The tendon across joint k+1 (0-based k): way points 2k and 2k+1 (on the two link
    faces), with the model's segments on either side cut where they leave the close-up
    (|z| = ``reach`` in the module's frame)."""

    def clip(inner: Array, outer: Array) -> Array:
        a, b = (inner - centre) @ frame, (outer - centre) @ frame
        dz = b[2] - a[2]
        t = 1.0 if abs(dz) < 1e-12 else (math.copysign(reach, dz) - a[2]) / dz
        return inner + min(max(t, 0.0), 1.0) * (outer - inner)

    out = [pts[2 * k], pts[2 * k + 1]]
    if k >= 1:
        out.insert(0, clip(pts[2 * k], pts[2 * k - 1]))
    if 2 * k + 2 < len(pts):
        out.append(clip(pts[2 * k + 1], pts[2 * k + 2]))
    return np.array(out)


# -- the joint module's cut pattern -----------------------------------------------------------

def pattern_dimensions(geom: JointGeometry) -> dict[str, float]:
    """The dimensions ``joint.png`` labels (mm, on the pattern unless said otherwise)."""
    material = np.vstack(geom.outline())
    z = material[:, 1]
    ro, ri = geom.r_outer, geom.r_inner
    socket_u = 2 * ro * math.asin(min(1.0, geom.socket_radius / ri))
    neck_z = geom.slot_exit()
    slot_bore = 2 * float(geom.slot_half_width(np.array(neck_z)))
    slot_u = 2 * ro * math.asin(min(1.0, slot_bore / 2 / ri))
    mouth_bore = 2 * float(geom.slot_half_width(np.array(z.max())))
    return {
        "circumference": 2 * math.pi * ro,
        "ring_height": float(z.max() - z.min()),
        "seam_height": float(geom.top_edge(np.array(SEAM)) - geom.bottom_edge(np.array(SEAM))),
        "socket_diameter_bore": 2 * geom.socket_radius,
        "socket_width_pattern": socket_u,
        "slot_neck_z": neck_z,
        "slot_width_bore": slot_bore,
        "slot_width_pattern": slot_u,
        "slot_mouth_bore": mouth_bore,
        "slot_mouth_pattern": 2 * ro * math.asin(min(1.0, mouth_bore / 2 / ri)),
        "neck_width": 2 * geom.neck_half_width,
        "web": geom.socket_web_realized,
        "face": geom.face,
    }


def pivot_positions(geom: JointGeometry) -> dict[int, float]:
    """u (mm from the seam, along the outer surface) of each pivot, by azimuth in degrees."""
    out = {}
    for deg in (0, 90, 180, 270):
        theta = (math.radians(deg) - SEAM) % (2 * math.pi)
        out[deg] = geom.r_outer * theta
    return out


def joint_figure(geom: JointGeometry, title: str = "") -> Figure:
    """The unrolled cut pattern in ``joint.dxf``'s coordinates (x along the outer surface
    from the seam, z along the axis) with its dimensions; the outline is the line with gid
    ``outline``."""
    d = pattern_dimensions(geom)
    u0, c, zf = geom.r_outer * SEAM, d["circumference"], geom.z_far
    fig, ax = plt.subplots(figsize=(13.0, 5.0))
    fig.subplots_adjust(left=0.05, right=0.985, top=0.93, bottom=0.1)
    polys = [np.column_stack([p[:, 0] - u0, p[:, 1]]) for p in geom.outline()]
    codes, verts = [], []
    for p in polys:
        verts += [*p, p[0]]
        codes += [MplPath.MOVETO] + [MplPath.LINETO] * (len(p) - 1) + [MplPath.CLOSEPOLY]
    ax.add_patch(PathPatch(MplPath(np.array(verts), codes), fc=(*PART_COLOURS["joint"], 0.35),
                           ec="none"))
    for p in polys:
        closed = np.vstack([p, p[:1]])
        ax.plot(closed[:, 0], closed[:, 1], color="red", lw=1.2, gid="outline")
    for x in (0.0, c):
        ax.plot([x, x], [-zf, zf], color="0.5", lw=0.8, ls=(0, (4, 3)))
    ax.text(0.3, -zf + 0.1, "seam (45\N{DEGREE SIGN}), not cut", fontsize=7.5, color="0.4",
            va="bottom")
    for sign, name in ((1, "distal"), (-1, "proximal")):
        ax.axhline(sign * geom.face, color="0.45", lw=0.9, ls=":")
        mark = "+" if sign > 0 else "\N{MINUS SIGN}"
        ax.text(c / 2, sign * geom.face + 0.12 * sign,
                f"{name} link face at {mark}{geom.face:.2f} (joint.half_gap)",
                ha="center", va="bottom" if sign > 0 else "top", fontsize=8, color="0.35")
    ax.axhline(0.0, color="0.7", lw=0.6, ls="--")

    top, bottom = float(np.max([p[:, 1].max() for p in polys])), \
        float(np.min([p[:, 1].min() for p in polys]))
    # the unrolled width, over the top
    _dimension(ax, (0.0, zf + 0.9), (c, zf + 0.9),
               f"\N{GREEK SMALL LETTER PI}D = {c:.2f} (unrolled width, "
               f"\N{LATIN CAPITAL LETTER O WITH STROKE}{2 * geom.r_outer:g} outer)")
    # the ring's height, at the right; the seam edge's, at the left
    _dimension(ax, (c + 1.4, bottom), (c + 1.4, top), f"ring height\n{d['ring_height']:.2f}",
               vertical=True)
    h_seam = d["seam_height"] / 2
    _dimension(ax, (-1.4, -h_seam), (-1.4, h_seam), f"{d['seam_height']:.2f}\nat seam",
               vertical=True, side=-1)
    # the pivots: ordinate positions from the seam, below the pattern
    row = -zf - 0.3
    for deg, u in pivot_positions(geom).items():
        axis = "x" if deg in (0, 180) else "y"
        lobe = "proximal" if axis == "x" else "distal"
        ax.plot([u, u], [row, 0], color="0.35", lw=0.6, ls=(0, (2, 2)))
        ax.plot(u, 0, "+", color="k", ms=8)
        ax.text(u, row - 0.15, f"{deg}\N{DEGREE SIGN} ({axis} pivot, {lobe} lobe)\n"
                f"u = {u:.2f}", ha="center", va="top", fontsize=8)
    # one keyhole, dimensioned: the y pivot at 90 deg (socket below, slot opening upward)
    u90 = pivot_positions(geom)[90]
    rs = geom.socket_radius
    _dimension(ax, (u90 - d["socket_width_pattern"] / 2, -rs - 0.45),
               (u90 + d["socket_width_pattern"] / 2, -rs - 0.45), "", size=7.5)
    # its value below the pattern's lowest edge (inside, it would cross the outline)
    ax.annotate(f"socket {d['socket_width_pattern']:.2f} "
                f"(\N{LATIN CAPITAL LETTER O WITH STROKE}{d['socket_diameter_bore']:.2f} at "
                "the bore)", xy=(u90, -rs - 0.45), xytext=(u90, bottom - 0.3), ha="center",
                va="top", fontsize=7.5, arrowprops=dict(arrowstyle="-", lw=0.5, color="0.4"),
                bbox=dict(fc="white", ec="none", alpha=0.9, pad=0.3))
    z_neck = d["slot_neck_z"]
    w = d["slot_width_pattern"] / 2
    _dimension(ax, (u90 - w, z_neck), (u90 + w, z_neck), "", size=7.5)
    ax.text(u90 + w + 0.5, z_neck + 0.1, f"neck slot {d['slot_width_pattern']:.2f}\n"
            f"({d['slot_width_bore']:.2f} at the bore)\nfor a {d['neck_width']:.2f} neck",
            fontsize=7.5, va="center", ha="left")
    mouth = d["slot_mouth_pattern"] / 2
    _dimension(ax, (u90 - mouth, top + 0.45), (u90 + mouth, top + 0.45),
               f"slot mouth {d['slot_mouth_pattern']:.2f} ({d['slot_mouth_bore']:.2f} at the "
               "bore)", size=7.5)
    # the web above an x-axis socket (pivot at 180 deg, slot opening downward)
    u180 = pivot_positions(geom)[180]
    z_top = float(geom.top_edge(np.array(math.pi)))
    _dimension(ax, (u180 + 2.6, rs), (u180 + 2.6, z_top), f"web {d['web']:.2f}",
               vertical=True, size=7.5)
    ax.set_xlim(-4.5, c + 4.5)
    ax.set_ylim(-zf - 2.4, zf + 1.8)
    ax.set_aspect("equal")
    ax.set_xlabel("u = R\N{LATIN SUBSCRIPT SMALL LETTER O}\N{GREEK SMALL LETTER THETA} along "
                  "the outer surface from the seam (mm), as in joint.dxf", fontsize=9)
    ax.set_ylabel("z (mm)", fontsize=9)
    ax.tick_params(labelsize=8)
    ax.set_title(title or "joint.dxf: the unrolled joint module", fontsize=11)
    return fig


def plot_joint_pattern(path: str | Path, geom: JointGeometry, title: str = "") -> Path:
    """Write ``joint_figure`` (atomically)."""
    return save(joint_figure(geom, title), path)


def _dimension(ax: Axes, a: tuple[float, float], b: tuple[float, float], text: str, *,
               vertical: bool = False, side: int = 1, text_below: bool = False,
               size: float = 8.5) -> None:
    """A dimension line with arrows at both ends and its value next to it."""
    ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="<|-|>", lw=0.8, color="0.15",
                                                    shrinkA=0, shrinkB=0, mutation_scale=8))
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    if vertical:
        ax.text(mid[0] + 0.25 * side, mid[1], text, ha="left" if side > 0 else "right",
                va="center", fontsize=size)
    else:
        ax.text(mid[0], mid[1] + (-0.15 if text_below else 0.12), text, ha="center",
                va="top" if text_below else "bottom", fontsize=size)
