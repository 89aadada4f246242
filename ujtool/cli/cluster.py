"""The Dask cluster a command runs its tasks on (`sweep`, `design for-tube`): an existing
scheduler, a local cluster of worker processes, or none; closed, and its processes ended, on
every way out."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from typing import Any

from ..errors import InputError
from ._app import err, print_error
from .signals import exit_code, signal_name

#: The most local worker processes a command starts.
MAX_WORKERS = 512


def check_workers(scheduler: str | None, workers: int | None) -> None:
    """``--workers`` and ``--scheduler``, checked before any work."""
    if workers is not None and not 0 <= workers <= MAX_WORKERS:
        raise InputError(f"--workers: expected 0..{MAX_WORKERS} processes, got {workers}")
    if scheduler is not None and workers is not None:
        raise InputError("--workers: not with --scheduler (the cluster has its workers)")


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, str]]:
    """(client, where it runs): a client of ``scheduler``, of a local cluster of
    ``workers`` processes (default: the cores), or None (``workers`` 0: this process).

    A stop signal part way (even while the local cluster starts) closes the cluster and
    ends its processes here, then the command with the signal's code and one line:
    distributed's own exit handlers would trip on a half-started cluster, and the start's
    abandoned tasks would be logged as "never retrieved" tracebacks."""
    from ..study.run import end_children

    local = scheduler is None and workers != 0
    client = None
    try:
        client, where = _client(scheduler, workers)
        yield client, where
    except KeyboardInterrupt as exc:
        if not local:
            raise
        for name in ("asyncio", "distributed", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        _close(client, True, quietly=True)
        end_children()
        print_error(f"interrupted ({signal_name(exc)}); files not finished were removed, "
                    "finished ones kept")
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(exit_code(exc))
    finally:
        if client is not None:
            _close(client, local)
        if local:
            end_children()


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, str]:
    if scheduler is not None:
        from dask.distributed import Client

        try:
            client = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc}); start one "
                             "with 'dask scheduler' and workers with 'dask worker "
                             f"{scheduler}'") from None
        return client, f"scheduler {scheduler}"
    count = (os.cpu_count() or 1) if workers is None else workers
    if count == 0:
        return None, "this process"
    from ..study import local_client

    err.print(f"starting a local Dask cluster of {count} worker processes")
    return local_client(count), f"local cluster, {count} workers"


def _close(client: Any, local: bool, quietly: bool = False) -> None:
    """Close the client (and the local cluster it runs); ``quietly``: whatever state it is
    left in (a stop signal part way through)."""
    if client is None:
        return
    try:
        cluster = client.cluster if local else None
        client.close()
        if cluster is not None:
            cluster.close()
    except Exception:  # noqa: BLE001 - stopping: its processes are ended next either way
        if not quietly:
            raise
