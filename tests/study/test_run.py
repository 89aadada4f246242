"""`ujtool sweep`: design and tolerance studies, serial and on a local Dask cluster.

The cluster's rows are compared with the same sweep run in this process; a resumed sweep
with one run straight through; a tolerance study's spread with its tolerance and its mean
tip with the nominal estimate (``ujtool.Estimator``, independent of the sweep's code); the
measures with the commands they stand for (``design parts``, ``workspace``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
import yaml
from typer.testing import CliRunner

import ujtool
from tests.support.processes import like_a_terminal
from ujtool.cli import app
from ujtool.study import SweepError, SweepSpec, summarize
from ujtool.study.measures import pareto_front
from ujtool.study.run import Store

ROOT = Path(__file__).resolve().parents[2]
FAB = ROOT / "designs" / "ujtdcr-170-fab.yaml"
runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def write(tmp_path: Path, data: dict, name: str = "sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"base": str(FAB), **data}, sort_keys=False))
    return path


SMALL = {"vary": {"links.count": [8, 10], "model.friction": [0.0, 0.1],
                  "joint.bend_limit": [25.0, 40.0]},
         "measure": ["workspace", "buildable", "tip_spread"],
         "workspace": {"samples": 60},
         "tip_spread": {"commands": [{"p0": 3.0}, {"h1": 2.0, "h2": 2.0}]}}


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    cols = [c for c in a.columns if not c.endswith("seconds")]
    pd.testing.assert_frame_equal(a[cols].reset_index(drop=True),
                                  b[cols].reset_index(drop=True), check_exact=False,
                                  rtol=1e-12, atol=1e-12)


# -- the file --------------------------------------------------------------------------------

def test_designs_are_the_grid_product_then_the_samples(tmp_path):
    spec = SweepSpec.from_file(write(tmp_path, {
        "vary": {"links.count": {"range": [8, 12, 3]}, "tendons.*.radius":
                 {"normal": [7.15, [0.01, 0.1]]}},
        "samples": 4, "measure": "tip_spread",
        "tip_spread": {"commands": [{"p0": 1.0}]}}))
    designs = list(spec.designs())
    assert spec.size == len(designs) == 3 * 2 * 4
    assert [d.values["links.count"] for d in designs[::8]] == [8, 10, 12]
    assert spec.columns == ["links.count", "tendons.*.radius.std", "tendons.p0.radius",
                            "tendons.h1.radius", "tendons.h2.radius"]
    # every tendon its own draw, centred on the mean, each design's draws its own seed
    draws = np.array([[d.values[f"tendons.{t}.radius"] for t in ("p0", "h1", "h2")]
                      for d in designs])
    assert len(np.unique(draws)) == draws.size
    assert designs[0].nominal["tendons.h1.radius"] == 7.15
    again = list(SweepSpec.from_file(tmp_path / "sweep.yaml").designs())
    assert [d.values for d in again] == [d.values for d in designs]
    # the description gets them
    robot = spec.robot(designs[5].updates)
    assert robot.links.count == designs[5].values["links.count"]
    assert [t.radius for t in robot.tendons] == pytest.approx(draws[5])


@pytest.mark.parametrize("data,words", [
    ({"vary": {"links.cout": [8]}, "measure": "buildable"}, ["vary.links.cout", "count"]),
    ({"vary": {"tendons.h9.radius": [7]}, "measure": "buildable"}, ["h9", "p0, h1, h2"]),
    ({"vary": {"manufacturing.tendon_passage": {"normal": [1, 1]}}, "samples": 3,
      "measure": "buildable"}, ["tendon_passage", "needs a number"]),
    ({"vary": {"joint.bend_limit": [20, 200]}, "measure": "buildable"},
     ["vary.joint.bend_limit", "200"]),
    ({"vary": {"links.count": [8, 9.5]}, "measure": "buildable"}, ["whole number", "9.5"]),
    ({"vary": {"joint.half_gap": {"uniform": [4.1, 4.3]}}, "measure": "buildable"},
     ["samples", "needed"]),
    ({"vary": {"joint.half_gap": {"normal": [4.2, -1]}}, "samples": 2,
      "measure": "buildable"}, ["std", ">= 0"]),
    ({"vary": {"links.count": [8]}, "measure": ["reach"]}, ["unknown measure", "workspace"]),
    ({"vary": {"links.count": [8]}, "measure": ["helix"]}, ["helix.tube", "needed"]),
    ({"vary": {"links.count": [8]}, "measure": ["tip_spread"],
      "tip_spread": {"commands": [{"q7": 1}]}}, ["tip_spread.commands[0].q7", "p0"]),
    ({"vary": {"links.count": {"range": [8, 12]}}, "measure": "buildable"},
     ["range", "[start, stop, steps]"]),
    ({"vary": {"links.count": [8]}, "measure": "buildable", "speed": 3}, ["speed", "valid"]),
    ({"vary": {"links.count": [8]}, "measure": "workspace", "workspace": {"sample": 3}},
     ["workspace.sample", "samples, seed"]),
    ({"vary": {"links.count": [8]}, "samples": 3, "measure": "buildable"},
     ["samples", "only for drawn keys"]),
    ({"vary": {"links.count": [8]}, "measure": "buildable", "workspace": {"samples": 3}},
     ["workspace", "not in 'measure'"]),
    ({"vary": {"tendons.*.radius": {"normal": [7, 0.1]}, "tendons.h1.radius":
               {"normal": [7, 0.1]}}, "samples": 2, "measure": "buildable"},
     ["vary.tendons.h1.radius", "varied by vary.tendons.*.radius already", "vary each key once"]),
])
def test_a_bad_sweep_is_one_line_before_anything_runs(tmp_path, data, words):
    path = write(tmp_path, data)
    with pytest.raises(SweepError) as info:
        SweepSpec.from_file(path)
    assert str(path) in str(info.value)
    result = run("sweep", path, "--out", tmp_path / "r.parquet", "--workers", "0")
    assert result.exit_code == 2
    line = result.output.strip()
    assert line.startswith("error:") and "\n" not in line and "Traceback" not in line
    for word in words:
        assert word in line, line
    assert not (tmp_path / "r.parquet").exists()


def test_the_base_is_read_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "designs").mkdir()
    (tmp_path / "designs" / "r.yaml").write_text(FAB.read_text())
    (tmp_path / "s.yaml").write_text("base: designs/r.yaml\nvary: {links.count: [8]}\n"
                                     "measure: buildable\n")
    assert SweepSpec.from_file(tmp_path / "s.yaml").base.links.count == 10
    (tmp_path / "s.yaml").write_text("base: nowhere.yaml\nmeasure: buildable\n")
    with pytest.raises(SweepError, match="base: no such file"):
        SweepSpec.from_file(tmp_path / "s.yaml")


# -- what it measures ---------------------------------------------------------------------------

@pytest.mark.slow
def test_measures_agree_with_the_commands_they_stand_for(tmp_path):
    """buildable: what `design parts` says (exit 0, or exit 2 with the same line);
    workspace: `ujtool.workspace` with the same samples; a design that cannot be made is
    its row's error, not the sweep's."""
    frame = ujtool.sweep(write(tmp_path, {
        "vary": {"joint.bend_limit": [25.0, 40.0], "links.length": [17.0, 3.0]},
        "measure": ["buildable", "workspace"], "workspace": {"samples": 80}})).frame
    assert len(frame) == 4
    for _, row in frame.iterrows():
        text = FAB.read_text().replace("bend_limit: 25.0",
                                       f"bend_limit: {row['joint.bend_limit']}")
        path = tmp_path / f"d{row['design']}.yaml"
        path.write_text(text.replace("length: 17.0", f"length: {row['links.length']}"))
        parts = run("design", "parts", path, "--out", tmp_path / f"parts{row['design']}")
        said = " ".join(parts.output.split())
        if not pd.isna(row["error"]):  # not even a valid description: design parts says so
            assert parts.exit_code == 2 and row["error"].split(": ", 1)[1][:40] in said
            continue
        assert (parts.exit_code == 0) == bool(row["buildable.ok"]), parts.output
        if not row["buildable.ok"]:
            assert row["buildable.first_failure"].split(": ", 1)[1][:40] in said
        ws = ujtool.workspace(ujtool.load(path), 80, seed=0)
        assert row["workspace.reach_mm"] == pytest.approx(ws.reach_mm)
        assert row["workspace.samples"] == ws.samples
    assert frame["error"].notna().sum() == 2           # the 3 mm links
    assert frame["buildable.ok"].tolist().count(True) >= 1
    assert frame["buildable.ok"].tolist().count(False) >= 1


def test_the_helix_measure_is_the_routing_helix_in_the_tube(tmp_path):
    """The rolling robot routed by `design routing` for a 75 deg helix in the 21 mm pipe:
    the sweep's helix of that design is the routed one (pitch, envelope, the pull routing
    printed, turns); with fewer links, fewer turns."""
    from ujtool.design.routing import Request, design_routing

    routed = design_routing(ujtool.load(ROOT / "designs" / "locomotion-helix.yaml"),
                            Request(75.0, 21.0))
    base = tmp_path / "routed.yaml"
    base.write_text(ujtool.dump_description(routed.robot))
    (tmp_path / "s.yaml").write_text(f"base: {base}\nvary: {{links.count: [20, 12]}}\n"
                                     "measure: [helix]\nhelix: {tube: 21}\n")
    frame = ujtool.sweep(tmp_path / "s.yaml").frame
    first = frame.iloc[0]
    assert first["helix.fits"]
    assert first["helix.pitch_deg"] == pytest.approx(routed.pitch_deg, abs=0.01)
    assert first["helix.envelope_mm"] == pytest.approx(routed.envelope_diameter_mm, abs=1e-3)
    assert first["helix.lead_mm"] == pytest.approx(routed.gait_amplitude_mm, rel=1e-4)
    assert first["helix.turns"] == pytest.approx(routed.turns, rel=1e-4)
    assert frame.iloc[1]["helix.turns"] < first["helix.turns"]


def test_pareto_front_is_the_undominated_designs():
    rng = np.random.default_rng(3)
    x, y = rng.random(200), rng.random(200)
    front = pareto_front(x, y)
    dominated = [k for k in range(200) if np.any((x > x[k]) & (y > y[k]))]
    assert set(front) == set(range(200)) - set(dominated)
    low = pareto_front(x, y, maximize=(True, False))
    assert all(not np.any((x > x[k]) & (y < y[k])) for k in low)


def test_the_results_front_is_over_the_designs_that_can_be_built():
    """``SweepResult.pareto``: a design that failed, or that design parts refuses, is no
    choice however good its measures; the summary counts and spreads the others."""
    from types import SimpleNamespace

    from ujtool.study.results import SweepResult, pareto_measures

    frame = pd.DataFrame({"design": [0, 1, 2, 3, 4], "workspace.reach_mm": [5.0, 9.0, 3.0,
                                                                           8.0, 20.0],
                          "workspace.lateral_reach_mm": [5.0, 1.0, 9.0, 4.0, 20.0],
                          "buildable.ok": [True, True, True, False, True],
                          "error": [None, None, None, None, "failed"], "seconds": 1.0})
    result = SweepResult(frame, SimpleNamespace(measures=("workspace", "buildable"),
                                                samples=None), 0)
    front = result.pareto("workspace.reach_mm", "workspace.lateral_reach_mm")
    assert list(frame["design"].iloc[front.rows]) == [2, 0, 1]   # not 3 (unbuildable), 4
    assert result.failed == 1 and result.failures() == [{"design": 4, "error": "failed"}]
    assert result.measures()["workspace.reach_mm"] == {"min": 3.0, "median": 6.5, "max": 9.0}
    assert result.measures()["buildable.ok"] == {"true": 3, "of": 4}
    names = ["workspace.reach_mm", "workspace.lateral_reach_mm"]
    assert pareto_measures(None, names) is None   # no trade-off there: no default pair
    full = [*names, "workspace.volume_mm3", "workspace.on_stop_fraction"]
    assert pareto_measures(None, full) == ("workspace.volume_mm3",
                                           "workspace.on_stop_fraction", (True, False))
    assert pareto_measures(None, [*full, "helix.turns", "helix.lead_mm"])[:2] == (
        "helix.turns", "helix.lead_mm")
    assert pareto_measures("workspace.reach_mm,-workspace.lateral_reach_mm", names)[2] == (
        True, False)
    with pytest.raises(ujtool.InputError, match="pareto.*'nope' is not a measure"):
        pareto_measures("nope,workspace.reach_mm", names)


# -- running ----------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_local_cluster_gives_the_rows_of_a_serial_run(tmp_path):
    from dask.distributed import Client, LocalCluster

    path = write(tmp_path, SMALL)
    serial = ujtool.sweep(path).frame
    assert len(serial) == 8 and serial["error"].isna().all()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        parallel = ujtool.sweep(path, client=client, out=tmp_path / "r.parquet", batch=2).frame
    _same(serial, parallel)
    on_disk = pd.read_parquet(tmp_path / "r.parquet")
    _same(serial, on_disk)
    assert not (tmp_path / "r.parquet.parts").exists()


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_without_computing_a_design_twice(tmp_path):
    path = write(tmp_path, SMALL)
    out = tmp_path / "r.parquet"
    straight = ujtool.sweep(path).frame

    def stop_after(done, total):
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ujtool.sweep(path, out=out, batch=1, progress=stop_after)
    kept = pd.read_parquet(out)
    assert len(kept) == 3 and list(kept["design"]) == [0, 1, 2]
    seen = []
    ujtool.sweep(path, out=out, batch=1, progress=lambda done, total: seen.append(done))
    assert seen == [3, 4, 5, 6, 7, 8]          # starts at 3, one design at a time
    final = pd.read_parquet(out)
    _same(straight, final)
    assert final["design"].is_unique


def test_a_signal_inside_compiled_code_stops_the_sweep_not_one_design(tmp_path, monkeypatch):
    """A Ctrl-C that lands inside compiled code comes back as a SystemError it caused, an
    Exception: it stops the sweep (the finished designs kept) instead of being taken for
    one design's failure while the sweep runs on (seen on a busy machine: exit 0, "1 of
    400 designs failed")."""
    import ujtool.study.run as run

    path = write(tmp_path, SMALL)
    out = tmp_path / "r.parquet"
    measure, calls = run.measure, []

    def compiled(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2 * len(SMALL["measure"]) + 1:  # the third design's first measure
            try:
                raise KeyboardInterrupt
            except KeyboardInterrupt as exc:
                raise SystemError("returned a result with an exception set") from exc
        return measure(*args, **kwargs)

    monkeypatch.setattr(run, "measure", compiled)
    with pytest.raises(KeyboardInterrupt):
        ujtool.sweep(path, out=out, batch=1)
    kept = pd.read_parquet(out)
    assert len(kept) == 2 and kept["error"].isna().all()


@pytest.mark.slow
def test_ctrl_c_on_the_command_keeps_the_finished_designs(tmp_path):
    """A real SIGINT to `ujtool sweep`: exit 130, the finished designs in --out, and a
    rerun would start from them. Four hundred quick designs: the signal, sent once two are
    finished, lands long before the last could be, however busy the machine."""
    count = 400
    path = write(tmp_path, {"vary": {"links.count": list(range(6, 16)),
                                     "model.friction": [0.01 * k for k in range(20)],
                                     "joint.bend_limit": [25.0, 40.0]},
                            "measure": "workspace", "workspace": {"samples": 60}})
    out = tmp_path / "r.parquet"
    proc = subprocess.Popen([sys.executable, "-c", "from ujtool.cli import main; main()",
                             "sweep", str(path), "--out",
                             str(out), "--workers", "0", "--batch", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "CI": "1"}, preexec_fn=like_a_terminal)
    parts = out.with_name(out.name + ".parts")
    deadline = time.monotonic() + 300
    while len(list(parts.glob("part-*.parquet"))) < 2:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no design finished in 300 s"
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    kept = pd.read_parquet(out)
    done = len(kept)
    assert 2 <= done < count and kept["error"].isna().all()
    assert not parts.exists() and not list(tmp_path.glob("*.tmp*"))

    # the rerun resumes: its first progress is the kept designs, of the same total (the
    # rest is stopped there; computing 400 designs again proves nothing more)
    seen: list[tuple[int, int]] = []

    def stop(finished: int, total: int) -> None:
        seen.append((finished, total))
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ujtool.sweep(path, out=out, progress=stop)
    assert seen == [(done, count)]
    assert len(pd.read_parquet(out)) == done


def test_another_sweeps_results_are_not_resumed(tmp_path):
    out = tmp_path / "r.parquet"
    ujtool.sweep(write(tmp_path, {"vary": {"links.count": [8]}, "measure": "buildable"}),
                 out=out)
    other = write(tmp_path, {"vary": {"links.count": [9]}, "measure": "buildable"}, "o.yaml")
    result = run("sweep", other, "--out", out, "--workers", "0")
    assert result.exit_code == 2 and "written by another sweep" in result.output
    assert pq.read_table(out).num_rows == 1


def test_a_failed_design_is_its_rows_error(tmp_path):
    """A radius the links cannot hold makes an invalid description: that row's error
    names it; the other rows are measured."""
    frame = ujtool.sweep(write(tmp_path, {
        "vary": {"tendons.*.radius": {"normal": [7.15, 0.4]}}, "samples": 30,
        "measure": "tip_spread", "tip_spread": {"commands": [{"p0": 1.0}]}})).frame
    failed = frame[frame["error"].notna()]
    assert len(failed) and (frame["error"].isna()).sum() > 0
    assert all("radius" in e for e in failed["error"])
    assert failed["tip_spread.c0.x_mm"].isna().all()


# -- a tolerance study --------------------------------------------------------------------------

def test_tip_spread_grows_with_the_tolerance_and_its_mean_is_the_nominal_tip(tmp_path):
    """Every tendon's radius off by a normal error at three tolerances: the 95% radius of
    the tip around the nominal tip grows with the tolerance; the mean tip is the nominal
    estimate (the estimator on the unchanged design) within the sampling error."""
    commands = [{"p0": 3.0}, {"h1": 2.0, "h2": 2.0}]
    frame = ujtool.sweep(write(tmp_path, {
        "vary": {"tendons.*.radius": {"normal": [7.15, [0.01, 0.03, 0.09]]}},
        "samples": 60, "seed": 2, "measure": "tip_spread",
        "tip_spread": {"commands": commands}})).frame
    table = summarize(frame, ["tendons.*.radius.std"], 2, 0.95)
    est = ujtool.Estimator(ujtool.load(FAB))
    for k, cmd in enumerate(commands):
        rows = table[table["command"] == k].sort_values("tendons.*.radius.std")
        assert np.all(np.diff(rows["radius_mm"]) > 0)
        # nearly linear in the tolerance: three times the std, about three times the radius
        ratio = rows["radius_mm"].to_numpy()[1:] / rows["radius_mm"].to_numpy()[:-1]
        assert np.all((ratio > 2.0) & (ratio < 4.5))
        nominal = est.estimate(cmd, warm=False).tip_mm
        ref = frame[[f"tip_spread.c{k}.nominal_{a}_mm" for a in "xyz"]].to_numpy()
        np.testing.assert_allclose(ref, np.broadcast_to(nominal, ref.shape), atol=1e-9)
        assert np.all(rows["mean_offset_mm"] <= 3.5 * rows["mean_error_mm"])


@pytest.mark.slow
def test_the_command_reports_and_plots(tmp_path):
    path = write(tmp_path, SMALL)
    result = run("sweep", path, "--out", tmp_path / "r.parquet", "--workers", "0",
                 "--plot", tmp_path / "p.png", "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["designs"] == 8 and report["computed"] == 8
    assert set(report["measures"]) >= {"workspace.reach_mm", "buildable.ok"}
    assert report["pareto"]["x"] == "workspace.volume_mm3" and report["pareto"]["designs"]
    assert "tip_spread" not in report        # a grid: no spread without drawn designs
    from PIL import Image

    with Image.open(tmp_path / "p.png") as img:
        assert img.size[0] > 400
    bad = run("sweep", path, "--out", tmp_path / "s.parquet", "--workers", "0",
              "--pareto", "workspace.reach_mm,speed")
    assert bad.exit_code == 2 and "not a measure" in bad.output


def test_store_refuses_a_part_it_cannot_read(tmp_path):
    path = write(tmp_path, {"vary": {"links.count": [8, 10]}, "measure": "buildable"})
    out = tmp_path / "r.parquet"
    parts = out.with_name(out.name + ".parts")
    parts.mkdir()
    (parts / "part-00000000.parquet").write_bytes(b"not parquet")
    with pytest.raises(ujtool.InputError, match="not a readable Parquet"):
        Store(out, SweepSpec.from_file(path)).done()


@pytest.mark.parametrize("path", sorted((ROOT / "studies").glob("*.yaml")),
                         ids=lambda p: p.name)
def test_the_bundled_studies_are_valid(path):
    spec = SweepSpec.from_file(path)
    assert spec.size > 1 and spec.measures


@pytest.mark.slow
def test_a_full_disk_stops_with_one_line_and_keeps_the_finished_designs(tmp_path, monkeypatch):
    import errno

    import pyarrow.parquet

    path = write(tmp_path, {"vary": {"links.count": [8, 9, 10, 11]}, "measure": "buildable"})
    out = tmp_path / "r.parquet"
    real, calls = pyarrow.parquet.write_table, []

    def write_table(table, where, *args, **kwargs):
        calls.append(where)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(table, where, *args, **kwargs)

    monkeypatch.setattr(pyarrow.parquet, "write_table", write_table)
    result = run("sweep", path, "--out", out, "--workers", "0", "--batch", "1")
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert line.startswith("error:") and "No space left" in line and "\n" not in line
    assert "Traceback" not in result.output
    monkeypatch.setattr(pyarrow.parquet, "write_table", real)
    kept = sorted(out.with_name(out.name + ".parts").glob("part-*.parquet"))
    assert len(kept) == 2                       # the two written before the disk filled
    again = run("sweep", path, "--out", out, "--workers", "0", "--json")
    report = json.loads(again.stdout)
    assert report["resumed"] == 2 and report["computed"] == 2 and report["designs"] == 4


def test_the_command_starts_a_local_cluster(tmp_path):
    """The command in this process (as a host program would run it): its local cluster's
    processes end with it, the host's own child process does not."""
    import psutil

    path = write(tmp_path, {"vary": {"links.count": [8, 10, 12]}, "measure": "tip_spread",
                            "tip_spread": {"commands": [{"p0": 2.0}]}})
    host = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        before = {p.pid for p in psutil.Process().children(recursive=True)}
        result = run("sweep", path, "--out", tmp_path / "r.parquet", "--workers", "2",
                     "--json")
        assert host.poll() is None, "the sweep ended a process it did not start"
        after = {p.pid for p in psutil.Process().children(recursive=True)
                 if p.status() != psutil.STATUS_ZOMBIE}
        assert after <= before      # the cluster's processes all ended
    finally:
        host.kill()
        host.wait()
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["ran_on"] == "local cluster, 2 workers" and report["computed"] == 3
    _same(ujtool.sweep(path).frame, pd.read_parquet(tmp_path / "r.parquet"))


def test_a_cluster_ended_as_it_starts_leaves_nothing_started_late(monkeypatch):
    """What a stop while the cluster starts leaves: a cluster nobody closed, whose nannies
    would start a worker again when it is ended, and a process started (by the cluster's
    own thread) while the first ones are being ended. ``end_children`` ends them all, and
    leaves the host's own process alone."""
    import psutil

    from ujtool.study.run import end_children, local_client

    host = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    late: list[subprocess.Popen] = []
    real_wait = psutil.wait_procs

    def wait_procs(procs, timeout=None):
        if not late:  # the cluster's thread starting one more as the first are ended
            late.append(subprocess.Popen([sys.executable, "-c",
                                          "import time; time.sleep(120)"]))
        return real_wait(procs, timeout=timeout)

    before = {p.pid for p in psutil.Process().children(recursive=True)}
    try:
        client = local_client(1)
        assert {p.pid for p in psutil.Process().children(recursive=True)} - before, \
            "the cluster started no process"
        monkeypatch.setattr(psutil, "wait_procs", wait_procs)
        start = time.monotonic()
        end_children(timeout_s=5.0)
        monkeypatch.setattr(psutil, "wait_procs", real_wait)
        assert time.monotonic() - start < 10, "the nannies kept starting workers"
        time.sleep(1.0)  # a nanny told to restart would have done it by now
        left = [p for p in psutil.Process().children(recursive=True)
                if p.pid not in before and p.status() != psutil.STATUS_ZOMBIE]
        assert left == [] and late[0].poll() is not None, [p.cmdline() for p in left]
        assert host.poll() is None, "the host's own process was ended"
        client.close()
        client.cluster.close()
    finally:
        host.kill()
        host.wait()


def test_a_stop_signal_while_the_cluster_starts_is_held_and_a_second_is_not():
    """Within the cluster's start a Ctrl-C is noted, not raised (the cluster is closed
    first, then it is raised); a second one is raised at once; the handler is as before
    afterwards. An ignored Ctrl-C stays ignored."""
    from ujtool.study.run import _stop_signals_held

    # as a terminal starts the command (a CI runner's background job ignores SIGINT, and
    # an ignored signal stays ignored)
    outside = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with _stop_signals_held() as held:
            signal.raise_signal(signal.SIGINT)
            assert held == [signal.SIGINT]
            with pytest.raises(KeyboardInterrupt):
                signal.raise_signal(signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        with _stop_signals_held() as held:
            signal.raise_signal(signal.SIGINT)  # ignored, as it was
        assert held == [] and signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, outside)
