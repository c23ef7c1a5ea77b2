"""Session-wide fixtures of the project's own suite."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

from tests.support.conformance_runs import Runs

# No test asserts on wall-clock time, Hypothesis's own checks included: its per-example deadline
# and its "input generation is slow" health check failed property tests on a loaded machine
# (load 25 on 2 cores: 6 inputs in 1.1 s) that pass in any number of examples.
settings.register_profile("meetmarket", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("meetmarket")


@pytest.fixture(scope="session", autouse=True)
def conformance_runs(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, worker_id: str
) -> Iterator[Runs | None]:
    """The ``meetmarket conformance`` runs, started with the session's first test when a selected
    test waits for one (it uses ``test_conformance.py``'s ``runs``; ``None`` otherwise): they spend
    minutes waiting on market timers, which the rest of the suite fills.  One directory for every
    xdist worker of the session (the base temp's parent is shared); the first worker here starts
    them."""
    if not any("runs" in getattr(item, "fixturenames", ()) for item in request.session.items):
        yield None
        return
    base = tmp_path_factory.getbasetemp()
    runs = Runs((base.parent if worker_id != "master" else base) / "conformance-runs")
    yield runs
    runs.stop()
