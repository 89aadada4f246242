"""The README and every page of docs/ as a newcomer follows them: every command printed runs
as printed, on a fresh copy of the bundled files.

Commands are read from the pages' code blocks (in ``console`` blocks, the lines after
``$``; elsewhere, lines that start with ``ujtool <command>``) and from inline code that
names a bundled file. A page's section (its ``##`` heading) runs in order in one copy of
``designs/``, ``calibration/``, ``studies/`` and ``examples/``, so a section may use what
its earlier commands wrote. What the text marks:

- a synopsis (``ROBOT.yaml``, ``[--json]``, ``HOST``: words a user replaces) is not run;
  every option it names must be one of the command's;
- ``--port /dev/pts/0`` is the servo emulator's pseudo-terminal (started here);
- ``# hardware`` ends a command that needs the robot: it is checked with ``--dry-run``
  (its ``--port`` and ``--log`` left out);
- a ``console`` block that shows ``error: ...`` after a command expects that command to
  fail with exit code 2 and that line.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tests.support.processes import like_a_terminal

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BUNDLED = ("designs", "calibration", "studies", "examples")
COMMANDS = ("estimate", "inverse", "workspace", "design", "simulate", "dataset", "calibrate",
            "diagnose", "sweep", "actuate", "export", "locomote", "evaluate")
PLACEHOLDER = re.compile(r"\[|\]|\b[A-Z][A-Z_]{1,}\b|\.\.\.|<[a-z]")
EMULATOR_PORT = "/dev/pts/0"


@dataclass
class Command:
    page: str
    section: str
    line: str
    hardware: bool = False
    error: str | None = None          # the error line a console block shows after it
    shown: list[str] = field(default_factory=list)   # the output a console block shows

    @property
    def argv(self) -> list[str]:
        return shlex.split(self.line)

    @property
    def synopsis(self) -> bool:
        return bool(PLACEHOLDER.search(self.line)) or "host:" in self.line.lower()


@dataclass
class Section:
    page: str
    title: str
    commands: list[Command] = field(default_factory=list)


def _logical_lines(block: str) -> list[str]:
    return block.replace("\\\n", " ").splitlines()


def _is_command(text: str) -> bool:
    words = text.split()
    return len(words) >= 2 and words[0] == "ujtool" and words[1] in COMMANDS


def _strip_comment(text: str) -> tuple[str, bool]:
    line, _, comment = text.partition(" #")
    return " ".join(line.split()), "hardware" in comment


def read_page(path: Path) -> list[Section]:
    """The page's commands, by section, in order."""
    sections = [Section(path.name, "(top)")]
    text = path.read_text()
    pos = 0
    fence = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
    heading = re.compile(r"^## (.+)$", re.M)
    for match in fence.finditer(text):
        prose = text[pos:match.start()]
        for part in re.split(r"(^## .+$)", prose, flags=re.M):
            title = heading.match(part)
            if title:
                sections.append(Section(path.name, title.group(1)))
            else:
                for span in re.findall(r"`(ujtool [^`]+)`", part):
                    line, hardware = _strip_comment(span)
                    if _is_command(line) and any(f"{b}/" in line for b in BUNDLED):
                        sections[-1].commands.append(Command(path.name, sections[-1].title,
                                                             line, hardware))
        pos = match.end()
        lang, body = match.group(1), match.group(2)
        if lang not in ("", "console", "sh", "bash", "shell"):
            continue
        lines = _logical_lines(body)
        for k, raw in enumerate(lines):
            raw = raw.strip()
            if lang == "console":
                if not raw.startswith("$ "):
                    continue
                raw = raw[2:]
            line, hardware = _strip_comment(raw)
            if not _is_command(line):
                continue
            command = Command(path.name, sections[-1].title, line, hardware)
            if lang == "console":
                following = []
                for x in lines[k + 1:]:
                    if x.startswith("$ "):
                        break
                    following.append(x)
                command.error = next((x for x in following if x.startswith("error:")), None)
                command.shown = following
            sections[-1].commands.append(command)
    for part in re.split(r"(^## .+$)", text[pos:], flags=re.M):
        title = heading.match(part)
        if title:
            sections.append(Section(path.name, title.group(1)))
    return [s for s in sections if s.commands]


def all_sections() -> list[Section]:
    return [s for page in PAGES for s in read_page(page)]


# -- what the pages hold ---------------------------------------------------------------------

def test_the_readme_opens_with_the_two_commands():
    first = re.search(r"^```\w*\n(.*?)^```", (ROOT / "README.md").read_text(), re.S | re.M)
    assert first is not None
    assert [line for line in first.group(1).splitlines() if line.strip()] == [
        "make demo", "make test"]


def test_the_pages_hold_commands_to_run():
    runnable = [c for s in all_sections() for c in s.commands if not c.synopsis]
    assert len(runnable) >= 30
    assert {c.argv[1] for c in runnable} >= set(COMMANDS)


def _help(command: list[str]) -> str:
    from typer.testing import CliRunner

    from ujtool.cli import app

    result = CliRunner().invoke(app, [*command, "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, (command, result.output)
    return result.output


def test_every_option_a_synopsis_names_exists():
    """Synopses are not run, but each option in them is one of the command's."""
    seen = 0
    for section in all_sections():
        for command in section.commands:
            if not command.synopsis:
                continue
            words = command.line.split()
            sub = words[1:3] if words[1] in ("design", "export") else words[1:2]
            options = set(re.findall(r"(--[a-z][a-z-]*)", _help(sub)))
            for option in re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", command.line):
                assert option in options, (command.page, command.line, option)
            seen += 1
    assert seen >= 15


# -- every command runs as printed ---------------------------------------------------------

def _argv(command: Command, port: str) -> list[str]:
    argv = command.argv[1:]
    if command.hardware:
        out, skip = [], False
        for word in argv:
            if skip:
                skip = False
                continue
            if word in ("--port", "--log"):
                skip = True
                continue
            out.append(word)
        return [*out, "--dry-run"]
    return [port if w == EMULATOR_PORT else w for w in argv]


#: Output lines that differ from run to run or machine to machine: times, rates, ports.
VARIES = re.compile(r"\d(\.\d+)? ?(s|ms|min|h)\b|designs/s|Hz|/dev/|late|peak current|"
                    r"\.\.\.|…|cycles in|took|about|left|resuming:")
BOX = re.compile(r"[│┃┏┓┗┛┡┩└┘┌┐├┤┬┴┼━─╇╈╋┳┻╭╮╰╯]")


def _normal(line: str) -> str:
    return " ".join(BOX.sub(" ", line).split())


def shown_but_not_printed(command: Command, printed: str) -> list[str]:
    """The lines a console block shows after ``command`` that its run did not print (the
    lines that vary between runs left out): the page's figures drifting from the code."""
    got = {_normal(x) for x in printed.splitlines()}
    return [x for x in command.shown
            if _normal(x) and not VARIES.search(x) and _normal(x) not in got]


def _inputs(folder: Path, argv: list[str]) -> list[str]:
    """The files and folders the command's words name that exist in ``folder`` now, each
    with a digest of its content."""
    import hashlib

    out = []
    for word in argv[1:]:
        name = word.rpartition("=")[2]
        path = folder / name
        if not name or name.startswith("-") or not path.exists():
            continue
        digest = hashlib.sha256()
        for f in [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()):
            digest.update(str(f.relative_to(folder)).encode() + b"\0" + f.read_bytes())
        out.append(f"{name}:{digest.hexdigest()}")
    return out


class _Once:
    """Each command run once, whichever page prints it: a command already run on the same
    inputs (``_inputs``) is not run again; the files it wrote are copied into the folder
    and its output reused."""

    def __init__(self) -> None:
        import threading

        self._lock = threading.Lock()
        self._runs: dict[tuple[str, ...], tuple[threading.Event, dict]] = {}

    def run(self, key: tuple[str, ...], folder: Path, argv: list[str],
            env: dict[str, str]) -> subprocess.CompletedProcess:
        import threading

        with self._lock:
            first = key not in self._runs
            if first:
                self._runs[key] = (threading.Event(), {})
            done, record = self._runs[key]
        if not first:
            done.wait()
            for rel, source in record["files"]:
                (folder / rel).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, folder / rel)
            return record["proc"]
        before = {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}
        try:
            record["proc"] = subprocess.run(argv, cwd=folder, env=env, capture_output=True,
                                            text=True, timeout=600)
            record["files"] = [(p.relative_to(folder), p) for p in folder.rglob("*")
                               if p.is_file() and before.get(p) != p.stat().st_mtime_ns]
        finally:
            record.setdefault("proc", subprocess.CompletedProcess(argv, -1, "", "not run"))
            record.setdefault("files", [])
            done.set()
        return record["proc"]


def _run_section(section: Section, folder: Path, port: str, once: _Once
                 ) -> tuple[list[str], str]:
    """Run the section's commands in order: the failures, as text, and all they printed."""
    folder.mkdir(parents=True)
    for name in BUNDLED:
        shutil.copytree(ROOT / name, folder / name)
    started = time.time()
    env = {**os.environ, "CI": "1"}
    failures: list[str] = []
    printed: list[str] = []
    before: list[str] = []
    for command in section.commands:
        if command.synopsis:
            continue
        argv = [sys.executable, "-c", "from ujtool.cli import main; main()",
                *_argv(command, port)]
        where = f"{command.page} ({section.title}): {command.line}"
        if any(x.startswith("^C") for x in command.shown):  # shown interrupted: so it is
            failures += _interrupted(command, argv, folder, env, where)
            before.append(command.line)
            continue
        # The same command on the same inputs (the files its words name, as they are now)
        # prints and writes the same: run once. Through the emulator, the servos' state
        # is an input too: there, the commands before it count.
        key = ((*before, command.line) if EMULATOR_PORT in command.argv
               else (command.line, *_inputs(folder, command.argv)))
        proc = once.run(key, folder, argv, env)
        before.append(command.line)
        printed += [proc.stdout, proc.stderr]
        for written in folder.glob("**/*.json"):  # a report's figures count as printed
            if written.stat().st_mtime >= started:
                printed.append(written.read_text())
        if command.error is not None:
            got = [x for x in proc.stderr.splitlines() if x.startswith("error:")]
            if proc.returncode != 2 or got != [command.error]:
                failures.append(f"{where}\n  expected exit 2 and {command.error!r}\n  got "
                                f"{proc.returncode}: {proc.stderr.strip()[-500:]}")
        elif proc.returncode != 0:
            failures.append(f"{where}\n  exit {proc.returncode}: "
                            f"{proc.stderr.strip()[-800:]}")
        else:
            missing = shown_but_not_printed(command, proc.stdout + proc.stderr)
            if missing:
                failures.append(f"{where}\n  the page shows lines it did not print:\n    "
                                + "\n    ".join(missing[:8]))
    return failures, "\n".join(printed)


def _interrupted(command: Command, argv: list[str], folder: Path, env: dict[str, str],
                 where: str) -> list[str]:
    """A command the page shows stopped by Ctrl-C (``^C`` in its output): Ctrl-C once a
    first result is written (a sweep's first part) or after 20 s; exit 130 and the line
    shown."""
    import signal

    out = Path(folder, argv[argv.index("--out") + 1]) if "--out" in argv else None
    parts = out.with_name(out.name + ".parts") if out is not None else None
    proc = subprocess.Popen(argv, cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=like_a_terminal)
    deadline = time.monotonic() + 20
    while proc.poll() is None and time.monotonic() < deadline:
        if parts is not None and parts.is_dir() and any(parts.glob("part-*")):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    shown = next(x[2:] for x in command.shown if x.startswith("^C"))
    if proc.returncode != 130 or shown not in stderr.splitlines():
        return [f"{where}\n  shown interrupted: expected exit 130 and {shown!r}\n  got "
                f"{proc.returncode}: {stderr.strip()[-500:]}"]
    return []


#: What a docs command roughly costs (a one-shape estimate is 1), to start the longest
#: sections first: three run at a time on two cores, and a heavy section started last
#: would otherwise keep the suite waiting on it alone.
COSTS = {"diagnose": 8.0, "calibrate": 4.0, "sweep": 8.0, "locomote": 6.0, "actuate": 3.0}


def section_cost(section: Section) -> float:
    total = 0.0
    for command in section.commands:
        if command.synopsis:
            continue
        cost = COSTS.get(command.argv[1], 1.0)
        if "ftdcr-v6" in command.line:  # the real recordings: hundreds of 38-joint shapes
            cost *= 6
        if "--max-slope" in command.argv:  # a bisection of whole runs
            cost *= 4
        total += cost
    return total


@pytest.mark.slow
def test_every_command_in_the_docs_runs_as_printed(tmp_path):
    from tests.support.emulator import emulator_process

    sections = all_sections()
    order = sorted(range(len(sections)), key=lambda i: -section_cost(sections[i]))
    once = _Once()
    with emulator_process([1, 2, 3]) as port:  # beside three heavy sections
        with ThreadPoolExecutor(3) as pool:
            done = dict(zip(order, pool.map(
                lambda i: _run_section(sections[i], tmp_path / f"s{i}", port, once),
                order), strict=True))
    results = [done[i] for i in range(len(sections))]
    failures = [f for r, _ in results for f in r]
    printed = {(s.page, s.title): text for s, (_, text) in zip(sections, results, strict=True)}
    failures += unsourced_figures(printed)
    assert not failures, "\n\n".join(failures)


FIGURE = re.compile(r"(?<![\w.\-/])(\d+\.\d{2,})(?![\w.])")


def _numbers(text: str) -> list[str]:
    return re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)


def _found(figure: str, numbers: list[str]) -> bool:
    places = len(figure.split(".")[1])
    value = float(figure)
    return any(abs(round(float(n), places) - value) < 0.51 * 10 ** -places for n in numbers)


def unsourced_figures(printed: dict[tuple[str, str], str]) -> list[str]:
    """Every figure the README quotes with two decimals or more, in a section whose
    commands it ran, is in what those commands printed or wrote (rounded as quoted), in
    their own command lines, or in docs/performance.md (written by `make bench`)."""
    bench = _numbers((ROOT / "docs" / "performance.md").read_text())
    text = (ROOT / "README.md").read_text()
    failures = []
    for section in read_page(ROOT / "README.md"):
        key = ("README.md", section.title)
        if key not in printed:
            continue
        body = text.split(f"## {section.title}", 1)[-1] if section.title != "(top)" else text
        body = re.split(r"^## ", body, maxsplit=1, flags=re.M)[0]
        prose = re.sub(r"^```.*?^```", "", body, flags=re.S | re.M)
        prose = re.sub(r"!\[[^\]]*\]\([^)]*\)|\([^)]*\.md[^)]*\)", "", prose)
        sources = _numbers(printed[key]) + _numbers(
            " ".join(c.line for c in section.commands)) + bench
        for figure in FIGURE.findall(prose):
            if not _found(figure, sources):
                failures.append(f"README.md ({section.title}): {figure} is quoted but no "
                                "command of the section printed it, nor make bench")
    return failures
