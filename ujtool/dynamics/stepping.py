"""Stepping MuJoCo without being fooled by it.

When an integration blows up (a non-finite or huge acceleration, position or velocity),
MuJoCo does not stop: ``mj_step`` resets the state to the model's initial pose, counts a
warning in ``data.warning`` and carries on, and its default warning handler prints the
message and appends it to ``MUJOCO_LOG.TXT`` in the working directory. A simulation that
only looks at its state afterwards sees a finite, perfectly ordinary robot that has simply
jumped back to where it started. So every loop here steps inside ``caught_warnings`` (the
messages go to the ``ujtool.mujoco`` logger instead of the user's folder) and asks
``divergence`` after each batch of steps whether the state it reads is still the one it
integrated.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

log = logging.getLogger("ujtool.mujoco")


@contextmanager
def caught_warnings() -> Iterator[None]:
    """MuJoCo's warnings go to the ``ujtool.mujoco`` logger while this lasts (none is
    printed, no MUJOCO_LOG.TXT is written); the previous handler comes back afterwards."""
    import mujoco

    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda message: log.debug("%s", message))
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def divergence(data: Any) -> str | None:
    """Why the integration of ``data`` was reset, in MuJoCo's words, or None while it never
    was (``data.warning``'s bad-position, -velocity and -acceleration counters are all
    zero). The time is the caller's to add: after the reset ``data.time`` restarted."""
    import mujoco

    w = mujoco.mjtWarning
    for kind in (w.mjWARN_BADQACC, w.mjWARN_BADQVEL, w.mjWARN_BADQPOS):
        stat = data.warning[kind]
        if stat.number:
            return "MuJoCo: " + mujoco.mju_warningText(kind, stat.lastinfo).rstrip(". ")
    return None
