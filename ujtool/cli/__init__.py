"""Command-line interface: ``ujtool <command>``. Each command parses, calls the core, prints."""

from __future__ import annotations

from . import (  # noqa: F401
    actuate,  # noqa: F401
    calibrate,
    design,  # noqa: F401
    design_routing,  # noqa: F401
    diagnose,
    estimate,  # noqa: F401  (registers the command)
    simulate,
)
from ._app import app


def main() -> None:
    app()


__all__ = ["app", "main"]
