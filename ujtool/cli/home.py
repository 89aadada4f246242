"""Running without a writable home (a service account, a read-only container, a lab PC's
locked profile): matplotlib keeps its font cache in ``~/.config/matplotlib`` and, when it
cannot create it, works from a temporary folder but prints three lines of warning on
every command. ujtool needs no cache to be right, so where the home's folder cannot be
created it gives matplotlib a temporary one, quietly, removed when the command ends.
Light (the standard library and ``io.files``): it runs before the commands load."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

from ..io.files import creatable


def matplotlib_without_a_home() -> None:
    """Point ``MPLCONFIGDIR`` at a temporary folder when matplotlib's own cannot be made
    (the user's ``MPLCONFIGDIR``, if set, is left alone)."""
    if os.environ.get("MPLCONFIGDIR"):
        return
    config = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    if creatable(Path(config) / "matplotlib"):
        return
    folder = tempfile.mkdtemp(prefix="ujtool-matplotlib-")
    atexit.register(shutil.rmtree, folder, True)
    os.environ["MPLCONFIGDIR"] = folder
