"""Settings of the project's own suite, for every test module."""

from __future__ import annotations

from hypothesis import HealthCheck, settings

# No test asserts on wall-clock time, Hypothesis's own checks included: its per-example deadline
# and its "input generation is slow" health check failed property tests on a loaded machine
# (load 25 on 2 cores: 6 inputs in 1.1 s) that pass in any number of examples.
settings.register_profile("meetmarket", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("meetmarket")
