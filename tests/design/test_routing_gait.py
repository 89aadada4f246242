"""`design routing` feeds `actuate --gait helical-roll` its amplitude (issue 7)."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from ujtool.cli import app

runner = CliRunner()


def test_the_gait_takes_its_amplitude_from_the_routing_result(tmp_path):
    new, report = tmp_path / "loco.yaml", tmp_path / "report"
    routed = runner.invoke(app, ["design", "routing", "designs/locomotion-helix.yaml",
                                 "--helix-pitch", "80", "--tube-inner-diameter", "21",
                                 "--out", str(new), "--report", str(report)])
    assert routed.exit_code == 0, routed.output
    amplitude = json.loads((report / "routing.json").read_text())["gait_amplitude_mm"]
    run = runner.invoke(app, ["actuate", str(new), "--gait", "helical-roll", "--frequency",
                              "0.33", "--amplitude-from", str(report / "routing.json"),
                              "--cycles", "1", "--dry-run"])
    assert run.exit_code == 0, run.output
    assert f"amplitude {amplitude:g} mm" in run.stdout or f"{amplitude:.3g}" in run.stdout
    assert "no port opened" in run.stdout


def test_amplitude_from_a_file_that_is_not_a_routing_result(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text("{}")
    run = runner.invoke(app, ["actuate", "designs/locomotion-helix.yaml", "--gait",
                              "helical-roll", "--amplitude-from", str(bad), "--dry-run"])
    assert run.exit_code == 2 and "gait_amplitude_mm" in run.stderr
