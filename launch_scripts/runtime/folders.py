"""Folders a piece writes into (logs, a conformance run's work), checked before it starts: a
folder that cannot be written would otherwise be found out by the first log opened there, with a
traceback, after the processes were started."""

from __future__ import annotations

import os
from pathlib import Path


def folder_problem(option: str, path: str | Path, *, what: str = "files") -> str | None:
    """Why ``path`` (given with ``option``, e.g. ``--log-dir``) is not a folder this process can
    write ``what`` into, or ``None``.  The folder is made if missing (with its parents), and the
    check is a write: a file created there and removed."""
    target = Path(path)
    try:
        target.mkdir(parents=True, exist_ok=True)
        probe = target / f".write-check-{os.getpid()}"
        probe.touch()
        probe.unlink()
    except FileExistsError:
        return f"{option} {str(path)!r} is a file, not a folder"
    except OSError as error:
        return f"{option} {str(path)!r}: cannot write {what} there: {error.strerror or error}"
    return None
