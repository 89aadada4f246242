"""`ujtool dataset`'s core: holds, clock alignment and settled medians (in memory).

The run comes from the bench simulator (``ujtool.truth.bench``): servos that lag their
goals, a chain that rings after each move, instruments on their own clocks. The holds'
medians are checked against the truth simulator's quasi-static shapes at the holds'
commands (``ujtool.simulate``, which solves each command on its own), the offsets against
the clocks the bench was given.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import ujtool
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli._app import user_message
from ujtool.errors import InputError
from ujtool.instruments import ShapeLog, TipLog
from ujtool.instruments.build import (
    MIN_HOLD_CYCLES,
    AlignmentWarning,
    build_dataset,
    find_holds,
)
from ujtool.io.dataset import read_actuation
from ujtool.truth.bench import RunSettings, simulate_run
from ujtool.truth.simulator import Truth, simulate

ROOT = Path(__file__).resolve().parents[2]
ROBOT = ROOT / "designs" / "ujtdcr-170.yaml"
SAMPLE_S = 0.01  # one FBGS sample at 100 Hz


@pytest.fixture(scope="module")
def robot() -> ujtool.Robot:
    return ujtool.load(ROBOT)


@pytest.fixture(scope="module")
def bench(robot, tmp_path_factory):
    """A noise-free simulated bench run (mixed preset, 1 s holds) and its log on disk."""
    truth = Truth(noise_mm=0.0, noise_growth=0.0, mocap_noise_mm=0.0)
    poses = trajectory_preset("mixed", list(robot.tendon_names), 4.0, 4)
    run = simulate_run(robot, poses, truth, RunSettings(hold_s=1.0))
    folder = tmp_path_factory.mktemp("bench") / "run"
    folder.mkdir()
    run.log.to_csv(folder / "actuation.csv", index=False, float_format="%.6f")
    (folder / "meta.yaml").write_text(yaml.safe_dump(
        {"robot": str(ROBOT), "start_utc": "2026-12-16T10:00:00.000000Z"}))
    return run, folder


def shape_log(run, absolute: bool = True) -> ShapeLog:
    ok = ~run.fbgs_errors
    t = run.fbgs_time_utc[ok]
    return ShapeLog(Path("shapes.txt"), t if absolute else t - t[0] + 0.37,
                    np.arange(run.fbgs_points_mm.shape[1], dtype=float),
                    run.fbgs_points_mm[ok], np.arange(ok.sum()), 100.0, absolute)


def tip_log(run) -> TipLog:
    return TipLog(Path("take.csv"), run.mocap_start_utc + run.mocap_time_s,
                  run.mocap_points_mm, "tip", 120.0, True)


def test_holds_are_the_runs_of_one_command(robot) -> None:
    """A ramp never repeats its command; a hold is MIN_HOLD_CYCLES or more of one."""
    d = np.array([[0, 0, 0]] * 5 + [[0.1 * k, 0, 0] for k in range(1, 6)] + [[0.5, 0, 0]] * 4
                 + [[0.6, 0, 0]] * (MIN_HOLD_CYCLES - 1) + [[0.7, 0.1, 0]] * 3, dtype=float)
    act = ujtool.io.dataset.Actuation(np.arange(len(d)), np.arange(len(d)) * 0.02, d,
                                ("p0", "h1", "h2"), pd.DataFrame(index=range(len(d))))
    holds = find_holds(act)
    assert [(h.first, h.last) for h in holds] == [(0, 4), (9, 13), (16, 18)]
    np.testing.assert_allclose(holds[1].command, [0.5, 0, 0])
    assert holds[1].start_s == pytest.approx(0.18)
    flat = ujtool.io.dataset.Actuation(np.arange(3), np.arange(3) * 0.02,
                                 np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]),
                                 ("p0", "h1", "h2"), pd.DataFrame(index=range(3)))
    with pytest.raises(InputError, match="no held pose"):
        find_holds(flat)


@pytest.mark.slow
def test_clock_offsets_are_found_within_one_fbgs_sample(robot, bench) -> None:
    run, folder = bench
    built = build_dataset(robot, folder, fbgs=shape_log(run), mocap=tip_log(run))
    fbgs, mocap = built.alignments
    assert fbgs.offset_s == pytest.approx(run.settings.clock_offset_s, abs=SAMPLE_S)
    assert mocap.offset_s == pytest.approx(run.settings.mocap_clock_offset_s, abs=SAMPLE_S)
    for a in built.alignments:
        assert not a.given and not a.ambiguous and a.absolute
        assert a.sharpness_s is not None and a.sharpness_s < 0.2
        assert a.runner_up_unexplained > 5 * a.unexplained
    assert "ahead of the host's (estimated, sharp to" in fbgs.describe()
    assert "behind the host's" in mocap.describe()


def test_a_recording_without_wall_clock_is_found_in_the_whole_overlap(robot, bench) -> None:
    """Relative times (a Vicon take): the offset is where the run starts in the recording."""
    run, folder = bench
    log = shape_log(run, absolute=False)
    built = build_dataset(robot, folder, fbgs=log)
    (a,) = built.alignments
    host_first = run.fbgs_time_utc[~run.fbgs_errors][0] - run.settings.clock_offset_s
    expected = 0.37 - (host_first - run.settings.start_utc)
    assert a.offset_s == pytest.approx(expected, abs=SAMPLE_S) and not a.absolute
    assert "the run started" in a.describe()


def test_the_medians_are_the_quasi_static_shapes_of_the_held_commands(robot, bench) -> None:
    """Each sample's shape equals the truth simulator's equilibrium at the hold's command
    (solved there on its own, no dynamics), and each command is the hold's."""
    run, folder = bench
    built = build_dataset(robot, folder, fbgs=shape_log(run))
    assert len(built.actuation) == len(run.hold_commands) and not built.dropped
    np.testing.assert_allclose(built.actuation[list(robot.tendon_names)].to_numpy(),
                               run.hold_commands, atol=1e-6)
    truth = replace(run.truth, fbg_spacing_mm=1.0)
    static = simulate(robot, run.hold_commands, truth).fbg
    ours = built.fbg
    for sample, k in zip(built.actuation["sample"], range(len(static["sample"].unique())),
                         strict=False):
        a = ours[ours["sample"] == sample][["x", "y", "z"]].to_numpy()
        b = static[static["sample"] == k][["x", "y", "z"]].to_numpy()
        n = min(len(a), len(b))
        assert np.abs(a[:n] - b[:n]).max() < 0.02, sample
    # servo positions: the medians sit on the command (the servo had caught up)
    for name in robot.tendon_names:
        np.testing.assert_allclose(built.actuation[f"{name}.position"],
                                   built.actuation[name], atol=0.01)


def test_a_given_offset_is_used_and_reported(robot, bench) -> None:
    run, folder = bench
    built = build_dataset(robot, folder, fbgs=shape_log(run), clock_offset=3.2)
    (a,) = built.alignments
    assert a.given and a.offset_s == 3.2 and a.describe().endswith("(given)")


def test_settling_holds_are_reported_and_short_ones_dropped(robot, bench) -> None:
    """--settle 0 takes in the ring-down after each move: those holds moved; a settle
    longer than the holds leaves no measurement: every hold dropped, one line."""
    run, folder = bench
    with pytest.warns(AlignmentWarning, match=r"holds still moved after settle 0 s"):
        built = build_dataset(robot, folder, fbgs=shape_log(run), settle=0.0)
    assert len(built.unsettled) > len(built.holds) // 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AlignmentWarning)
        with pytest.raises(InputError, match="no hold has 5 settled measurements"):
            build_dataset(robot, folder, fbgs=shape_log(run), settle=1.5)


def test_files_that_do_not_overlap_in_time_are_one_line(robot, bench) -> None:
    run, folder = bench
    log = shape_log(run)
    hour_off = replace(log, time=log.time + 3600.0)  # the FBGS computer on another zone
    with pytest.raises(InputError) as exc:
        build_dataset(robot, folder, fbgs=hour_off)
    message = str(exc.value)
    assert "does not overlap the run in time" in message and "\n" not in message
    assert "utc_offset_h" in message and "clock_offset" in message  # the library's names
    shown = user_message(exc.value)                                   # the CLI's flags
    assert "--fbgs-utc-offset" in shown and "--clock-offset" in shown


def test_the_log_needs_its_tendons(robot, bench, tmp_path) -> None:
    run, folder = bench
    broken = tmp_path / "run"
    broken.mkdir()
    read_actuation(folder / "actuation.csv", robot.tendon_names)  # the good one reads
    run.log.drop(columns=["h2"]).to_csv(broken / "actuation.csv", index=False)
    with pytest.raises(InputError, match="missing column 'h2'"):
        build_dataset(robot, broken, fbgs=shape_log(run))
    with pytest.raises(InputError, match="not an actuate log"):
        build_dataset(robot, tmp_path / "nowhere", fbgs=shape_log(run))


def test_a_run_that_repeats_itself_is_called_ambiguous(robot, tmp_path) -> None:
    """Six identical pull-and-hold cycles of one tendon: shifting the clock by one cycle
    explains the motion as well, and the estimate must say so rather than guess."""
    rate, hold = 50.0, 1.0
    cycle = [0.0] * int(hold * rate) + list(np.linspace(0, 2, 10)) + [2.0] * int(hold * rate) \
        + list(np.linspace(2, 0, 10))
    p0 = np.array(cycle * 6)
    t = np.arange(len(p0)) / rate
    folder = tmp_path / "run"
    folder.mkdir()
    pd.DataFrame({"sample": np.arange(len(t)), "time": t, "wallclock": 1.8e9 + t,
                  "p0": p0, "h1": 0.0, "h2": 0.0}).to_csv(folder / "actuation.csv",
                                                         index=False)
    ft = np.arange(-1.0, t[-1] + 1.0, 0.01)
    tip = np.column_stack([10 * np.interp(ft, t, p0), np.zeros_like(ft), 160 - np.interp(
        ft, t, p0) ** 2]) + np.random.default_rng(0).normal(0, 0.02, (len(ft), 3))
    log = TipLog(Path("take.csv"), 1.8e9 + 0.7 + ft, tip, "tip", 100.0, True)
    with pytest.warns(AlignmentWarning, match="the clock offset is ambiguous"):
        built = build_dataset(robot, folder, mocap=log)
    assert built.alignments[0].ambiguous
