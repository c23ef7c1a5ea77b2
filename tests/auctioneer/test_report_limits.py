"""The auctioneer's check that a reported route runs forward in time
(:func:`auctioneer.limits.first_step_back`), at its edges: a step back within the results'
tolerance is float noise the results accept, one beyond it is refused, wherever in the route
it comes."""

from __future__ import annotations

from auctioneer.limits import first_step_back
from auctioneer.results import TOLERANCE


def test_a_step_back_within_the_results_tolerance_is_noise() -> None:
    assert first_step_back([(0.0, 0.0, 0.0), (5.0, 1.0, 0.0), (5.0 - TOLERANCE / 2, 1.0, 0.0)]) is None
    assert first_step_back([(5.0, 1.0, 0.0), (5.0, 1.0, 0.0)]) is None  # a wait in place
    assert first_step_back([]) is None


def test_the_first_step_back_beyond_the_tolerance_is_named_wherever_it_comes() -> None:
    # after the route rose: compared with the time just before, not with the start
    route = [(0.0, 0.0, 0.0), (3.0, 1.0, 0.0), (7.0, 2.0, 0.0), (6.0, 2.0, 1.0), (2.0, 0.0, 0.0)]
    assert first_step_back(route) == (7.0, 6.0)
    assert first_step_back([(5.0, 1.0, 0.0), (5.0 - 2 * TOLERANCE, 1.0, 0.0)]) == (5.0, 5.0 - 2 * TOLERANCE)
