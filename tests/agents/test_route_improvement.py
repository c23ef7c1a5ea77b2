"""Route improvement's early stop: an order's cost is summed only until it is certainly above
the bound, and the orders chosen are those of summing every order out.

The tails are random numbers (departure floors, durations, a start that may be before 0 s), not
geometry: the search sees nothing else.  Ties are made on purpose (durations drawn from a few
values), since the first order of least cost must win as it did.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

from hypothesis import given, settings
from hypothesis import strategies as st

from agents import route_improvement
from agents.route_improvement import _best_permutation, _local_search, _Tail
from protocol.messages import Objective

OBJECTIVES: tuple[Objective, ...] = ("makespan", "total-time")


def _tail(t0: float, first: list[float], after: list[list[float]], not_before: list[float]) -> _Tail:
    tail = _Tail.__new__(_Tail)  # the numbers alone: no schedule, no geometry
    tail.jobs = []
    tail.t0, tail.first, tail.after, tail.not_before = t0, first, after, not_before
    return tail


durations = st.sampled_from([0.0, 0.5, 1.0, 1.0, 2.5, 3.0, 7.25, 1e-10])


@st.composite
def tails(draw: st.DrawFn, max_legs: int = 8) -> _Tail:
    n = draw(st.integers(2, max_legs))
    t0 = draw(st.sampled_from([-5.0, 0.0, 3.0, 10.0]))
    first = draw(st.lists(durations, min_size=n, max_size=n))
    after = [draw(st.lists(durations, min_size=n, max_size=n)) for _ in range(n)]
    not_before = draw(st.lists(st.sampled_from([-3.0, 0.0, 2.0, 6.0, 12.0]), min_size=n, max_size=n))
    return _tail(t0, first, after, not_before)


@settings(max_examples=300)
@given(
    tail=tails(),
    objective=st.sampled_from(OBJECTIVES),
    limit=st.sampled_from([-2.0, 0.0, 4.0, 9.0, 20.0, 1e9]),
)
def test_a_stopped_sum_is_certainly_above_the_limit_and_a_finished_one_is_the_cost(
    tail: _Tail, objective: Objective, limit: float
) -> None:
    for order in itertools.islice(itertools.permutations(range(len(tail.first))), 50):
        cost = tail.cost(order, objective)
        within = tail.cost_within(order, objective, limit)
        if within is None:
            assert cost[0] > limit, (order, cost, limit)
        else:
            assert within == cost


@settings(max_examples=200)
@given(tail=tails(max_legs=5), objective=st.sampled_from(OBJECTIVES))
def test_the_exact_order_is_the_first_least_of_every_permutation(tail: _Tail, objective: Objective) -> None:
    identity = list(range(len(tail.first)))
    plain = min(itertools.permutations(identity), key=lambda o: tail.cost(o, objective))
    assert _best_permutation(tail, identity, objective) == list(plain)


def _moves(order: list[int]) -> Iterator[list[int]]:
    """Every candidate of one pass, in the search's order: or-opt moves, then 2-opt reversals."""
    n = len(order)
    for length in (1, 2, 3):
        for i in range(n - length + 1):
            run = order[i : i + length]
            rest = order[:i] + order[i + length :]
            yield from (rest[:k] + run + rest[k:] for k in range(len(rest) + 1) if k != i)
    for i in range(n - 1):
        yield from (order[:i] + order[i:k][::-1] + order[k:] for k in range(i + 2, n + 1))


def _plain_local_search(tail: _Tail, order: list[int], objective: Objective) -> list[int]:
    """The local search as first written: every candidate built and summed out in full, the
    first better one of each pass taken."""
    best = tail.cost(order, objective)
    for _ in range(route_improvement._MAX_PASSES):
        for candidate in _moves(order):
            cost = tail.cost(candidate, objective)
            if route_improvement._better(cost, best):
                order, best = candidate, cost
                break
        else:
            return order
    return order


@settings(max_examples=300)
@given(tail=tails(max_legs=10), objective=st.sampled_from(OBJECTIVES))
def test_the_local_search_moves_as_it_does_summing_every_order_out(tail: _Tail, objective: Objective) -> None:
    identity = list(range(len(tail.first)))
    assert _local_search(tail, identity, objective) == _plain_local_search(tail, identity, objective)


@settings(max_examples=300)
@given(
    tail=tails(),
    objective=st.sampled_from(OBJECTIVES),
    limit=st.sampled_from([-2.0, 0.0, 4.0, 9.0, 20.0, 1e9]),
    cut=st.integers(0, 8),
)
def test_a_prefix_summed_once_and_extended_is_the_order_summed_whole(
    tail: _Tail, objective: Objective, limit: float, cut: int
) -> None:
    makespan = objective == "makespan"
    for order in itertools.islice(itertools.permutations(range(len(tail.first))), 50):
        whole = tail.cost_within(order, objective, limit)
        head = tail.extend((tail.t0, 0.0, -1), order[:cut], makespan, limit)
        state = None if head is None else tail.extend(head, order[cut:], makespan, limit)
        if state is None:
            assert whole is None, (order, cut, limit)
        else:
            t, total, last = state
            assert last == order[-1]
            assert whole == ((t, total) if makespan else (total, t))


def test_a_sum_that_falls_while_the_clock_is_before_zero_is_not_stopped() -> None:
    # total time: [1, 0] is summed -2.5 after its first job, above identity's -3, but its clock
    # is still before 0 s, so the sum may fall: it ends at -5 and is the better order
    tail = _tail(-5.0, [0.0, 0.5], [[0.0, 3.0], [0.0, 0.0]], [-3.0, -3.0])
    assert tail.cost([1, 0], "total-time") < tail.cost([0, 1], "total-time")
    assert _best_permutation(tail, [0, 1], "total-time") == [1, 0]
