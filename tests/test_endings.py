"""How commands end, as real processes: a signal at any instant (start-up included), a
sweep's local cluster ended every way a run can end, and a home nobody may write.

Each run is the real `ujtool` in a process of its own; what is checked is what the user
sees (the exit code, one line on stderr, no traceback) and what is left (no temporary file,
no process). Runs of one test go side by side, so the suite waits for the slowest only.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import psutil
import pytest
import yaml

from tests.support.processes import like_a_terminal

ROOT = Path(__file__).resolve().parents[1]
PROTOTYPE = ROOT / "designs" / "ujtdcr-170.yaml"
FAB = ROOT / "designs" / "ujtdcr-170-fab.yaml"
EXAMPLE = ROOT / "calibration" / "example"
UJTOOL = [sys.executable, "-c", "from ujtool.cli import main; main()"]


def _popen(args: list[str], cwd: Path, python: tuple[str, ...] | list[str] = ()
           ) -> subprocess.Popen:
    env = {**os.environ, "CI": "1", "TMPDIR": str(cwd / "tmp")}
    (cwd / "tmp").mkdir(parents=True, exist_ok=True)
    return subprocess.Popen([UJTOOL[0], *python, *UJTOOL[1:], *args], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL if python else subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=like_a_terminal)


def _one_line(stderr: str) -> str:
    assert "Traceback" not in stderr and "Error:" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.startswith(("error", "warning"))]
    assert len(lines) == 1, stderr
    return lines[0]


class _Stderr:
    """A process's stderr read as it comes: its lines (``-X importtime``'s left out) and
    the moment a line starting with ``mark`` appeared."""

    def __init__(self, proc: subprocess.Popen, mark: str) -> None:
        import threading

        self.lines: list[str] = []
        self.seen = threading.Event()
        self._thread = threading.Thread(target=self._read, args=(proc, mark))
        self._thread.start()

    def _read(self, proc: subprocess.Popen, mark: str) -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            if line.startswith("import time:"):
                if mark == "site" and line.rstrip().endswith("| site"):
                    self.seen.set()
                continue
            self.lines.append(line)
            if line.startswith(mark):
                self.seen.set()
        self.seen.set()

    def text(self) -> str:
        self._thread.join()
        return "".join(self.lines)


def _left_in_group(pgid: int, seen: set[int]) -> list[str]:
    """Processes of the command's group, or started by it, still alive now."""
    alive = []
    for proc in psutil.process_iter(["pid", "cmdline", "status", "name", "ppid"]):
        if proc.info["status"] == psutil.STATUS_ZOMBIE:
            continue
        try:
            ours = proc.pid in seen or os.getpgid(proc.pid) == pgid
        except ProcessLookupError:
            continue
        if ours:  # one on its way out has no command line: say what it was
            alive.append(" ".join(proc.info["cmdline"] or [])[:120] or
                         f"{proc.info['name']} ({proc.info['status']}, parent "
                         f"{proc.info['ppid']})")
    return alive


# -- a signal at any instant ----------------------------------------------------------------

COMMANDS = {  # both run for many seconds on any machine: every delay lands in them
    "workspace": ["workspace", str(PROTOTYPE), "--samples", "2000000", "--max-minutes", "600",
                  "--out", "ws.csv"],
    "diagnose": ["diagnose", str(PROTOTYPE), str(EXAMPLE), "--out", "d.yaml",
                 "--report", "report"],
}
DELAYS = (0.05, 0.3, 0.8, 1.6)


def _signal_at(folder: Path, args: list[str], signum: int, delay: float) -> tuple[int, str]:
    """Run ``args`` and send ``signum`` ``delay`` seconds after the interpreter has started
    (its ``site`` imported, as ``-X importtime`` tells: before that no program's code can
    run, and on a busy machine that alone may take longer than the shortest delay)."""
    folder.mkdir(parents=True)
    proc = _popen(args, folder, python=["-X", "importtime"])
    stderr = _Stderr(proc, "site")
    assert stderr.seen.wait(120), "the interpreter did not start"
    time.sleep(delay)
    proc.send_signal(signum)
    proc.wait(timeout=180)
    return proc.returncode, stderr.text()


@pytest.mark.slow
@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_signal_at_any_instant_is_one_line_and_its_exit_code(tmp_path, command):
    """SIGINT and SIGTERM from 0.05 s on (the modules still loading) to well into the work:
    128 + the signal, one line naming it, and nothing half-written in the folder."""
    runs = [(signum, delay) for signum in (signal.SIGINT, signal.SIGTERM) for delay in DELAYS]
    with ThreadPoolExecutor(os.cpu_count() or 2) as pool:  # a process per core: each
        results = list(pool.map(lambda run: _signal_at(  # starts as it would alone
            tmp_path / f"{run[0]}-{run[1]}", COMMANDS[command], *run), runs))
    for (signum, delay), (code, stderr) in zip(runs, results, strict=True):
        where = f"{signal.Signals(signum).name} at {delay} s"
        assert code == 128 + signum, (where, code, stderr)
        name = "Ctrl-C" if signum == signal.SIGINT else "SIGTERM"
        assert f"interrupted ({name})" in _one_line(stderr), (where, stderr)
        folder = tmp_path / f"{signum}-{delay}"
        assert not list((folder / "tmp").iterdir()), (where, "a temporary file was left")
        left = [p.name for p in folder.iterdir() if p.name != "tmp"]
        assert not [n for n in left if n.startswith(".")], (where, left)


# -- a sweep on a local cluster: nothing it started outlives it ------------------------------

def _study(folder: Path, links: int) -> Path:
    path = folder / "s.yaml"
    path.write_text(yaml.safe_dump({
        "base": str(PROTOTYPE),
        "vary": {"links.count": list(range(6, 6 + links)),
                 "model.friction": {"range": [0.0, 0.2, 10]}},
        "measure": "workspace", "workspace": {"samples": 200}}))
    return path


def _sweep_ending(folder: Path, how: str) -> dict:
    """Run `sweep --workers 2` and end it ``how``: 'done', 'SIGINT'/'SIGTERM'/'SIGHUP' once a
    design is finished, 'starting' (SIGINT while the cluster starts), 'kill -9' (of one
    worker, once a design is finished) or 'full disk' (the results on a 64 KiB tmpfs)."""
    folder.mkdir(parents=True)
    out_dir = folder
    if how == "full disk":
        out_dir = folder / "small"
        out_dir.mkdir()
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(out_dir)],
                          capture_output=True).returncode:
            return {"skip": "cannot mount a small tmpfs here"}
    out = out_dir / "r.parquet"
    study = _study(folder, 2 if how == "done" else 8)
    proc = _popen(["sweep", str(study), "--out", str(out), "--workers", "2", "--batch", "1"],
                  folder)
    stderr = _Stderr(proc, "starting a local Dask cluster")
    seen: set[int] = set()
    parts = out.with_name(out.name + ".parts")
    began, acted = time.monotonic(), how in ("done", "full disk")
    try:
        while proc.poll() is None:
            try:
                seen |= {c.pid for c in psutil.Process(proc.pid).children(recursive=True)}
            except psutil.NoSuchProcess:
                pass
            finished = parts.is_dir() and any(parts.glob("part-*.parquet"))
            if not acted and how == "starting" and stderr.seen.is_set() and seen:
                proc.send_signal(signal.SIGINT)  # its first process is up, the rest not
                acted = True
            elif not acted and finished and how.startswith("SIG"):
                proc.send_signal(getattr(signal, how))
                acted = True
            elif not acted and finished and how == "kill -9":
                workers = [c for c in psutil.Process(proc.pid).children(recursive=True)
                           if "spawn_main" in " ".join(c.cmdline())]
                workers[-1].kill()
                acted = True
            assert time.monotonic() - began < 300, f"{how}: still running after 300 s"
            time.sleep(0.05)
        proc.wait()
        left = _left_in_group(proc.pid, seen)
        rows = len(pd.read_parquet(out)) if out.exists() else 0
        tmp_left = list((folder / "tmp").iterdir())
    finally:
        if how == "full disk":
            subprocess.run(["umount", "-l", str(out_dir)], capture_output=True)
    return {"code": proc.returncode, "stderr": stderr.text(), "left": left, "rows": rows,
            "started": len(seen), "acted": acted, "tmp": tmp_left}


ENDINGS = {"done": 0, "SIGINT": 130, "SIGTERM": 143, "SIGHUP": 129, "starting": 130,
           "kill -9": 0, "full disk": 2}


@pytest.mark.slow
def test_a_local_cluster_sweep_leaves_no_process_however_it_ends(tmp_path):
    """The moment `ujtool sweep` returns, no process of its group (or started by it) is
    alive: done, a signal mid-run, Ctrl-C while the cluster starts, a worker killed, a full
    disk. Each ending also keeps its promise to the user (exit code, one line)."""
    with ThreadPoolExecutor(len(ENDINGS)) as pool:
        results = dict(zip(ENDINGS, pool.map(
            lambda how: _sweep_ending(tmp_path / how.replace(" ", "-"), how), ENDINGS),
            strict=True))
    for how, code in ENDINGS.items():
        got = results[how]
        if "skip" in got:
            continue
        assert got["acted"], (how, "the run ended before it could be ended that way")
        assert got["code"] == code, (how, got["code"], got["stderr"])
        assert got["left"] == [], (how, "outlived the command", got["left"])
        assert got["started"] >= (1 if how == "starting" else 2), (how, "no process seen")
        assert got["tmp"] == [], (how, got["tmp"])
        if code:
            line = _one_line(got["stderr"])
            assert ("interrupted" in line) if code > 128 else ("No space left" in line), line
    assert results["done"]["rows"] == 2 * 10
    assert results["kill -9"]["rows"] == 8 * 10   # the restarted worker finished its share
    assert 1 <= results["SIGTERM"]["rows"] < 8 * 10
    if "skip" in results["full disk"]:
        pytest.skip(results["full disk"]["skip"])


# -- a home nobody may write ----------------------------------------------------------------

@pytest.mark.slow
def test_design_parts_needs_no_writable_home(tmp_path):
    """HOME under a file (nothing can be created there, not even by root): the parts are
    written, no library warns about its cache, the DXF reads back, no temporary folder is
    left behind."""
    import ezdxf

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    (tmp_path / "tmp").mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("XDG_CONFIG_HOME", "XDG_CACHE_HOME", "MPLCONFIGDIR", "EZDXF_CONFIG_FILE")}
    proc = subprocess.Popen(
        [*UJTOOL, "design", "parts", str(FAB), "--out", "parts"], cwd=tmp_path,
        env={**env, "HOME": str(blocker / "home"), "CI": "1", "TMPDIR": str(tmp_path / "tmp")},
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert stderr.strip() == "", stderr
    doc = ezdxf.readfile(tmp_path / "parts" / "joint.dxf")
    assert not doc.audit().has_errors
    assert (tmp_path / "parts" / "assembly.png").stat().st_size > 0
    assert list((tmp_path / "tmp").iterdir()) == []
