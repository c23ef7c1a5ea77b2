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


def pytest_configure(config: pytest.Config) -> None:
    """With ``PYTHONDONTWRITEBYTECODE`` set, every one of the suite's several hundred child
    processes compiled each module it imports from source again (about 0.15 CPU s each): give
    them, and the xdist workers, one private bytecode cache for the session instead
    (``PYTHONPYCACHEPREFIX``; nothing is written beside the sources), removed at the end, and
    fill it once in the background."""
    if hasattr(config, "workerinput"):  # an xdist worker: it inherited the controller's setting
        return
    if not os.environ.get("PYTHONDONTWRITEBYTECODE") or os.environ.get("PYTHONPYCACHEPREFIX"):
        return
    cache = tempfile.mkdtemp(prefix="mm-pyc-")
    del os.environ["PYTHONDONTWRITEBYTECODE"]
    os.environ["PYTHONPYCACHEPREFIX"] = cache
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    warm = subprocess.Popen(
        [sys.executable, "-c", f"import {WARM_IMPORTS}"],
        cwd=root,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )

    def clean_up() -> None:
        warm.wait()
        shutil.rmtree(cache, ignore_errors=True)

    config.add_cleanup(clean_up)
