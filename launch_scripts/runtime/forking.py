"""Forking a loaded process into pieces: what the robot host and the conformance fork host share.

A host imports the market code once and forks a child per piece, which then opens its own zenoh
session.  That is safe only while the host never imported zenoh (a fork of a process that opened a
session hangs): :func:`fork_child` checks it before every fork.  The host reports to its parent in
JSON lines on stdout (:func:`emit`) and gives exit codes as :mod:`subprocess` does
(:func:`exit_code`).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import traceback
from collections.abc import Callable, Mapping


def emit(item: Mapping[str, object]) -> None:
    """One JSON line to the host's parent, flushed at once."""
    sys.stdout.write(json.dumps(item) + "\n")
    sys.stdout.flush()


def exit_code(status: int) -> int:
    """A ``waitpid`` status as :mod:`subprocess` gives it: the code, or ``-N`` for signal ``N``."""
    if os.WIFSIGNALED(status):
        return -os.WTERMSIG(status)
    return os.WEXITSTATUS(status) if os.WIFEXITED(status) else 1


def fork_child(host: str, child: Callable[[], int]) -> int:
    """Fork; in the child run ``child`` and leave with its code (1, with the traceback on stderr,
    if it raised), never returning into the host's code; in the host return the child's pid.
    ``host`` names the host in the error if zenoh is already imported."""
    if "zenoh" in sys.modules:
        raise RuntimeError(f"{host} imported zenoh before forking: refusing to fork")
    sys.stdout.flush()  # the host's pending output, not the child's too
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            code = child()
        except BaseException:
            traceback.print_exc()
        finally:
            with contextlib.suppress(Exception):  # a flush that fails must not skip the exit
                sys.stdout.flush()
                sys.stderr.flush()
            os._exit(code)
    return pid
