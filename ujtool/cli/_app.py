"""The typer application, its error handling and the helpers every command shares."""

from __future__ import annotations

import functools
import json
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import typer
from rich.console import Console

from ..errors import UjtoolError

out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Design, estimate, calibrate and run universal-jointed tendon-driven "
                       "continuum robots from one YAML description.")

F = TypeVar("F", bound=Callable[..., Any])


def handles_errors(fn: F) -> F:
    """Map the package's own errors to one line on stderr and their exit code (2 for bad
    input); show warnings from the core as one line each."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.showwarning = _show_warning
            try:
                return fn(*args, **kwargs)
            except UjtoolError as exc:
                err.print(f"[bold red]error:[/] {exc}", markup=True)
                raise typer.Exit(exc.exit_code) from None

    return wrapper  # type: ignore[return-value]


def command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """``app.command`` with ``handles_errors`` applied."""

    def decorate(fn: F) -> F:
        app.command(*args, **kwargs)(handles_errors(fn))
        return fn

    return decorate


def _show_warning(message: Warning | str, category: type[Warning], *args: Any, **kw: Any) -> None:
    err.print(f"[yellow]warning:[/] {message}", markup=True)


def print_json(obj: Any) -> None:
    """Exactly one JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, indent=2) + "\n")
    sys.stdout.flush()


@app.callback()
def _root() -> None:
    """Design, estimate, calibrate and run universal-jointed tendon-driven continuum robots
    from one YAML robot description (see ../shared/SPEC.md and the README)."""


def write_outcome(robot: Path, updates: dict[str, Any], out_yaml: Path, split: str,
                  report: Path | None, write_report: Callable[[Path], None]) -> None:
    """The shared end of calibrate and diagnose: the updated description (values replaced
    in place, comments kept), the split, and the optional report folder."""
    from ..description import update_description_text

    text = update_description_text(robot.read_text(), updates, source=str(out_yaml))
    out_yaml.parent.mkdir(parents=True, exist_ok=True)
    out_yaml.write_text(text)
    err.print(f"split: {split}")
    err.print(f"wrote {out_yaml}")
    if report is not None:
        write_report(report)
        err.print(f"wrote {report / 'report.md'}")
