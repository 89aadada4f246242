"""ujtool.work: the projections that refuse work before it starts, and the time left."""

from __future__ import annotations

import math

import pytest

from ujtool.errors import ArgumentError, render_arguments
from ujtool.work import check_minutes, duration, project, refuse_beyond, time_left


@pytest.mark.parametrize("seconds,text", [
    (0.4, "0 s"), (40, "40 s"), (89.4, "89 s"), (90, "2 min"), (720, "12 min"),
    (5399, "90 min"), (5400, "1.5 h"), (12600, "3.5 h"), (math.inf, "an unbounded time"),
])
def test_a_duration_is_said_as_a_person_says_it(seconds, text):
    assert duration(seconds) == text


def test_a_projection_is_proportional_to_the_work():
    assert project(5, 0.5, 50) == pytest.approx(5.0)
    assert project(0, 1.0, 10) == pytest.approx(10.0)   # nothing done yet: as if one


def test_work_beyond_the_limit_is_refused_with_the_option_that_allows_it():
    refuse_beyond(59.9, 1.0, "x")   # within: nothing happens
    with pytest.raises(ArgumentError) as info:
        refuse_beyond(600.0, 2.0, "sampling 9 shapes")
    text = render_arguments(str(info.value))  # as the library shows it (the CLI: --max-minutes)
    assert "sampling 9 shapes would take about 10 min" in text
    assert "more than the 2 min allowed" in text
    assert text.endswith("allow it with max_minutes 12")   # 10 min with a fifth to spare
    with pytest.raises(ArgumentError, match="could take up to about 10 min"):
        refuse_beyond(600.0, 2.0, "fitting", bound=True)


@pytest.mark.parametrize("bad", [0, -1, 7 * 24 * 60 + 1, math.nan, math.inf, True, "5"])
def test_minutes_out_of_range_are_refused(bad):
    with pytest.raises(ArgumentError, match="max_minutes: expected minutes"):
        check_minutes(bad)


def test_the_time_left_follows_the_pace_so_far():
    assert time_left(10, 40, 5.0) == "about 15 s left"
    assert time_left(39, 40, 5.0) == "less than a second left"
    assert time_left(0, 40, 5.0) == ""        # no pace yet
    assert time_left(40, 40, 5.0) == ""       # done
    assert time_left(10, 40, 0.2) == ""       # too soon to say


def test_the_fits_run_on_one_blas_thread(monkeypatch):
    """Every BLAS library numpy and scipy load runs one thread while a fit's residuals are
    computed, and has its own count back afterwards (``one_blas_thread``)."""
    from threadpoolctl import threadpool_info

    import ujtool
    from ujtool.fit.calibrate import Calibrator
    from ujtool.fit.problem import CalibrationProblem
    from ujtool.io.dataset import read_dataset

    def blas_threads() -> list[int]:
        return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]

    before = blas_threads()
    seen: list[list[int]] = []
    residuals = CalibrationProblem.residuals

    def spy(self, *args, **kwargs):
        seen.append(blas_threads())
        return residuals(self, *args, **kwargs)

    monkeypatch.setattr(CalibrationProblem, "residuals", spy)
    robot = ujtool.load("designs/ujtdcr-170.yaml")
    data = read_dataset("calibration/example", robot.tendon_names)
    Calibrator(max_nfev=2).fit(robot, data, start=None)
    assert len(before) >= 2  # numpy's and scipy's own
    assert seen and all(threads == [1] * len(before) for threads in seen)
    assert blas_threads() == before
