"""ujtool: design and calibration of universal-jointed tendon-driven continuum robots.

The public names (``ujtool.load``, ``ujtool.estimate``, ``ujtool.Estimator``, ...; the
list in ``ujtool.api``) are loaded on first use, so that ``import ujtool.cli`` starts the
command line without loading the model, pandas or Dask first.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = [
    "DescriptionError", "Estimator", "InfeasibleError", "InputError", "InverseSolver",
    "Robot", "Shape", "SweepResult", "SweepSpec", "TipSolution", "UjtoolError", "Workspace",
    "dump_description", "estimate", "inverse", "load", "load_description",
    "motion_direction", "parse_description", "sweep", "workspace",
]

if TYPE_CHECKING:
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


def __getattr__(name: str) -> Any:
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'ujtool' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
