"""ujtool: design and calibration of universal-jointed tendon-driven continuum robots."""

from .api import (
    DescriptionError,
    Estimator,
    InfeasibleError,
    InputError,
    InverseSolver,
    Robot,
    Shape,
    SweepResult,
    SweepSpec,
    TipSolution,
    UjtoolError,
    Workspace,
    dump_description,
    estimate,
    inverse,
    load,
    load_description,
    motion_direction,
    parse_description,
    sweep,
    workspace,
)

__version__ = "0.1.0"
__all__ = [
    "DescriptionError", "Estimator", "InfeasibleError", "InputError", "InverseSolver",
    "Robot", "Shape", "SweepResult", "SweepSpec", "TipSolution", "UjtoolError", "Workspace",
    "dump_description", "estimate", "inverse", "load", "load_description",
    "motion_direction", "parse_description", "sweep", "workspace",
]
