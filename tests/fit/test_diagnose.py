"""The discrepancy workflow on data with the effect hidden, made by the truth simulator
(never by the estimation model with the effect switched on)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from tests.support.diagnose import LIBRARY, NEGATIVE_SEEDS, SEGMENTED_LIBRARY, SEGMENTED_PAIR
from ujtool.actuate.trajectories import trajectory_preset
from ujtool.cli import app
from ujtool.model import solve_fast
from ujtool.model.kinematics import tip_position
from ujtool.truth.simulator import G, Truth, simulate, truth_with, write_dataset

ROBOT = "designs/ujtdcr-170.yaml"


@pytest.fixture(scope="module")
def confusion(confusion_runs) -> dict[str, dict]:
    """One diagnose per effect of the library plus negative controls (several seeds),
    started by conftest at the beginning of the session in two worker processes."""
    return {name: run.get() for name, run in confusion_runs.items()}


@pytest.mark.parametrize("effect", list(LIBRARY))
def test_the_hidden_effect_is_named_and_the_error_shrinks(confusion, effect):
    res = confusion[effect]
    assert res["named"] == [effect], res
    assert res["after"] <= 0.6 * res["before"], res           # shrinks by at least 40 %
    _, fitted_value, true_value = LIBRARY[effect]
    fitted = fitted_value(res["effects"][effect])
    assert abs(fitted - true_value) <= 0.3 * true_value, (fitted, true_value)


@pytest.mark.parametrize("seed", NEGATIVE_SEEDS)
def test_negative_control_names_nothing(confusion, seed):
    res = confusion[f"none{seed}"]
    assert res["named"] == [], res
    assert res["after"] == res["before"]


def test_confusion_matrix_over_the_library(confusion):
    """The whole matrix at once: rows the hidden effect, named effects off the diagonal
    are confusions, and every effect is named on its own row."""
    off_diagonal = {e: [n for n in confusion[e]["named"] if n != e] for e in LIBRARY}
    assert all(not v for v in off_diagonal.values()), off_diagonal
    missed = [e for e in LIBRARY if e not in confusion[e]["named"]]
    assert not missed, missed


@pytest.mark.parametrize("effect", list(SEGMENTED_LIBRARY))
def test_multi_segment_effect_is_named_alone_and_reaches_the_noise_floor(confusion, effect):
    """A pretensioned three-segment robot tracked at the tip: each effect a real robot has
    and the base model lacks is named alone, with its value, and the held-out error comes
    down to the measurement's noise."""
    res = confusion[f"seg:{effect}"]
    assert res["named"] == [effect], res
    # the floor: what the model reaches on the same robot with nothing hidden (the tracker's
    # noise and the joints' stiffness scatter)
    assert res["after"] <= 1.15 * confusion["seg:none"]["before"], res
    assert res["after"] <= 0.5 * res["before"], res
    for name, (fitted_value, true_value, share) in SEGMENTED_LIBRARY[effect][2].items():
        fitted = fitted_value(res["effects"][name])
        assert abs(fitted - true_value) <= share * abs(true_value), (name, fitted, true_value)


def test_pretension_and_segment_stiffness_are_named_together(confusion):
    res = confusion["seg:pair"]
    assert sorted(res["named"]) == sorted(SEGMENTED_PAIR[1]), res
    assert res["after"] <= 1.15 * confusion["seg:none"]["before"], res


def test_multi_segment_negative_control_names_nothing_and_finds_no_structure(confusion):
    res = confusion["seg:none"]
    assert res["named"] == [] and res["unexplained"] is None, res
    marker = res["effects"]["tip_marker"]  # fitted with the registration: none on the robot
    assert np.linalg.norm([marker["x"], marker["y"], marker["z"]]) < 3.0, marker


def test_an_effect_outside_the_library_is_reported_as_unexplained(confusion):
    """Friction that grows with the wrap angle: no candidate is its physics. The verdict is
    "unexplained structured residual" with where it sits, never a wrong named effect."""
    res = confusion["seg:outside"]
    assert res["named"] == [], res
    u = res["unexplained"]
    assert u is not None and u["test_tip_error_mm"] > 2 * u["noise_floor_tip_mm"], res
    assert u["where"], u   # it says where: direction of motion, tendon, segment or bend


def test_the_repeatability_floor_is_set_against_the_result(confusion):
    """Every diagnosis reports the dataset's repeatability floor and where the augmented
    description's held-out RMSE sits against it (the floor itself is checked against known
    noise and history in tests/fit/test_repeatability.py)."""
    for name in ("seg:none", "seg:outside"):
        res = confusion[name]
        assert res["repeatability"]["pairs"] > 0, res
        v = res["floor_verdict"]
        assert v["floor_rmse_mm"] == pytest.approx(res["repeatability"]["floor_rmse_mm"],
                                                   abs=1e-3)
        rmse, floor = v["test_tip_rmse_mm"], v["floor_rmse_mm"]
        expected = ("below the floor" if rmse < floor / 1.2 else
                    "at the floor" if rmse <= 1.2 * floor else "above the floor")
        assert v["verdict"] == expected, v


def test_gravity_and_payload_look_alike_from_one_orientation(confusion):
    """A tip load and the links' weight bend the robot the same way from one base
    orientation; the report says so instead of silently picking one."""
    assert "gravity" in confusion["payload"]["alike"]


def test_model_effects_change_the_estimate_like_the_truth(prototype):
    """The estimation model's gravity term agrees with the independent truth simulator."""
    ideal = Truth(stiffness_scatter=0.0, stretch_mm_per_n=2e-3, friction=0.0,
                  gravity_link_mass_g=2.0, gravity_direction=(0.0, -1.0, 0.0))
    sim = simulate(prototype, np.full((1, 3), -5.0), ideal)
    truth_tip = tip_position(sim.joint_angles[0], prototype.link_lengths)
    w = 2.0 * G / ideal.joint_stiffness_nmm_per_rad
    robot = prototype.with_updates({"model.effects": {"gravity": {"wx": 0.0, "wy": -w,
                                                                  "wz": 0.0}}})
    shape = ujtool.estimate(robot, {})
    np.testing.assert_allclose(shape.tip_mm, truth_tip, atol=1e-3)
    assert truth_tip[1] < -10.0
    # dead band on the command side: the same pull reaches the robot 0.5 mm shorter
    banded = prototype.with_updates({"model.effects": {"dead_band": {"p0": 0.5}}})
    a = ujtool.estimate(banded, {"p0": 3.0})
    b = solve_fast(prototype.to_model(), [2.5, -np.inf, -np.inf])
    np.testing.assert_allclose(a.tip_mm, b.tip, atol=1e-9)


@pytest.mark.slow
def test_cli_writes_the_augmented_description_and_the_spec_json(tmp_path):
    robot = ujtool.load(ROBOT)
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps=4)
    data = write_dataset(simulate(robot, table, truth_with({"dead_band": "0.6"},
                                                           Truth(seed=2))), tmp_path / "d", ROBOT)
    out, report = tmp_path / "aug.yaml", tmp_path / "report"
    result = CliRunner().invoke(app, ["diagnose", ROBOT, str(data), "--out", str(out),
                                      "--report", str(report), "--json"])
    assert result.exit_code == 0, result.output
    js = json.loads(result.stdout)
    assert js["named"] == ["dead_band"]
    assert js["test_tip_error_mm"]["after"] < js["test_tip_error_mm"]["before"]
    assert [s["effect"] for s in js["steps"]] == js["named"]  # one step per named effect
    assert "evidence" in js["steps"][0] and js["final_round"]["candidates"]
    # the description written is the chosen model refitted on every sample
    assert js["refit"]["samples"] == len(pd.read_csv(data / "actuation.csv"))
    # where the residuals were: per link (10), and a dead band's excess bending for small
    # pulls shrinks once it is in the model
    before, after = js["steps"][0]["evidence"]["residuals"], js["final_round"]["residuals"]
    assert len(before["per_link_mm"]) == robot.n_joints
    assert -1.0 <= before["error_vs_bend_corr"] <= 1.0
    assert after["mean_error_mm"] < 0.6 * before["mean_error_mm"]
    assert max(after["per_link_mm"]) < max(before["per_link_mm"])
    augmented = ujtool.load(out)
    assert set(augmented.model.effects) == {"dead_band"}
    assert "# The paper's 170 mm prototype" in out.read_text()
    assert yaml.safe_load(out.read_text())["tendons"] == yaml.safe_load(
        Path(ROBOT).read_text())["tendons"]
    assert (report / "report.md").is_file() and (report / "screening.png").is_file()
    assert "- per_link_mm: " in (report / "report.md").read_text()
    assert list(report.glob("step1_dead_band.png"))


def test_cli_bad_without_is_one_line(tmp_path):
    folder = tmp_path / "d"
    folder.mkdir()
    pd.DataFrame({"sample": [0], "time": [0.0], "p0": [0.0], "h1": [0.0], "h2": [0.0]}).to_csv(
        folder / "actuation.csv", index=False)
    result = CliRunner().invoke(app, ["diagnose", ROBOT, str(folder), "--out",
                                      str(tmp_path / "o.yaml"), "--without", "gravity"])
    assert result.exit_code == 2 and "--without gravity: expected one of" in result.stderr


def test_leaving_out_a_marker_the_data_does_not_have_is_refused(tmp_path):
    """--without tip_marker on FBG data would silently do nothing: one line instead, before
    any fit."""
    out = tmp_path / "aug.yaml"
    result = CliRunner().invoke(app, ["diagnose", ROBOT, "calibration/example", "--out",
                                      str(out), "--without", "tip_marker"])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "--without tip_marker" in lines[0] and "tip.csv" in lines[0]
    assert not out.exists()


def test_an_error_at_the_repeatability_floor_is_no_unexplained_residual():
    """Nothing passed and the held-out error is far above the noise floor: "unexplained
    structured residual" only while the tip RMSE also stands above the repeatability floor
    of a model without history; at that floor it is explained as far as the data allow."""
    from ujtool.fit.diagnose import AT_FLOOR, Step, _unexplained
    from ujtool.fit.problem import Scores
    from ujtool.fit.repeatability import PairStats, Repeatability

    tips = np.full(20, 3.0)  # mm, every held-out sample: RMSE 3 mm
    before = Scores(np.arange(20), tips, 3.0, tip_vec_mm=np.tile([3.0, 0, 0], (20, 1)))
    step = Step({}, (), None, (), {"by_direction": {}}, before, None)
    pairs = PairStats(40, 4.0, 4.0)

    def rep(floor: float) -> Repeatability:
        return Repeatability(0.3, pairs, pairs, pairs, floor * np.sqrt(2.0))

    assert _unexplained([step], 0.1, rep(3.0 / AT_FLOOR - 0.01)) is not None  # above it
    assert _unexplained([step], 0.1, rep(3.0 / AT_FLOOR + 0.01)) is None      # at it
    assert _unexplained([step], 0.1, None) is not None    # no pairs: the noise floor decides
    assert _unexplained([step], 2.0, None) is None        # within twice the noise floor


def _soft_l1(problem, theta, idx) -> float:
    """The robust cost a fit minimizes (scipy's soft_l1 at f_scale 1) over ``idx``."""
    masks = problem.measured_points(idx, problem.view(theta).arc_offset)
    r = problem.residuals(theta, idx, masks)[0]
    return float(np.sum(2.0 * (np.sqrt(1.0 + r * r) - 1.0)))


def test_the_chosen_model_is_refitted_on_every_sample(tmp_path):
    """The held-out blocks judge the choice; the description written is the chosen model
    fitted on every sample. Each fit is the better one on its own samples: the refit on
    all of them, the training fit on the training blocks (it could not be otherwise if
    the refit had used the wrong samples, or none)."""
    from ujtool.fit.calibrate import Calibrator, block_split, refit_all
    from ujtool.io.dataset import read_dataset

    robot = ujtool.load(ROBOT)
    table = trajectory_preset("mixed", robot.tendon_names, 4.0, steps=4)
    folder = write_dataset(simulate(robot, table, Truth(seed=3, friction=0.15)),
                           tmp_path / "d", ROBOT)
    data = read_dataset(folder, robot.tendon_names)
    split = block_split(len(data.samples), 0.3, 0)
    trained = Calibrator().fit(robot, data, split.train)
    every = np.arange(len(data.samples))
    final, said = refit_all(trained)
    problem = trained.problem_
    assert said["samples"] == len(every) and said["converged"]
    assert _soft_l1(problem, final.params_, every) < _soft_l1(problem, trained.params_, every)
    assert _soft_l1(problem, trained.params_, split.train) < _soft_l1(
        problem, final.params_, split.train)
    np.testing.assert_allclose(said["tip_rmse_mm"], final.score(every).tip_rmse_mm)
