"""Pictures of calibrate and diagnose, drawn from their results."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .base import TENDON_COLOURS, save

if TYPE_CHECKING:
    from ..fit.calibrate import CalibrationResult
    from ..fit.diagnose import DiagnoseResult, Step

def calibration_shapes_figure(result: CalibrationResult) -> Figure:
    """shapes.png of plot_calibration (not saved): a few held-out samples, the model's
    backbone (lines) and the measured points (open circles), x-z and y-z, base frame, at
    equal scale with each panel as narrow as its shapes (not widened to the robot's
    length); the legend below, one colour per sample."""
    from matplotlib.lines import Line2D

    views = [(0, 2, "x", "z"), (1, 2, "y", "z")]
    every = np.vstack([np.vstack([s.model_mm, s.measured_mm]) for s in result.shapes]
                      or [np.zeros((1, 3))])
    lo, hi = every.min(axis=0) - 3.0, every.max(axis=0) + 3.0
    width = [max(float(hi[a] - lo[a]), 20.0) for a, *_ in views]
    height = float(hi[2] - lo[2])
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.6 + 7.0 * sum(width) / height), 7.5),
                             gridspec_kw={"width_ratios": width})
    for j, shape in enumerate(result.shapes):
        colour = TENDON_COLOURS[j % len(TENDON_COLOURS)]
        model, meas = shape.model_mm, shape.measured_mm
        for ax, (a, b, _, _) in zip(axes, views, strict=True):
            ax.plot(model[:, a], model[:, b], "-", color=colour, lw=1.6)
            ax.plot(meas[::2, a], meas[::2, b], "o", mfc="none", mec=colour, ms=4, mew=0.8)
    for ax, (a, b, la, lb), w in zip(axes, views, width, strict=True):
        mid = 0.5 * (lo[a] + hi[a])
        ax.set_xlim(mid - w / 2, mid + w / 2)
        ax.set_ylim(lo[b], hi[b])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{la} (mm)")
        ax.set_ylabel(f"{lb} (mm)")
        ax.grid(alpha=0.3)
    handles = [Line2D([], [], color="0.2", lw=1.6, label="model (line)"),
               Line2D([], [], ls="none", marker="o", mfc="none", mec="0.2",
                      label="measured (circles, every other point)")]
    handles += [Line2D([], [], color=TENDON_COLOURS[j % len(TENDON_COLOURS)], lw=4,
                       label=f"sample {shape.sample}") for j, shape in enumerate(result.shapes)]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("held-out shapes, calibrated model against measurement (base frame)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def tip_error_figure(result: CalibrationResult) -> Figure:
    """tip_error.png of plot_calibration (not saved): tip error per sample before, after and
    of the frictionless baseline, the held-out blocks shaded."""
    fig, ax = plt.subplots(figsize=(10, 4))
    for name, scores, style in [("before", result.before, "0.6"),
                                ("frictionless baseline", result.baseline, "tab:orange"),
                                ("calibrated", result.after, "tab:blue")]:
        if not scores:
            continue
        xs = np.concatenate([scores["train"].samples, scores["test"].samples])
        ys = np.concatenate([scores["train"].tip_mm, scores["test"].tip_mm])
        order = np.argsort(xs)
        ax.plot(xs[order], ys[order], ".-", color=style, lw=1, ms=4, label=name)
    samples = result.samples
    for i in result.split.test_blocks:
        b = result.split.blocks[i]
        ax.axvspan(samples[b[0]] - 0.5, samples[b[-1]] + 0.5, color="tab:green", alpha=0.12)
    ax.set_xlabel("sample (shaded: held-out test blocks)")
    ax.set_ylabel("tip error (mm)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3,
              frameon=False)  # above the axes: no sample hidden
    fig.tight_layout()
    return fig


def arc_error_figure(result: CalibrationResult) -> Figure:
    """arc_error.png of plot_calibration (not saved): the mean error along the backbone on
    the held-out samples, calibrated and frictionless."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, scores, style in [("calibrated", result.after, "tab:blue"),
                                ("frictionless baseline", result.baseline, "tab:orange")]:
        if scores:
            sc = scores["test"]
            ax.plot(sc.arc_mm, sc.arc_error_mm, "o-", color=style, label=name)
    ax.set_xlabel("arc length along the backbone (mm)")
    ax.set_ylabel("mean |model - measured| (mm), test samples")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_calibration(folder: str | Path, result: CalibrationResult) -> list[Path]:
    """The calibration report's pictures: measured vs model shapes for a few test samples,
    tip error per sample (before / after / frictionless), error along the arc length (FBG
    data only)."""
    folder = Path(folder)
    out = [save(calibration_shapes_figure(result), folder / "shapes.png"),
           save(tip_error_figure(result), folder / "tip_error.png")]
    if not result.tip_only:
        out.append(save(arc_error_figure(result), folder / "arc_error.png"))
    return out


def break_at_gaps(samples: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Samples in order with their values, a NaN pair inserted wherever the next sample id
    is not the next integer, so a line drawn through them stops between held-out blocks."""
    order = np.argsort(samples, kind="stable")
    xs, ys = np.asarray(samples, dtype=float)[order], np.asarray(values, dtype=float)[order]
    gaps = np.flatnonzero(np.diff(xs) != 1) + 1
    return np.insert(xs, gaps, np.nan), np.insert(ys, gaps, np.nan)


def screening_figure(steps: Sequence[Step]) -> Figure:
    """screening.png of plot_diagnose (not saved): every candidate's screening score per
    round as horizontal bars (the names read level), log scale; a candidate not screened
    in a round gets no bar but a word (already in the model, or not tried); the legend
    outside the axes (right) so no bar is hidden."""
    names = sorted({k for s in steps for k in s.screened})
    fig, ax = plt.subplots(figsize=(10, 1.2 + 0.45 * len(names) * max(len(steps), 1) ** 0.5))
    height = 0.8 / max(len(steps), 1)
    scores = [v for s in steps for v in s.screened.values() if v > 0]
    floor = min(scores, default=1.0) / 3
    for j, step in enumerate(steps):
        ys = np.arange(len(names)) + j * height
        label = f"round {j + 1}" + (f": {step.accepted.name} added" if step.accepted else
                                    ": nothing passes")
        tried = [(y, step.screened[k]) for y, k in zip(ys, names, strict=True)
                 if step.screened.get(k, 0.0) > 0]
        bars = ax.barh([y for y, _ in tried], [v for _, v in tried], height, label=label)
        colour = bars.patches[0].get_facecolor() if bars.patches else "0.4"
        for y, k in zip(ys, names, strict=True):  # a candidate not screened: no bar, a word
            if step.screened.get(k, 0.0) <= 0:
                earlier = any(s.accepted is not None and s.accepted.name == k
                              for s in steps[:j])
                ax.text(floor * 1.15, y, "in model" if earlier else "not tried",
                        ha="left", va="center", fontsize=7, color=colour)
    ax.set_yticks(np.arange(len(names)) + height * (len(steps) - 1) / 2)
    ax.set_yticklabels(names)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlim(left=floor)
    ax.set_xlabel("screening score")
    ax.grid(alpha=0.3, axis="x")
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


def plot_diagnose(folder: str | Path, result: DiagnoseResult) -> list[Path]:
    """The diagnose report's pictures: screening scores per round, and for every accepted
    effect the residual signature it removed (error along the arc, tip error per held-out
    sample, before and after)."""
    folder = Path(folder)
    steps = result.steps
    out = [save(screening_figure(steps), folder / "screening.png")]
    for j, step in enumerate(steps):
        if step.accepted is None or step.after is None:
            continue
        out.append(save(step_figure(j, step), folder / f"step{j + 1}_{step.accepted.name}.png"))
    return out


