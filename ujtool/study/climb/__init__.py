"""`ujtool design for-tube`: the search for the robot that climbs a tube (docs/design.md,
"A robot for a tube").

- ``space``: the variables and the user's bounds;
- ``trial``: one design made, routed, checked and simulated;
- ``search``: Optuna's TPE over the trials, on Dask, resumable;
- ``output``: the files; ``result``: the chosen design, the front and the summary.
"""

from __future__ import annotations

from .result import ClimbResult, run_search
from .search import TORQUE_MARGIN

__all__ = ["ClimbResult", "TORQUE_MARGIN", "run_search"]
