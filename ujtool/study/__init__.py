"""Design-space and tolerance studies: many variants of one description, measured in
parallel on Dask (``ujtool sweep``; ``docs/sweep.md``).

>>> import ujtool
>>> result = ujtool.sweep("studies/fab-links.yaml")             # in this process
>>> result.frame, result.measures()
>>> from dask.distributed import Client
>>> result = ujtool.sweep("studies/fab-links.yaml", client=Client("tcp://host:8786"))
"""

from .measures import summarize
from .results import Pareto, SweepResult
from .run import local_client, sweep
from .spec import MEASURES, SweepError, SweepSpec

__all__ = ["MEASURES", "Pareto", "SweepError", "SweepResult", "SweepSpec", "local_client",
           "summarize", "sweep"]
