"""Settings of the project's own suite, for every test module."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile

import pytest
from hypothesis import HealthCheck, settings

# No test asserts on wall-clock time, Hypothesis's own checks included: its per-example deadline
# and its "input generation is slow" health check failed property tests on a loaded machine
# (load 25 on 2 cores: 6 inputs in 1.1 s) that pass in any number of examples.
settings.register_profile("meetmarket", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("meetmarket")

WARM_IMPORTS = (
    "launch_scripts.cli, launch_scripts.commands.agent, launch_scripts.commands.auctioneer, "
    "launch_scripts.commands.hub, launch_scripts.commands.run, launch_scripts.commands.conformance, "
    "launch_scripts.runtime.live, launch_scripts.runtime.raw_peer, launch_scripts.drive.build, "
    "launch_scripts.swarm.launcher, agents.robot, auctioneer.auctioneer, tests.support.broken_agent"
)
"""What the suite's child processes (agents, auctioneers, hubs, raw peers) import."""
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _start_in_background(*args: str) -> subprocess.Popen[bytes]:
    """``python ARGS`` in the project's root, its output discarded."""
    return subprocess.Popen(
        [sys.executable, *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def pytest_configure(config: pytest.Config) -> None:
    """Set-up of the whole session, once, in the process that starts the xdist workers."""
    if hasattr(config, "workerinput"):  # an xdist worker: it inherited the controller's setting
        return
    _share_bytecode(config)
    if config.getoption("numprocesses", None):  # the whole suite, as CI runs it
        _compile_kernels(config)


def _compile_kernels(config: pytest.Config) -> None:
    """Fill numba's cache of the compiled kernels in the background while the workers collect
    (``tests/support/compiled_kernels.py``): after a clean install, each worker compiled them
    at its first box-push test (about 9 CPU s each) instead of loading them (about 1 CPU s)."""
    warm = _start_in_background("-m", "tests.support.compiled_kernels")

    def stop() -> None:  # long done in a whole-suite run; numba writes its cache atomically
        if warm.poll() is None:
            warm.terminate()
        warm.wait()

    config.add_cleanup(stop)


def _share_bytecode(config: pytest.Config) -> None:
    """With ``PYTHONDONTWRITEBYTECODE`` set, every one of the suite's several hundred child
    processes compiled each module it imports from source again (about 0.15 CPU s each): give
    them, and the xdist workers, one private bytecode cache for the session instead
    (``PYTHONPYCACHEPREFIX``; nothing is written beside the sources), removed at the end, and
    fill it once in the background."""
    if not os.environ.get("PYTHONDONTWRITEBYTECODE") or os.environ.get("PYTHONPYCACHEPREFIX"):
        return
    cache = tempfile.mkdtemp(prefix="mm-pyc-")
    del os.environ["PYTHONDONTWRITEBYTECODE"]
    os.environ["PYTHONPYCACHEPREFIX"] = cache
    warm = _start_in_background("-c", f"import {WARM_IMPORTS}")

    def clean_up() -> None:
        warm.wait()
        shutil.rmtree(cache, ignore_errors=True)

    config.add_cleanup(clean_up)
