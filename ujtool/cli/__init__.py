"""Command-line interface: ``ujtool <command>``. Each command parses, calls the core, prints.

``main`` installs the signal handlers before it loads anything else, so Ctrl-C or SIGTERM
at any instant, start-up included, ends with one line and the signal's exit code.
"""

from __future__ import annotations

from typing import Any

from .signals import exit_interrupted, install_signal_handlers


def _commands() -> Any:
    """The typer application with every command registered (importing a command's module
    registers it)."""
    from . import (  # noqa: F401
        actuate,
        calibrate,
        dataset,
        design,
        design_routing,
        diagnose,
        estimate,
        inverse,
        simulate,
        sweep,
    )
    from ._app import app

    return app


def main(argv: list[str] | None = None) -> None:
    """The ``ujtool`` command. Where stderr is not a terminal (a pipe, a log, CI), a usage
    error is one line instead of typer's framed box."""
    install_signal_handlers()
    try:
        from .home import matplotlib_without_a_home

        matplotlib_without_a_home()
        _main(argv)
    except KeyboardInterrupt as exc:  # outside every command's own handler: start-up
        exit_interrupted(exc)


def _main(argv: list[str] | None) -> None:
    import os
    import sys

    import typer

    from ._app import print_error

    app = _commands()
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


def __getattr__(name: str) -> Any:
    if name == "app":
        return _commands()
    raise AttributeError(f"module 'ujtool.cli' has no attribute {name!r}")


__all__ = ["app", "main"]
