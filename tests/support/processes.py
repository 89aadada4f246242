"""Child processes as a terminal would start them.

A shell script's background job (``cmd &``), and so a CI runner started that way, starts
its children with SIGINT ignored; Python then installs no KeyboardInterrupt handler, and
ujtool, like every Unix program, keeps the ignored signal ignored. A test that sends Ctrl-C
must start its process as a terminal does: ``preexec_fn=like_a_terminal``.
"""

from __future__ import annotations

import signal


def like_a_terminal() -> None:
    """In the child, before exec: SIGINT and SIGQUIT back to their default actions."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGQUIT, signal.SIG_DFL)
