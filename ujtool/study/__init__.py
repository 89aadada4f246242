"""Design-space and tolerance studies: many variants of one description, measured in
parallel on Dask (``ujtool sweep``; ``docs/sweep.md``).

>>> import ujtool
>>> frame = ujtool.sweep("studies/fab-links.yaml")              # in this process
>>> from dask.distributed import Client
>>> frame = ujtool.sweep("studies/fab-links.yaml", client=Client("tcp://host:8786"))
"""

from .measures import summarize
from .run import local_client, sweep
from .spec import MEASURES, SweepError, SweepSpec

__all__ = ["MEASURES", "SweepError", "SweepSpec", "local_client", "summarize", "sweep"]
