"""The Python API: every public name of ujtool, re-exported from where it lives. The CLI
is a thin layer over the same functions.

>>> import ujtool
>>> robot = ujtool.load("designs/ujtdcr-170.yaml")
>>> shape = ujtool.estimate(robot, {"h1": 3.0, "h2": 3.0})
>>> shape.tip_mm, shape.tensions
"""

from __future__ import annotations

from .errors import DescriptionError, InfeasibleError, InputError, UjtoolError
from .io.description import Robot, load, load_description, parse_description
from .io.description_text import dump_description
from .model.commands import motion_direction
from .shapes.forward import Estimator, Shape, estimate
from .shapes.inverse import InverseSolver, TipSolution, inverse
from .shapes.workspace import Workspace, workspace
from .study import SweepResult, SweepSpec, sweep

__all__ = [
    "DescriptionError", "Estimator", "InfeasibleError", "InputError", "InverseSolver",
    "Robot", "Shape", "SweepResult", "SweepSpec", "TipSolution", "UjtoolError", "Workspace",
    "dump_description", "estimate", "inverse", "load", "load_description",
    "motion_direction", "parse_description", "sweep", "workspace",
]
