"""How long work will take, told before and while it runs: a projection from what a first
part of it took (``project``), refused up front when it is beyond what is allowed
(``refuse_beyond``), and the time left of work under way (``time_left``); and the work run
on one BLAS thread (``one_blas_thread``), where that is the faster way."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

from .errors import ArgumentError, argument


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """The block runs with one BLAS thread (threadpoolctl), as it was before afterwards;
    ``@one_blas_thread()`` runs a function so (a context manager's own decorator form).

    The model's linear algebra is small: a Newton matrix of tens of unknowns, a fit's
    Jacobian of a few thousand rows by tens of columns. At those sizes OpenBLAS's threads
    only cost, and on a machine busy with other work they wait for each other: on two
    cores running something else, the SVD that each step of scipy's least squares takes of
    a 2000 x 15 Jacobian took 83 ms with two threads against 0.6 ms with one, and a whole
    diagnosis half as long with one. A dask worker is started with one thread already
    (distributed's default)."""
    import numpy  # noqa: F401  (numpy and scipy each bring an OpenBLAS of their own: both are
    import scipy.linalg  # noqa: F401  loaded first, so that both are limited)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


def duration(seconds: float) -> str:
    """``seconds`` as a person says it: 40 s, 12 min, 3.5 h."""
    if not math.isfinite(seconds):
        return "an unbounded time"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def project(done: int, took_s: float, total: int) -> float:
    """The time ``total`` units take when ``done`` of them took ``took_s``."""
    return took_s / max(done, 1) * total


def refuse_beyond(estimate_s: float, max_minutes: float, what: str,
                  bound: bool = False) -> None:
    """An ``ArgumentError`` (``max_minutes``) when ``what`` would take longer than allowed:
    the estimate, the sizes (in ``what``) and the option that allows it. ``bound``: the
    estimate is the most it could take (a fit's evaluations at the most)."""
    if estimate_s > 60.0 * max_minutes:
        need = math.ceil(estimate_s / 60.0 * 1.2)
        takes = "could take up to" if bound else "would take"
        raise ArgumentError("max_minutes", f"{what} {takes} about {duration(estimate_s)} "
                            f"on this machine, more than the {max_minutes:g} min allowed; "
                            f"make it smaller, or allow it with {argument('max_minutes')} "
                            f"{need}")


#: The longest ``max_minutes`` (a week): a fit's default, which refuses nothing a user would
#: wait for. A fit's bound assumes every evaluation as costly as the first at the starting
#: parameters and all of them used; on a real robot that overstated a 37 s calibration as
#: 81 min, so a fit is refused only beyond a limit the user sets.
NO_LIMIT_MINUTES = 7 * 24 * 60


def check_minutes(max_minutes: float) -> float:
    if not (isinstance(max_minutes, int | float) and not isinstance(max_minutes, bool)
            and 0 < max_minutes <= NO_LIMIT_MINUTES):
        raise ArgumentError("max_minutes", f"expected minutes, 0 < m <= {NO_LIMIT_MINUTES}, got "
                            f"{max_minutes!r}")
    return float(max_minutes)


def time_left(done: float, total: float, elapsed_s: float) -> str:
    """The time left of work ``done`` of ``total`` after ``elapsed_s``, as text."""
    if done <= 0 or total <= done or elapsed_s < 0.5:
        return ""
    left = elapsed_s / done * (total - done)
    return "less than a second left" if left < 1 else f"about {duration(left)} left"
