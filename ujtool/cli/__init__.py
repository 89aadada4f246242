"""Command-line interface: ``ujtool <command>``. Each command parses, calls the core, prints.

``main`` installs the signal handlers before it loads anything else, so Ctrl-C or SIGTERM
at any instant, start-up included, ends with one line and the signal's exit code.
"""

from __future__ import annotations

from typing import Any

from .signals import exit_interrupted, install_signal_handlers, interrupt_of, last_interrupt

#: The module(s) that register each command: a run of one command loads only its own (and
#: what they import), so `ujtool estimate` does not load pandas or Dask first.
MODULES = {"actuate": ("actuate",), "calibrate": ("calibrate",), "dataset": ("dataset",),
           "design": ("design", "design_routing", "design_fortube"), "diagnose": ("diagnose",),
           "estimate": ("estimate",), "inverse": ("inverse",), "workspace": ("inverse",),
           "simulate": ("simulate",), "sweep": ("sweep",), "export": ("export",),
           "evaluate": ("evaluate",), "locomote": ("locomote",)}
#: The order commands are listed in ``ujtool --help``.
ORDER = ("actuate", "calibrate", "dataset", "estimate", "evaluate", "diagnose", "inverse",
         "locomote", "simulate", "sweep", "design", "export")


def _commands(argv: list[str] | None = None) -> Any:
    """The typer application with the commands registered (importing a command's module
    registers it): the one ``argv`` names, or every one (``--help``, a name not known, the
    application asked for as ``ujtool.cli.app``)."""
    import importlib

    words = [w for w in (argv or []) if not w.startswith("-")]
    wanted = MODULES.get(words[0]) if words else None
    if not words and argv and "--version" in argv:
        wanted = ()
    names = wanted if wanted is not None else tuple(m for c in ORDER for m in MODULES[c])
    for name in dict.fromkeys(names):
        importlib.import_module(f"{__name__}.{name}")
    from ._app import app, reflow_help

    reflow_help(app)
    return app


def main(argv: list[str] | None = None) -> None:
    """The ``ujtool`` command. Where stderr is not a terminal (a pipe, a log, CI), a usage
    error is one line instead of typer's framed box."""
    install_signal_handlers()
    try:
        from .home import matplotlib_without_a_home

        matplotlib_without_a_home()
        _main(argv)
    except (KeyboardInterrupt, SystemError) as exc:  # outside every command's handler
        stop = interrupt_of(exc)  # (a signal inside compiled code: a SystemError it caused)
        if stop is None:
            raise
        exit_interrupted(stop)
    except SystemExit as exc:  # a signal inside typer's parsing: its bare 130, said
        stopped = last_interrupt() if exc.code == 130 else None
        if stopped is None:
            raise
        exit_interrupted(stopped)


def _main(argv: list[str] | None) -> None:
    import os
    import sys

    import typer

    from ._app import print_error

    if not (sys.argv[1:] if argv is None else argv):  # a bare `ujtool`: its help, exit 0
        argv = ["--help"]
    app = _commands(sys.argv[1:] if argv is None else argv)
    if sys.stderr.isatty() and not os.environ.get("CI"):
        app(args=argv)
        return
    try:
        code = app(args=argv, standalone_mode=False)
    except typer.TyperException as exc:  # usage errors (bad option, missing argument)
        if type(exc).__name__ == "NoArgsIsHelpError":  # `ujtool design`: its help, shown
            sys.exit(0)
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
