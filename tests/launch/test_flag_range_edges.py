"""The live flags' ranges README.md documents (``launch_scripts/runtime/flag_ranges.py``), pinned
at their edges: the documented value is accepted and the next one refused, naming the flag.  The
command-line tests (``test_held_out_flags.py``) take values far outside, which a loosened range
still refuses; the numbers here are written out, not read from the module's constants."""

from __future__ import annotations

import pytest

from launch_scripts.runtime.flag_ranges import lease_problem, seconds_problem, time_scale_problem


@pytest.mark.parametrize(("inside", "outside"), [(1e-3, 9.99e-4), (1e6, 1.000001e6)])
def test_time_scale_edges(inside: float, outside: float) -> None:
    assert time_scale_problem("--time-scale", inside) is None
    problem = time_scale_problem("--time-scale", outside)
    assert problem is not None and problem.startswith("--time-scale ") and f"{outside:g}" in problem


@pytest.mark.parametrize(("inside", "outside"), [(100, 99), (3_600_000, 3_600_001)])
def test_lease_edges(inside: int, outside: int) -> None:
    assert lease_problem("--lease-ms", inside) is None
    problem = lease_problem("--lease-ms", outside)
    assert problem is not None and problem.startswith("--lease-ms ") and problem.endswith(f"got {outside}")


def test_a_wait_is_a_positive_number_of_seconds_up_to_1e6_and_wait_robots_may_be_0() -> None:
    for value in (1e-9, 1e6):
        assert seconds_problem("--timeout", value) is None
    for value in (0.0, 1.000001e6):
        problem = seconds_problem("--timeout", value)
        assert problem is not None and problem.startswith("--timeout ")
    assert seconds_problem("--wait-robots", 0.0, zero=True) is None
    assert seconds_problem("--wait-robots", -1e-9, zero=True) is not None
    assert seconds_problem("--timeout", None) is None  # the flag's default
