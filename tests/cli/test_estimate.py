"""`ujtool estimate` as a user runs it: tables, SPEC JSON, plots, files, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import ujtool
from ujtool.cli import app

ROBOT = "designs/ujtdcr-170.yaml"
runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def test_table_shows_angles_tip_and_slack_tendons():
    result = run("estimate", ROBOT, "--tendon", "h1=3", "--tendon", "h2=3")
    assert result.exit_code == 0, result.output
    assert "joint angles (deg)" in result.stdout and "tip (mm)" in result.stdout
    p0_row = next(line for line in result.stdout.splitlines() if " p0 " in line)
    assert "slack" in p0_row and "0.000" in p0_row


def test_json_is_the_spec_object_and_matches_the_api():
    result = run("estimate", ROBOT, "-t", "h1=4", "--release", "h1", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    (sample,) = data["samples"]
    assert set(sample) >= {"sample", "joint_angles_deg", "tip_mm", "tensions"}
    assert len(sample["joint_angles_deg"]) == 20 and len(sample["tip_mm"]) == 3
    assert sample["tensions"] == {"p0": 0.0, "h1": 1.0, "h2": 0.0}
    api = ujtool.estimate(ujtool.load(ROBOT), {"h1": 4.0}, releasing=["h1"])
    np.testing.assert_allclose(sample["tip_mm"], api.tip_mm, atol=1e-6)


def test_paper_solver_from_the_command_line_agrees():
    fast = json.loads(run("estimate", ROBOT, "-t", "p0=3", "--json").stdout)
    paper = json.loads(run("estimate", ROBOT, "-t", "p0=3", "--json", "--solver",
                           "paper").stdout)
    gap = np.subtract(fast["samples"][0]["tip_mm"], paper["samples"][0]["tip_mm"])
    assert np.linalg.norm(gap) < 0.01


def test_plot_writes_a_png(tmp_path):
    out = tmp_path / "shape.png"
    result = run("estimate", ROBOT, "-t", "h1=3", "--plot", out)
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


def _actuation(path: Path, n: int = 60) -> pd.DataFrame:
    t = np.linspace(0, 1, n)
    ramp = np.concatenate([np.linspace(0, 4, n // 2), np.linspace(4, 0, n - n // 2)])
    frame = pd.DataFrame({"sample": np.arange(n), "time": t, "p0": 0.0, "h1": ramp,
                          "h2": ramp / 2})
    frame.to_csv(path, index=False)
    return frame


def test_input_file_gives_backbones_per_sample_with_friction_direction(tmp_path):
    src, out = tmp_path / "actuation.csv", tmp_path / "shapes.csv"
    frame = _actuation(src)
    result = run("estimate", ROBOT, "--input", src, "--out", out)
    assert result.exit_code == 0, result.output
    shapes = pd.read_csv(out)
    assert list(shapes.columns) == ["sample", "point", "s", "x", "y", "z"]
    assert shapes["sample"].nunique() == len(frame)
    assert (shapes.groupby("sample").size() == 11).all()
    # Same displacements going up and coming down: with friction the shapes differ, and
    # the file's release phase is estimated with gamma = -1.
    robot = ujtool.load(ROBOT).with_updates({"model.friction": 0.2})
    est = ujtool.Estimator(robot)
    shapes_mu = list(est.estimate_sequence(frame[["p0", "h1", "h2"]].to_numpy()))
    up, down = shapes_mu[10], shapes_mu[len(frame) - 11]
    np.testing.assert_allclose(frame.loc[10, "h1"], frame.loc[len(frame) - 11, "h1"])
    assert np.linalg.norm(up.tip_mm - down.tip_mm) > 0.5
    tip = shapes[(shapes["sample"] == 10) & (shapes["point"] == 10)][["x", "y", "z"]]
    frictionless = ujtool.estimate(ujtool.load(ROBOT), dict(frame.loc[10, ["p0", "h1", "h2"]]))
    np.testing.assert_allclose(tip.to_numpy()[0], frictionless.tip_mm, atol=1e-5)


@pytest.mark.parametrize("args,words", [
    (["-t", "q9=3"], "--tendon q9: unknown tendon; tendons: p0, h1, h2"),
    (["-t", "h1"], "--tendon: expected NAME=MM"),
    (["-t", "h1=abc"], "--tendon h1: expected a displacement in mm"),
    (["-t", "h1=3", "--release", "zz"], "--release zz: unknown tendon"),
    (["-t", "h1=3", "--solver", "magic"], "--solver must be 'fast' or 'paper'"),
    ([], "give at least one --tendon"),
    (["-t", "p0=60"], "cannot all be reached within the joint limits"),
])
def test_bad_input_is_one_line_exit_2(args, words):
    result = run("estimate", ROBOT, *args)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert "Traceback" not in result.output


def test_unreachable_pull_still_prints_the_closest_shape_flagged():
    result = run("estimate", ROBOT, "-t", "p0=60")
    assert result.exit_code == 2
    assert "INFEASIBLE" in result.stdout and "at stop" in result.stdout


def test_bad_description_file_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "robot.yaml"
    bad.write_text(Path(ROBOT).read_text().replace("half_gap: 1.5", "half_gap: -1"))
    result = run("estimate", bad, "-t", "h1=1")
    assert result.exit_code == 2
    assert f"{bad}: joint.half_gap:" in result.stderr


@pytest.mark.parametrize("edit,words", [
    (lambda f: f.drop(columns=["h2"]), "missing column 'h2'"),
    (lambda f: f.assign(extra=1.0), "unknown column 'extra'"),
    (lambda f: f.assign(sample=0), "appears twice"),
    (lambda f: f.assign(h1=f["h1"].astype(object).where(f.index != 3, "x")),
     "column 'h1' line 5: expected a number"),
])
def test_bad_actuation_file_names_the_column(tmp_path, edit, words):
    src = tmp_path / "actuation.csv"
    edit(_actuation(src)).to_csv(src, index=False)
    result = run("estimate", ROBOT, "--input", src, "--out", tmp_path / "o.csv")
    assert result.exit_code == 2, result.output
    assert words in result.stderr and str(src) in result.stderr
    assert not (tmp_path / "o.csv").exists()


def test_rows_with_missing_values_are_named_and_skipped(tmp_path):
    src, out = tmp_path / "actuation.csv", tmp_path / "o.csv"
    frame = _actuation(src)
    frame.loc[7, "h1"] = np.nan
    frame.to_csv(src, index=False)
    result = run("estimate", ROBOT, "--input", src, "--out", out)
    assert result.exit_code == 0, result.output
    assert "excluded rows with missing values: samples 7" in result.stderr
    assert 7 not in set(pd.read_csv(out)["sample"])


def test_a_paper_solve_that_does_not_converge_is_flagged_and_fails():
    """SLSQP stops short on this pull (its residual stays at 0.17): the table says so, the
    JSON says converged false, and the exit code is not 0."""
    args = ["-t", "p0=9.955", "-t", "h1=11.718", "-t", "h2=11.358", "--solver", "paper"]
    table = run("estimate", ROBOT, *args)
    assert table.exit_code == 2 and "NOT CONVERGED" in table.stdout
    assert "paper solver did not converge" in table.stderr
    js = run("estimate", ROBOT, *args, "--json")
    assert js.exit_code == 2
    assert json.loads(js.stdout)["samples"][0]["converged"] is False
    fast = run("estimate", ROBOT, *args[:-2])
    assert fast.exit_code == 0, fast.output


@pytest.mark.parametrize("pull,feasible", [(26.6, True), (26.68, True), (26.7, False)])
def test_both_solvers_agree_on_what_is_feasible(pull, feasible):
    """Near the stops (p0 reaches at most 26.684 mm): a reachable pull is not called
    infeasible because the cold Newton start failed, and the message names the tendon."""
    for solver in ("fast", "paper"):
        result = run("estimate", ROBOT, "-t", f"p0={pull}", "--solver", solver, "--json")
        assert json.loads(result.stdout)["samples"][0]["feasible"] is feasible, solver
        assert result.exit_code == (0 if feasible else 2), result.stderr
        if not feasible:
            assert "where p0 reaches 26.68 mm" in result.stderr
