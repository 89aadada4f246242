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
    backbone (lines) and the measured points (dots), x-z and y-z, base frame."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.5))
    for j, shape in enumerate(result.shapes):
        colour = TENDON_COLOURS[j % len(TENDON_COLOURS)]
        model, meas = shape.model_mm, shape.measured_mm
        for ax, (a, b, la, lb) in zip(axes, [(0, 2, "x", "z"), (1, 2, "y", "z")], strict=True):
            ax.plot(model[:, a], model[:, b], "-o", color=colour, ms=3, lw=1.8,
                    label=f"model, sample {shape.sample}")
            ax.plot(meas[:, a], meas[:, b], ".", color=colour, ms=3, alpha=0.6,
                    label=f"measured, sample {shape.sample}")
            ax.set_xlabel(f"{la} (mm)")
            ax.set_ylabel(f"{lb} (mm)")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("held-out shapes: measured (dots) vs calibrated model (lines), base frame")
    fig.tight_layout()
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
    ax.legend(fontsize=8)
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


