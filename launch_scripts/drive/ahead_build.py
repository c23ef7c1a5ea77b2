"""Build the kernels ahead of time in the background: ``python -m launch_scripts.drive.ahead_build``.

A process that loads the compiled box-push search and finds no build of
:mod:`meetpoint._ahead` for this code (a fresh install, an edited kernel, another numba) runs on
numba's just-in-time kernels and starts this once, in its own session at low priority, so that
later processes load the build (~10 ms instead of ~0.6 CPU s).  A lock file beside the build
(created exclusively, so concurrent processes start one build between them) stands for a build
under way (or one that failed: it stays); one older than :data:`STALE_LOCK_S` is taken for a
build that died, and replaced.
``MEETMARKET_KERNEL_BUILD=0`` turns the background build off (``python -m meetpoint._ahead``
still builds on demand).  A numba without ``numba.pycc`` (pending deprecation in numba) cannot
build: the first process to find that logs the reason once (a warning of the
``meetmarket.kernels`` logger) and leaves it in a file beside where the build would be, and no
build is tried for this code and numba again; every process runs on the just-in-time kernels.
"""

from __future__ import annotations

import contextlib
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

from meetpoint import _ahead

STALE_LOCK_S = 3600.0
"""Age (s) after which a build's lock file counts as left by a build that died."""
SWITCH = "MEETMARKET_KERNEL_BUILD"


LOG = logging.getLogger("meetmarket.kernels")


def lock_path() -> Path:
    """The lock file of this code's build (beside the build)."""
    return _ahead.module_path().with_suffix(".lock")


def unavailable_path() -> Path:
    """The file that says why this code and numba cannot be built ahead of time (beside where
    the build would be), once a process found that."""
    return _ahead.module_path().with_suffix(".unavailable")


def record_unavailable(reason: str) -> None:
    """Log ``reason`` (the build cannot be made) and leave it in :func:`unavailable_path`, unless
    it is there already: once per code and numba."""
    path = unavailable_path()
    if path.is_file():
        return
    LOG.warning("%s", reason)
    with contextlib.suppress(OSError):  # nowhere writable: each process logs it again
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(reason + "\n", encoding="utf-8")


def start_background_build() -> bool:
    """Start the build of this code's kernels in a background process unless it is built, being
    built, turned off or impossible (no ``numba.pycc``: :func:`record_unavailable`); whether one
    was started."""
    if os.environ.get(SWITCH) == "0" or _ahead.module_path().is_file() or unavailable_path().is_file():
        return False
    reason = _ahead.unavailable()
    if reason is not None:
        record_unavailable(reason)
        return False
    lock = lock_path()
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(FileNotFoundError):
            if time.time() - lock.stat().st_mtime > STALE_LOCK_S:
                lock.unlink()
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except OSError:  # built by another process right now, or nowhere writable: run without
        return False
    os.close(fd)
    subprocess.Popen(
        [sys.executable, "-m", "launch_scripts.drive.ahead_build", str(lock)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # outlives a short simulation, and no terminal signal reaches it
    )
    return True


def main(argv: list[str]) -> int:
    """Build (at low priority), then remove the lock ``argv[0]`` taken by the starting process.
    A build that fails (no C compiler, say) leaves the lock: no process starts another until it
    is stale."""
    os.nice(10)
    try:
        _ahead.build()
    except _ahead.AheadUnavailable as exc:  # found only now: no process tries it again
        record_unavailable(str(exc))
    if argv:
        Path(argv[0]).unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
