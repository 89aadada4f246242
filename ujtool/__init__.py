"""ujtool: design and calibration of universal-jointed tendon-driven continuum robots."""

from .api import Estimator, Shape, estimate, load, motion_direction
from .description import Robot, load_description, parse_description
from .description_text import dump_description
from .errors import DescriptionError, InfeasibleError, InputError, UjtoolError
from .reach import InverseSolver, TipSolution, Workspace, inverse, workspace
from .study import SweepSpec, sweep

__version__ = "0.1.0"
__all__ = [
    "DescriptionError", "Estimator", "InfeasibleError", "InputError", "InverseSolver",
    "Robot", "Shape", "SweepSpec", "TipSolution", "UjtoolError", "Workspace",
    "dump_description", "estimate", "inverse", "load", "load_description",
    "motion_direction", "parse_description", "sweep", "workspace",
]
