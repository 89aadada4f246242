"""Command-line interface: ``ujtool <command>``. Each command parses, calls the core, prints."""

from __future__ import annotations

from . import (  # noqa: F401
    actuate,  # noqa: F401
    calibrate,
    dataset,  # noqa: F401
    design,  # noqa: F401
    design_routing,  # noqa: F401
    diagnose,
    estimate,  # noqa: F401  (registers the command)
    inverse,  # noqa: F401
    simulate,
    sweep,  # noqa: F401
)
from ._app import app, install_signal_handlers, print_error


def main(argv: list[str] | None = None) -> None:
    """The ``ujtool`` command. Where stderr is not a terminal (a pipe, a log, CI), a usage
    error is one line instead of typer's framed box."""
    import os
    import sys

    import typer

    install_signal_handlers()
    if sys.stderr.isatty() and not os.environ.get("CI"):
        app(args=argv)
        return
    try:
        code = app(args=argv, standalone_mode=False)
    except typer.TyperException as exc:  # usage errors (bad option, missing argument)
        ctx = getattr(exc, "ctx", None)
        where = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        print_error(f"{exc.format_message()}{where}")
        sys.exit(exc.exit_code)
    except typer.Abort:
        print_error("aborted")
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)


__all__ = ["app", "main"]
