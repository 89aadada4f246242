"""Every picture ujtool draws (matplotlib, no display needed), each from a typed result it
only draws: shapes and the workspace (``shapes``), calibration and diagnosis (``fit``),
plans and aligned runs (``runs``), sweeps (``study``); ``base`` holds what they share."""

from .base import save
from .fit import plot_calibration, plot_diagnose
from .runs import plot_alignment, plot_plan
from .shapes import plot_helix_fit, plot_shape, plot_workspace
from .study import plot_pareto

__all__ = ["plot_alignment", "plot_calibration", "plot_diagnose", "plot_helix_fit",
           "plot_pareto", "plot_plan", "plot_shape", "plot_workspace", "save"]
