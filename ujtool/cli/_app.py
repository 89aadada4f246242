"""The typer application, its error handling and the helpers every command shares."""

from __future__ import annotations

import functools
import json
import math
import sys
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.text import Text

from ..errors import InputError, UjtoolError, UjtoolWarning
from ..io.files import (
    PICTURE_SUFFIXES,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    output_folder,
    strict_json,
)
from .signals import PENDING, exit_code, interrupt_of, raise_if_lost, reported, signal_name

# markup=False: paths, tendon names and messages are printed as they are (a file called
# "[bold].yaml" or a hint "[gx, gy, gz]" must not be read as rich markup).
# Off a terminal (a pipe, a file) tables render at a fixed width wide enough that no
# header or cell is cut.
out = Console(highlight=False, soft_wrap=True, markup=False,
              width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True, highlight=False, soft_wrap=True, markup=False)

class Status:
    """Progress of a long job on stderr: a live status line on a terminal; off one (a log,
    CI, a pipe) a plain line for each new stage and at most one every ``every`` seconds
    within a stage, so that a run of minutes still shows where it is; ``after``: nothing
    for the first seconds (a job that is over by then, or refused, says nothing; one that
    goes on then shows its first message, the plan, before the present one). ``count``
    adds how much is done and the time left."""

    def __init__(self, label: str, every: float = 15.0, after: float = 0.0) -> None:
        import time

        self.label, self.every, self.after = label, every, after
        self._live: Any = None
        self._stage, self._last = "", -math.inf
        self._plan = ""
        self._start = time.monotonic()
        self._stage_start = self._start

    def __enter__(self) -> Status:
        if err.is_terminal:
            self._live = err.status(self.label)
            self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live is not None:
            self._live.__exit__(*exc)

    def update(self, message: str, stage: str | None = None) -> None:
        """Show ``message``; ``stage`` (default: the message) marks a new step. A stop
        signal a library dropped is raised again here (``signals.raise_if_lost``)."""
        import time

        raise_if_lost()

        now = time.monotonic()
        stage = message if stage is None else stage
        if stage != self._stage:
            self._stage_start = now
        if self._live is not None:
            self._stage = stage
            self._live.update(message)
            return
        if now - self._start < self.after:
            self._stage = stage
            self._plan = self._plan or message
            return
        if stage != self._stage or now - self._last >= self.every:
            if self._plan and self._plan != message:
                err.print(self._plan)
            self._stage, self._last, self._plan = stage, now, ""
            err.print(message)

    def count(self, done: float, total: float, what: str, stage: str | None = None,
              most: bool = False, note: str = "") -> None:
        """``what``: done of total, and the time left at this stage's pace (``most``: the
        total is a bound, the time left one too); ``note`` after it."""
        import time

        from ..work import time_left

        stage = self.label if stage is None else stage
        elapsed = time.monotonic() - (self._stage_start if stage == self._stage else
                                      time.monotonic())
        left = time_left(done, total, elapsed)
        bound = "at most " if most else ""
        text = f"{stage}: {done:g} of {bound}{total:g} {what}" + (
            f", {bound}{left}" if left else "") + (f"; {note}" if note else "")
        self.update(text, stage)


# -h as well as --help, on every command.
CONTEXT = {"help_option_names": ["-h", "--help"]}

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  context_settings=CONTEXT,
                  help="Design, estimate, calibrate and run universal-jointed tendon-driven "
                       "continuum robots from one YAML description.")

F = TypeVar("F", bound=Callable[..., Any])

# Library arguments whose option is not simply --<argument with dashes>.
FLAGS = {"read_fbgs.rate_hz": "--fbgs-rate", "read_fbgs.utc_offset_h": "--fbgs-utc-offset",
         "read_mocap.body": "--mocap-body", "read_mocap.utc_offset_h": "--mocap-utc-offset",
         "effects": "--effect", "pitch_deg": "--helix-pitch", "rate_hz": "--rate",
         "frequency_hz": "--frequency", "amplitude_mm": "--amplitude", "offset_mm": "--offset",
         "take_up_ma": "--take-up-slack", "tendons": "--tendon-count",
         "displacements": "--tendon", "releasing": "--release", "hold_s": "--hold",
         "peak_mm": "--peak", "slope_deg": "--slope"}


def handles_errors(fn: F) -> F:
    """Map the package's own errors to one line on stderr and their exit code (2 for bad
    input); show warnings from the core as one line each."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            # Python's own default: a file an interrupted import left open (a signal in
            # importlib reading a .pyc) is not the user's to hear about
            warnings.simplefilter("ignore", ResourceWarning)
            warnings.showwarning = _show_warning
            PENDING.clear()  # this command's own stop signals from here on
            try:
                return fn(*args, **kwargs)
            except UjtoolError as exc:
                print_error(user_message(exc))
                raise typer.Exit(exc.exit_code) from None
            except (KeyboardInterrupt, SystemError) as exc:
                # (a signal inside compiled code comes back as a SystemError it caused)
                stop = interrupt_of(exc)
                if stop is None:
                    raise
                reported()
                print_error(f"interrupted ({signal_name(stop)}); files not finished were "
                            "removed, finished ones kept")
                raise typer.Exit(exit_code(stop)) from None

    return wrapper  # type: ignore[return-value]


def flag_of(argument: str) -> str:
    """The option that sets a library argument (``rate_hz`` -> ``--rate``;
    ``read_fbgs.rate_hz`` -> ``--fbgs-rate``)."""
    name = argument.rsplit(".", 1)[-1]
    return FLAGS.get(argument) or FLAGS.get(name) or "--" + name.replace("_", "-")


def user_message(exc: UjtoolError) -> str:
    """The message of a package error as the CLI shows it: library arguments are named by
    their options' flags."""
    return exc.render(flag_of)


def print_error(message: str) -> None:
    """``error: <message>`` on stderr, one line, the message taken literally."""
    err.print(Text.assemble(("error: ", "bold red"), " ".join(message.split())))


def print_warning(message: str) -> None:
    """``warning: <message>`` on stderr, one line, the message taken literally."""
    err.print(Text.assemble(("warning: ", "yellow"), " ".join(str(message).split())))


def reflow(text: str | None) -> str | None:
    """A docstring as help: its paragraphs joined into lines the help wraps at words (rich
    help keeps a docstring's own line breaks, so a summary would break mid-sentence)."""
    if not text:
        return text
    import inspect

    return "\n\n".join(" ".join(p.split()) for p in inspect.cleandoc(text).split("\n\n"))


def reflow_help(application: typer.Typer) -> None:
    """Every command's and group's help, from its docstring, reflowed (``reflow``)."""
    for info in application.registered_commands:
        if info.help is None and info.callback is not None:
            info.help = reflow(info.callback.__doc__)
    for group in application.registered_groups:
        if group.typer_instance is not None:
            reflow_help(group.typer_instance)
            info_help = group.typer_instance.info.help
            if isinstance(info_help, str):
                group.typer_instance.info.help = reflow(info_help)


def _plain_flags() -> None:
    """A flag (``--json``, ``--force``) takes no value: its help shows no type (typer would
    show ``<bool>``)."""
    from typer.core import TyperOption

    shown = TyperOption.display_type_rich
    if getattr(shown, "plain_flags", False):
        return

    def display_type_rich(self: Any, ctx: Any) -> str | None:
        return None if self.is_flag else shown(self, ctx)

    display_type_rich.plain_flags = True  # type: ignore[attr-defined]
    TyperOption.display_type_rich = display_type_rich  # type: ignore[method-assign]


_plain_flags()


def command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """``app.command`` with ``handles_errors`` applied, run on one BLAS thread."""

    def decorate(fn: F) -> F:
        from ..work import one_blas_thread

        app.command(*args, **kwargs)(handles_errors(one_blas_thread()(fn)))
        return fn

    return decorate


def _show_warning(message: Warning | str, category: type[Warning], *args: Any, **kw: Any) -> None:
    print_warning(message.render(flag_of) if isinstance(message, UjtoolWarning)
                  else str(message))


def print_json(obj: Any) -> None:
    """Exactly one strict JSON object on stdout (non-finite numbers as null)."""
    sys.stdout.write(json.dumps(strict_json(obj), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        out.print(f"ujtool {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Design, estimate, calibrate and run universal-jointed tendon-driven continuum robots
    from one YAML robot description (docs/ describes every command and file format)."""


def gait_file(path: Path, given: dict[str, object]) -> Any:
    """``--gait-from``'s file (``actuate.gaits.read_gait_file``); an option it sets, given
    too (``given``: option -> value, None when not given), is refused."""
    from ..actuate.gaits import read_gait_file

    twice = [name for name, value in given.items() if value is not None]
    if twice:
        raise InputError(f"--gait-from {path}: sets the amplitude and frequency; not with "
                         f"{' or '.join(twice)}")
    return read_gait_file(path)


def check_picture(path: Path | None, label: str, inputs: Iterable[Path | None] = ()) -> None:
    """Before any work: a picture can be written at ``path`` (PNG, PDF or SVG)."""
    if path is not None:
        check_output_file(path, label, [p for p in inputs if p is not None],
                          suffixes=PICTURE_SUFFIXES)


def check_outcome(robot: Path, dataset: Path, out_yaml: Path, report: Path | None) -> None:
    """Before any work, for calibrate and diagnose: the description can be written at
    ``out_yaml`` and the report folder at ``report``, neither of them an input."""
    check_output_file(out_yaml, "--out", [robot, dataset], suffixes=(".yaml", ".yml"))
    if report is not None:
        check_output_dir(report, "--report", [robot, dataset, out_yaml], force=True)


def write_outcome(robot: Path, updates: dict[str, Any], out_yaml: Path, split: str,
                  report: Path | None, write_report: Callable[[Path], None]) -> None:
    """The shared end of calibrate and diagnose: the updated description (values replaced
    in place, comments kept), the split, and the optional report folder. The report is
    written first into a temporary folder; if anything fails neither output appears."""
    from ..io.description_text import update_description_text
    from ..io.yamlio import read_text

    text = update_description_text(read_text(robot), updates, source=str(out_yaml))
    err.print(f"split: {split}")
    if report is None:
        out_yaml.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out_yaml, text)
        err.print(f"wrote {out_yaml}")
        return
    with output_folder(report) as folder:
        write_report(folder)
        out_yaml.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out_yaml, text)
    err.print(f"wrote {out_yaml}")
    err.print(f"wrote {report / 'report.md'}")
