"""Command-line interface: ``ujtool <command>``. Each command parses, calls the core, prints."""

from __future__ import annotations

from . import actuate  # noqa: F401
from . import estimate  # noqa: F401  (registers the command)
from . import design  # noqa: F401
from . import design_routing  # noqa: F401
from . import simulate, calibrate  # noqa: F401
from ._app import app


def main() -> None:
    app()


__all__ = ["app", "main"]
