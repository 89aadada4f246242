"""Running a sweep: designs batched into tasks, in-process or on a Dask cluster, each
finished task's rows written at once, so that nothing finished is lost and a rerun with the
same results file goes on where the last one stopped.

The results file is Parquet. Finished tasks are written as parts beside it
(``<out>.parts/part-<first design>.parquet``, each written to a temporary name and renamed),
and at the end gathered into ``<out>``; both carry the sweep's fingerprint in their
metadata, so that the designs of another sweep are never mixed in.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import (
    ArgumentError,
    InputError,
    OutputError,
    UjtoolError,
    argument,
    shorten,
    stop_behind,
)
from .measures import columns as measure_columns
from .measures import measure
from .results import SweepResult
from .spec import DEFAULT_MAX_DESIGNS, Design, SweepSpec

FINGERPRINT = b"ujtool.sweep.fingerprint"
MAX_BATCH = 64     # designs per task at most, by default
MAX_TASK = 100_000  # designs per task at most, when asked
TASKS_PER_WORKER = 4

Progress = Callable[[int, int], None]


def as_spec(spec: SweepSpec | str | Path | Mapping[str, Any],
            max_designs: int = DEFAULT_MAX_DESIGNS) -> SweepSpec:
    """A ``SweepSpec`` from itself, a SWEEP.yaml path or its content (a mapping; a relative
    ``base`` is then taken from the working folder), of at most ``max_designs`` designs."""
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, (str, Path)):
        return SweepSpec.from_file(spec, max_designs=max_designs)
    return SweepSpec.from_mapping(spec, folder=Path.cwd(), max_designs=max_designs)


def schema(spec: SweepSpec) -> Any:
    """The results' columns and types (pyarrow), the same for every task."""
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}
    fields = [pa.field("design", pa.int64(), nullable=False)]
    if spec.samples is not None:
        fields.append(pa.field("sample", pa.int64()))
    for col, values, axis in spec.grid_axes:
        fields.append(pa.field(col, _kind(values if col == axis.key else (1.0,), pa)))
    for axis in spec.axes:
        if axis.drawn:
            fields += [pa.field(k, pa.float64()) for k in (axis.items or (axis.key,))]
    for m in spec.measures:
        for col, kind in measure_columns(m, spec.settings[m]).items():
            fields.append(pa.field(col, kinds[kind]))
        fields.append(pa.field(f"{m}.seconds", pa.float64()))
    fields += [pa.field("error", pa.string()), pa.field("seconds", pa.float64())]
    return pa.schema(fields, metadata={FINGERPRINT: spec.fingerprint().encode()})


def _kind(values: Iterable[Any], pa: Any) -> Any:
    values = list(values)
    if all(isinstance(v, str) for v in values):
        return pa.string()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    return pa.float64()


def run_batch(spec: SweepSpec, designs: list[Design]) -> list[dict[str, Any]]:
    """The rows of ``designs``: every measure of each, or its ``error`` (one line) if the
    description or a measure fails. Runs on a worker."""
    cache: dict[Any, Any] = {}
    rows = []
    for design in designs:
        start = time.perf_counter()
        row: dict[str, Any] = {"design": design.id, **design.values}
        if spec.samples is not None:
            row["sample"] = design.sample
        try:
            robot = spec.robot(design.updates, source=f"design {design.id}")
            nominal = None
            if any(a.drawn for a in spec.axes):
                key = ("nominal", design.point)
                if key not in cache:
                    cache[key] = spec.robot(design.nominal, source=f"design {design.id} "
                                            "(nominal)")
                nominal = cache[key]
            measured: dict[str, Any] = {}
            shared: dict[Any, Any] = {}  # what this design's measures share
            for m in spec.measures:
                began = time.perf_counter()
                measured.update(measure(m, robot, spec.settings[m], nominal=nominal,
                                        cache=cache, key=design.point, design=shared))
                measured[f"{m}.seconds"] = time.perf_counter() - began
            row.update(measured)  # all measures, or none: a failed design's are empty
            row["error"] = None
        except UjtoolError as exc:
            row["error"] = shorten(" ".join(str(exc).split()), 500)
        except Exception as exc:  # noqa: BLE001 - one design's failure is its row's, not the sweep's
            stop = stop_behind(exc)  # a signal inside compiled code: the sweep's, not the design's
            if stop is not None:
                raise stop from None
            where = traceback.extract_tb(exc.__traceback__)[-1]
            row["error"] = shorten(f"{type(exc).__name__}: {exc} ({Path(where.filename).name}:"
                                   f"{where.lineno})", 500)
        row["seconds"] = time.perf_counter() - start
        rows.append(row)
    return rows


class Store:
    """The results file and its parts: which designs are done, and adding finished rows."""

    def __init__(self, out: Path, spec: SweepSpec) -> None:
        self.out = Path(out)
        self.parts = self.out.with_name(self.out.name + ".parts")
        if self.parts.exists() and not self.parts.is_dir():
            raise OutputError(f"{self.parts}: is a file; the sweep keeps its finished parts in "
                              f"a folder of that name: move the file, or use another "
                              f"{argument('out')}")
        self.schema = schema(spec)
        self.fingerprint = spec.fingerprint().encode()

    def _check(self, path: Path, table_schema: Any) -> None:
        meta = table_schema.metadata or {}
        if meta.get(FINGERPRINT) != self.fingerprint:
            raise InputError(f"{self.out}: written by another sweep (other designs, measures "
                             f"or settings: {path.name}); use another {argument('out')} or "
                             "remove it")

    def tables(self, columns: list[str] | None = None) -> list[Any]:
        """The results file and every part, checked to be this sweep's (only ``columns``,
        if given)."""
        import pyarrow.parquet as pq

        found = []
        files = [self.out] if self.out.exists() else []
        if self.parts.is_dir():
            files += sorted(p for p in self.parts.glob("part-*.parquet"))
        for path in files:
            try:
                table = pq.read_table(path, columns=columns)
            except (OSError, ValueError) as exc:
                raise InputError(f"{path}: not a readable Parquet file ({exc}); remove it to "
                                 "compute its designs again") from None
            self._check(path, table.schema)
            found.append(table)
        return found

    def done(self) -> set[int]:
        return {int(i) for t in self.tables(["design"]) for i in t.column("design").to_pylist()}

    def add(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return
        self.parts.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pylist([_clean(r) for r in rows], schema=self.schema)
        first = min(int(r["design"]) for r in rows)
        final = self.parts / f"part-{first:08d}.parquet"
        tmp = final.with_suffix(".parquet.tmp")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, final)
        except OSError as exc:  # a full disk: the parts written so far stay
            raise OutputError(f"{final}: cannot write ({exc.strerror or exc}); the "
                              f"designs finished before are kept, a rerun resumes") from None
        finally:
            tmp.unlink(missing_ok=True)

    def finish(self) -> pd.DataFrame:
        """Gather everything into the results file (atomically) and return it."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        tables = self.tables()
        table = (pa.concat_tables([t.cast(self.schema) for t in tables]) if tables
                 else self.schema.empty_table())
        frame = table.to_pandas()
        frame = frame.drop_duplicates("design").sort_values("design").reset_index(drop=True)
        table = pa.Table.from_pandas(frame, schema=self.schema, preserve_index=False)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.out.with_name(self.out.name + ".tmp")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, self.out)
        except OSError as exc:  # the parts stay: nothing finished is lost
            raise OutputError(f"{self.out}: cannot write ({exc.strerror or exc}); the "
                              f"finished designs are kept in {self.parts}, a rerun "
                              "resumes") from None
        finally:
            tmp.unlink(missing_ok=True)
        shutil.rmtree(self.parts, ignore_errors=True)
        return frame


def _clean(row: dict[str, Any]) -> dict[str, Any]:
    """numpy scalars as Python values (for pyarrow)."""
    out = {}
    for k, v in row.items():
        if isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


def batches(designs: list[Design], workers: int, size: int | None = None) -> list[list[Design]]:
    """Designs in tasks: ``size`` each, or enough tasks for ``TASKS_PER_WORKER`` per worker,
    at most ``MAX_BATCH`` designs each. Designs of one grid point stay together where they
    can (their nominal design is shared)."""
    if not designs:
        return []
    if size is None:
        size = max(1, min(MAX_BATCH, math.ceil(len(designs) / (TASKS_PER_WORKER
                                                               * max(workers, 1)))))
    return [designs[k:k + size] for k in range(0, len(designs), size)]


def sweep(spec: SweepSpec | str | Path | Mapping[str, Any], client: Any = None, *,
          out: str | Path | None = None, batch: int | None = None,
          progress: Progress | None = None,
          max_designs: int = DEFAULT_MAX_DESIGNS) -> SweepResult:
    """Run a sweep: its results, one row per design (``SweepResult.frame``; see
    ``docs/sweep.md``).

    ``client``: a ``dask.distributed.Client`` to run on; None runs in this process.
    ``out``: the results file (Parquet), written as tasks finish; designs already in it
    (from an interrupted run of the same sweep) are not computed again. ``batch``: designs
    per task (default: a few tasks per worker). ``progress(done, total)`` after each task.
    ``max_designs``: a sweep file of more designs is refused before anything runs.
    Ctrl-C cancels the tasks not finished and keeps the finished ones in ``out``.
    """
    spec = as_spec(spec, max_designs)
    if batch is not None and not 1 <= batch <= MAX_TASK:
        raise ArgumentError("batch", f"expected 1..{MAX_TASK} designs per task, got {batch}")
    designs = list(spec.designs())
    store = Store(Path(out), spec) if out is not None else None
    done = store.done() if store is not None else set()
    todo = [d for d in designs if d.id not in done]
    rows: list[dict[str, Any]] = []
    count = len(designs) - len(todo)

    def finished(new: list[dict[str, Any]]) -> None:
        nonlocal count
        if store is not None:
            store.add(new)
        else:
            rows.extend(new)
        count += len(new)
        if progress is not None:
            progress(count, len(designs))

    if progress is not None:
        progress(count, len(designs))
    workers = _workers(client)
    tasks = batches(todo, workers, batch)
    if client is None:
        try:
            for task in tasks:
                finished(run_batch(spec, task))
        except BaseException:  # Ctrl-C, a signal, a full disk: keep what is finished
            if store is not None:
                with contextlib.suppress(OutputError):
                    store.finish()
            raise
    else:
        _on_cluster(client, spec, tasks, finished, store)
    frame = store.finish() if store is not None else _frame(rows, spec)
    return SweepResult(frame, spec, len(designs) - len(todo))


def _on_cluster(client: Any, spec: SweepSpec, tasks: list[list[Design]],
                finished: Callable[[list[dict[str, Any]]], None], store: Store | None) -> None:
    from dask.distributed import as_completed

    remote = client.scatter(spec, broadcast=True) if tasks else None
    futures = [client.submit(run_batch, remote, task, pure=False) for task in tasks]
    try:
        for future in as_completed(futures):
            finished(future.result())
            future.release()
    except BaseException:  # Ctrl-C, a signal, a full disk: stop the rest, keep the finished
        client.cancel(futures)
        if store is not None:
            with contextlib.suppress(OutputError):
                store.finish()
        raise


def _workers(client: Any) -> int:
    if client is None:
        return 1
    try:
        return max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # noqa: BLE001 - a count for batching only
        return 1


def _frame(rows: list[dict[str, Any]], spec: SweepSpec) -> pd.DataFrame:
    import pyarrow as pa

    table = pa.Table.from_pylist([_clean(r) for r in rows], schema=schema(spec))
    frame = table.to_pandas()
    return frame.sort_values("design").reset_index(drop=True)


#: The scratch folders of the local clusters this process started, and the processes it
#: had before the first of them (pid and start time: a host program's own, left alone by
#: ``end_children``, which ends every later one with whatever it started, and forgets them).
_SCRATCH: list[str] = []
_BEFORE: set[tuple[int, float]] | None = None


def _descendants() -> list[Any]:
    import psutil

    return psutil.Process().children(recursive=True)


def _key(proc: Any) -> tuple[int, float] | None:
    import psutil

    try:
        return proc.pid, proc.create_time()
    except psutil.Error:
        return None


def local_client(workers: int) -> Any:
    """A ``Client`` on a local cluster of ``workers`` processes, one thread each (the model
    is numpy-bound: processes, not threads, scale it). Its workers keep their files in a
    temporary folder of its own (not dask's shared ``dask-scratch-space``), removed by
    ``end_children``.

    A stop signal while the cluster starts (Ctrl-C, SIGTERM, SIGHUP) is held until it has
    started, then the cluster is closed the way it closes after a sweep and the signal is
    raised: stopped part way, the cluster's own thread would go on starting workers (and
    its nannies restarting the ones ended) behind the command's back. A second signal is
    raised at once."""
    import logging
    import tempfile

    import dask
    from dask.distributed import Client, LocalCluster

    global _BEFORE
    if _BEFORE is None:
        _BEFORE = {k for k in map(_key, _descendants()) if k is not None}
    scratch = tempfile.mkdtemp(prefix="ujtool-dask-")
    _SCRATCH.append(scratch)
    with _stop_signals_held() as held:
        # the workers' statistical profiler samples every thread each 10 ms: for
        # numpy-bound tasks that is time taken from the model, and nobody reads it without
        # a dashboard
        with dask.config.set({"distributed.worker.profile.enabled": False,
                              "temporary-directory": scratch}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   # the scheduler's HTTP server (no dashboard without
                                   # bokeh) on a free port of this machine only: two
                                   # sweeps side by side do not contend for 8787; the
                                   # workers' logs off (a design's failure is its row's
                                   # error, and a worker losing its scheduler as a
                                   # stopped sweep closes is no news)
                                   dashboard_address="127.0.0.1:0",
                                   silence_logs=logging.CRITICAL, local_directory=scratch)
        try:
            client = Client(cluster)
        finally:
            if held:
                with contextlib.suppress(Exception):
                    cluster.close()
        if held:
            client.close()
    if held:  # raised as it would have been, by the handler it would have met
        handler = signal.getsignal(held[0])
        if callable(handler):
            handler(held[0], None)
        raise KeyboardInterrupt
    return client


@contextlib.contextmanager
def _stop_signals_held() -> Iterator[list[int]]:
    """Within: the first stop signal is noted in the list yielded, not raised; a second is
    raised at once. Signals ignored or left to the system's default, and any signal off
    the main thread (where Python cannot take them), are as they were."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield []
        return
    held: list[int] = []
    before: dict[int, Callable[[int, Any], Any]] = {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        handler = signal.getsignal(sig)
        if callable(handler):
            before[sig] = handler

    def restore() -> None:
        for num, handler in before.items():
            signal.signal(num, handler)

    def hold(signum: int, frame: Any) -> None:
        if held:
            restore()
            before[signum](signum, frame)
        held.append(signum)

    for num in before:
        signal.signal(num, hold)
    try:
        yield held
    finally:
        restore()


def end_children(timeout_s: float = 10.0, settle_s: float = 0.25) -> None:
    """End every process started since this one's first local cluster, and reap it: the
    clusters' workers, and last Python's multiprocessing resource tracker (which would
    otherwise outlive this process for a moment, re-parented to init; it goes last, as the
    workers ending may still call on it); processes started before (a host program's own)
    are left alone. Asked to stop first (SIGTERM), killed after ``timeout_s``. Then the
    local clusters' scratch folders are removed.

    Should a cluster still be starting in its own thread (a second stop signal while it
    starts), its nannies (in this process) may start a worker after the others were ended,
    or restart one that was: so the nannies are told not to restart, and the workers' ending
    goes round until no new process has appeared for ``settle_s``."""
    global _BEFORE
    if _BEFORE is not None:
        before = _BEFORE
        _no_restarts()
        quiet = False
        deadline = time.monotonic() + 3 * timeout_s
        while time.monotonic() < deadline:
            ours = [c for c in _descendants() if _key(c) not in before and not _tracker(c)]
            if not ours:
                if quiet:
                    break
                quiet = True
                time.sleep(settle_s)
                continue
            quiet = False
            _end(ours, timeout_s)
        _end([c for c in _descendants() if _key(c) not in before], timeout_s)
    _BEFORE = None  # a later cluster counts what was there before it anew
    while _SCRATCH:
        shutil.rmtree(_SCRATCH.pop(), ignore_errors=True)


def _end(procs: list[Any], timeout_s: float) -> None:
    """SIGTERM, and SIGKILL to those still alive after ``timeout_s``; each reaped."""
    import psutil

    for child in procs:
        with contextlib.suppress(psutil.Error):
            child.terminate()
    _, alive = psutil.wait_procs(procs, timeout=timeout_s)
    for child in alive:
        with contextlib.suppress(psutil.Error):
            child.kill()
    psutil.wait_procs(alive, timeout=timeout_s)


def _tracker(proc: Any) -> bool:
    """Whether ``proc`` is a multiprocessing resource tracker."""
    import psutil

    try:
        return "multiprocessing.resource_tracker" in " ".join(proc.cmdline())
    except psutil.Error:
        return False


def _no_restarts() -> None:
    """Tell this process's dask nannies not to start their worker again when it ends (what
    a cluster's own shutdown does first)."""
    import logging

    nanny = sys.modules.get("distributed.nanny")
    if nanny is None:
        return
    log = logging.getLogger("distributed.nanny")
    level = log.level
    log.setLevel(logging.WARNING)  # ("closing gracefully": this process's own doing)
    try:
        for one in list(nanny.Nanny._instances):
            with contextlib.suppress(Exception):
                one.close_gracefully(reason="ujtool: the command is ending")
    finally:
        log.setLevel(level)
