"""Every kind of picture the commands write, read as a reader would: no text cut off or over
other text, no legend over data, data filling its panels (tests/support/readable.py).
Each figure is made from a real result of the command that draws it."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

import ujtool
from tests.support.readable import problems
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.plots.fit import (
    arc_error_figure,
    calibration_shapes_figure,
    screening_figure,
    step_figure,
    tip_error_figure,
)
from ujtool.plots.runs import alignment_figure, plan_figure
from ujtool.plots.shapes import shape_figure, workspace_figure
from ujtool.plots.study import pareto_figure

ROOT = ujtool.__file__.rsplit("/ujtool/", 1)[0]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def calibration():
    from ujtool.fit.calibrate import calibrate
    from ujtool.io.dataset import read_dataset

    robot = ujtool.load(f"{ROOT}/designs/ujtdcr-170.yaml")
    return calibrate(robot, read_dataset(f"{ROOT}/calibration/example", robot.tendon_names))


@pytest.mark.parametrize("make", [calibration_shapes_figure, tip_error_figure,
                                  arc_error_figure], ids=["shapes", "tip_error", "arc_error"])
def test_the_calibration_pictures_read(calibration, make):
    assert problems(make(calibration)) == []


def test_the_diagnose_pictures_read():
    from tests.plots.test_fit import _report

    steps = _report().steps
    assert problems(screening_figure(steps)) == []
    assert problems(step_figure(0, steps[0])) == []


def test_the_plan_reads_with_servo_limits_near_and_far(prototype):
    plan = trajectory_preset("mixed", list(prototype.tendon_names), 4.0, steps=3)
    t = np.arange(len(plan)) * 1.2
    for limit in (5.0, 20.0):  # drawn; off the scale and named
        assert problems(plan_figure(t, plan, prototype.tendon_names, title="mixed",
                                    limits_mm=[limit] * 3)) == []


def test_the_alignment_reads():
    import warnings

    from ujtool.instruments.build import build_dataset
    from ujtool.instruments.fbgs import read_fbgs
    from ujtool.instruments.mocap import read_mocap

    raw = f"{ROOT}/calibration/raw-example"
    robot = ujtool.load(f"{ROOT}/designs/ujtdcr-170.yaml")
    with warnings.catch_warnings():  # the raw example's defects, warned about elsewhere
        warnings.simplefilter("ignore")
        shapes = read_fbgs(f"{raw}/shapes.txt", utc_offset_h=1)
        take = read_mocap(f"{raw}/take.csv", utc_offset_h=-5)
        built = build_dataset(robot, f"{raw}/run", fbgs=shapes, mocap=take)
    assert problems(alignment_figure(built)) == []


def test_one_shape_and_a_path_read(prototype):
    one = ujtool.estimate(prototype, {"h1": 3.0, "p0": 1.5})
    assert problems(shape_figure([one], title="one"), skip_fill=("3-D",)) == []
    three = ujtool.load(f"{ROOT}/designs/tdcr-3seg.yaml")
    ring = np.linspace(0, 2 * np.pi, 7)[:-1]
    targets = np.column_stack([30 * np.cos(ring), 30 * np.sin(ring),
                               np.full(6, three.length_mm - 15)])
    solver = ujtool.InverseSolver(three)
    shapes = [solver.solve(t).shape for t in targets]
    assert problems(shape_figure(shapes, title="path", targets=targets,
                                 labels=[str(k) for k in range(6)]), skip_fill=("3-D",)) == []


def test_the_workspace_reads(prototype):
    ws = ujtool.workspace(prototype, samples=400)
    assert problems(workspace_figure(ws, title="ws")) == []


def test_the_pareto_plot_reads():
    rng = np.random.default_rng(0)
    turns = rng.uniform(0.9, 3.0, 21)
    frame = pd.DataFrame({"design": range(21), "error": [None] * 21,
                          "helix.turns": turns, "helix.lead_mm": 12 * turns + rng.uniform(
                              -2, 6, 21), "routing.twist": rng.choice([20, 32, 44], 21),
                          "links.count": rng.choice([16, 20, 24], 21)})
    from ujtool.study.measures import pareto_front

    front = pareto_front(frame["helix.turns"].to_numpy(), frame["helix.lead_mm"].to_numpy(),
                         maximize=(True, False))
    fig = pareto_figure(frame, "helix.turns", "helix.lead_mm", front, maximize=(True, False),
                        label_columns=["routing.twist", "links.count"])
    assert problems(fig) == []


def test_the_for_tube_search_plot_reads(tmp_path):
    from tests.study.test_climb import SPACE, standin
    from ujtool.plots.climb import climb_search_figure
    from ujtool.study.climb_output import trials_table
    from ujtool.study.climb_search import Search, chosen, front

    done = Search(SPACE, standin, tmp_path, trials=24, seed=1, request={}).run()
    frame = trials_table(done, list(SPACE.keys))
    fig = climb_search_figure(frame, chosen=chosen(done).number, base=0,
                              front=[d.number for d in front(done)], margin=0.3,
                              title="a stand-in: 24 trials")
    assert problems(fig) == []
