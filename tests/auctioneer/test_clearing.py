"""Winner determination against independent oracles: brute force for the MILP, a loop for SSI."""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Sequence

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer.clearing import (
    Candidate,
    clear,
    clear_combinatorial,
    clear_sequential,
    objective_after,
)

C = Candidate


def feasible(chosen: Sequence[Candidate]) -> bool:
    tasks = [c.task_id for c in chosen]
    robots = [r for c in chosen for r in c.robots]
    return len(set(tasks)) == len(tasks) and len(set(robots)) == len(robots)


def value(chosen: Sequence[Candidate], objective: str, current: float) -> tuple[float, ...]:
    """The lexicographic objective the MILP optimises (smaller is better)."""
    prices = [c.price for c in chosen]
    if objective == "makespan":
        return (-len(chosen), max([current, *prices]), sum(prices))
    return (-len(chosen), sum(prices))


def brute_force(pool: Sequence[Candidate], objective: str, current: float) -> tuple[float, ...]:
    best: tuple[float, ...] | None = None
    for size in range(len(pool) + 1):
        for subset in itertools.combinations(pool, size):
            if feasible(subset):
                v = value(subset, objective, current)
                best = v if best is None or v < best else best
    assert best is not None
    return best


def close(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return len(a) == len(b) and all(
        math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-6) for x, y in zip(a, b, strict=True)
    )


ROBOTS = ["r1", "r2", "r3", "r4"]
TASKS = ["t1", "t2", "t3", "t4"]


@st.composite
def instances(draw: st.DrawFn, pairs: bool = True) -> list[Candidate]:
    """Up to 9 candidates over 4 tasks and 4 robots, unique per (task, team); prices with ties."""
    teams = [(r,) for r in ROBOTS] + (list(itertools.combinations(ROBOTS, 2)) if pairs else [])
    keys = draw(st.lists(st.tuples(st.sampled_from(TASKS), st.sampled_from(teams)), max_size=9, unique=True))
    price = st.one_of(
        st.integers(0, 6).map(float),
        st.floats(min_value=0.0, max_value=50.0, allow_nan=False, allow_infinity=False),
    )
    pool = []
    for task, team in keys:
        robots = team if len(team) == 1 or not draw(st.booleans()) else (team[1], team[0])
        pool.append(C(task_id=task, robots=robots, price=draw(price)))
    return pool


@settings(max_examples=120, deadline=None)
@given(
    pool=st.one_of(instances(), instances(pairs=False)),
    objective=st.sampled_from(["makespan", "total-time"]),
    current=st.sampled_from([0.0, 3.0, 10.0]),
)
def test_combinatorial_is_optimal_against_brute_force(
    pool: list[Candidate], objective: str, current: float
) -> None:
    chosen = clear_combinatorial(pool, objective, current)  # type: ignore[arg-type]
    assert feasible(chosen)
    assert all(c in pool for c in chosen)
    assert close(value(chosen, objective, current), brute_force(pool, objective, current))


@settings(max_examples=40, deadline=None)
@given(pool=instances(), objective=st.sampled_from(["makespan", "total-time"]), seed=st.integers(0, 1000))
def test_combinatorial_ignores_the_order_of_bids(pool: list[Candidate], objective: str, seed: int) -> None:
    shuffled = list(pool)
    random.Random(seed).shuffle(shuffled)
    assert clear_combinatorial(pool, objective, 0.0) == clear_combinatorial(shuffled, objective, 0.0)  # type: ignore[arg-type]


def ssi_oracle(pool: Sequence[Candidate], objective: str, current: float) -> Candidate | None:
    """SSI written out directly: team objective after each award, then the tie-breaks."""
    best: Candidate | None = None
    best_key: tuple[float, float, str, tuple[str, ...]] | None = None
    for c in pool:
        if objective == "makespan":
            after = current if c.price <= current else c.price
        else:
            after = current + c.price
        key = (after, c.price, c.task_id, tuple(sorted(c.robots)))
        if best_key is None or key < best_key:
            best, best_key = c, key
    return best


@settings(max_examples=120, deadline=None)
@given(
    pool=instances(),
    objective=st.sampled_from(["makespan", "total-time"]),
    current=st.sampled_from([0.0, 3.0, 10.0]),
)
def test_sequential_matches_a_direct_reimplementation(
    pool: list[Candidate], objective: str, current: float
) -> None:
    expected = ssi_oracle(pool, objective, current)
    assert clear_sequential(pool, objective, current) == ([] if expected is None else [expected])  # type: ignore[arg-type]


# --------------------------------------------------------------------------- hand-checked


HAND = [
    # r1 is cheap for both visits; the pair (r2, r3) can push; r3 could visit t2 expensively
    C(task_id="t1", robots=("r1",), price=4.0),
    C(task_id="t2", robots=("r1",), price=5.0),
    C(task_id="t2", robots=("r3",), price=9.0),
    C(task_id="t3", robots=("r2", "r3"), price=7.0),
    C(task_id="t3", robots=("r2",), price=12.0),
]


def test_sequential_awards_the_smallest_makespan_first() -> None:
    assert clear_sequential(HAND, "makespan", 0.0) == [HAND[0]]


def test_sequential_breaks_makespan_ties_by_price() -> None:
    # with a team makespan of 10 already, t1 (4), t2 (5) and t3 (7) all leave it at 10: cheapest wins
    assert clear_sequential(HAND, "makespan", 10.0) == [HAND[0]]
    tie = [C(task_id="b", robots=("r2",), price=4.0), C(task_id="a", robots=("r9",), price=4.0)]
    assert clear_sequential(tie, "makespan", 0.0) == [tie[1]]  # then task id


def test_sequential_breaks_full_ties_by_robot_ids() -> None:
    tie = [C(task_id="a", robots=("r2",), price=4.0), C(task_id="a", robots=("r1",), price=4.0)]
    assert clear_sequential(tie, "total-time", 0.0) == [tie[1]]


def test_combinatorial_makespan_hand_checked() -> None:
    # 3 tasks need r1 (t1), r3 (t2, 9) and r2 alone (t3, 12): makespan 12, sum 25;
    # or r1 on t2 (5) and the pair on t3 (7): only 2 tasks.  Three tasks win: maximise count first.
    chosen = clear_combinatorial(HAND, "makespan", 0.0)
    assert chosen == [HAND[0], HAND[2], HAND[4]]


def test_combinatorial_makespan_prefers_the_smaller_makespan_then_the_sum() -> None:
    pool = [
        C(task_id="t1", robots=("r1",), price=6.0),
        C(task_id="t1", robots=("r2",), price=2.0),
        C(task_id="t2", robots=("r1",), price=3.0),
        C(task_id="t2", robots=("r2",), price=5.0),
    ]
    # {t1:r2 (2), t2:r1 (3)}: makespan 3 beats {t1:r1 (6), t2:r2 (5)}: makespan 6
    assert clear_combinatorial(pool, "makespan", 0.0) == [pool[1], pool[2]]
    # when the team makespan is already 10 both pairs leave it at 10: the smaller sum (5) wins
    assert clear_combinatorial(pool, "makespan", 10.0) == [pool[1], pool[2]]


def test_combinatorial_makespan_minimises_the_max_before_the_sum() -> None:
    pool = [
        C(task_id="t1", robots=("r1",), price=1.0),
        C(task_id="t1", robots=("r2",), price=5.0),
        C(task_id="t2", robots=("r1",), price=6.0),
        C(task_id="t2", robots=("r2",), price=4.0),
    ]
    # {t1:r1, t2:r2}: max 4, sum 5 ;  {t1:r2, t2:r1}: max 6, sum 11
    assert clear_combinatorial(pool, "makespan", 0.0) == [pool[0], pool[3]]
    spread = [
        C(task_id="t1", robots=("r1",), price=1.0),
        C(task_id="t1", robots=("r2",), price=3.0),
        C(task_id="t2", robots=("r1",), price=3.0),
        C(task_id="t2", robots=("r2",), price=3.5),
    ]
    # {t1:r1 (1), t2:r2 (3.5)}: max 3.5, sum 4.5 ; {t1:r2 (3), t2:r1 (3)}: max 3, sum 6 -> max first
    assert clear_combinatorial(spread, "makespan", 0.0) == [spread[1], spread[2]]
    assert clear_combinatorial(spread, "total-time", 0.0) == [spread[0], spread[3]]


def test_combinatorial_total_time_hand_checked() -> None:
    assert clear_combinatorial(HAND, "total-time", 0.0) == [HAND[0], HAND[2], HAND[4]]
    two = [c for c in HAND if c is not HAND[4]]  # without r2's solo push: t1, t3 pair, and t2 lost
    # either {t1:r1, t3:(r2,r3)} = 11, {t2:r1, t3:pair} = 12, {t1:r1, t2:r3} = 13: two tasks, 11 wins
    assert clear_combinatorial(two, "total-time", 0.0) == [HAND[0], HAND[3]]


def test_a_robot_appears_in_one_award_per_round() -> None:
    pool = [C(task_id="t1", robots=("r1", "r2"), price=1.0), C(task_id="t2", robots=("r2",), price=1.0)]
    assert len(clear_combinatorial(pool, "total-time", 0.0)) == 1


def test_nothing_to_clear() -> None:
    for rule in ("sequential", "combinatorial"):
        assert clear([], "makespan", rule, 0.0) == []  # type: ignore[arg-type]


def test_dispatch() -> None:
    assert clear(HAND, "makespan", "sequential", 0.0) == clear_sequential(HAND, "makespan", 0.0)
    assert clear(HAND, "makespan", "combinatorial", 0.0) == clear_combinatorial(HAND, "makespan", 0.0)


def test_objective_after() -> None:
    assert objective_after("makespan", 5.0, [3.0, 7.0]) == 7.0
    assert objective_after("makespan", 5.0, []) == 5.0
    assert objective_after("total-time", 5.0, [3.0, 7.0]) == 15.0


@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_combinatorial_scales_to_a_realistic_round(objective: str) -> None:
    """20 robots x 15 tasks, singles and pairs (375 candidates): every task placed, and never
    worse than a greedy packing (a feasible solution, so an upper bound on the optimum)."""
    rng = random.Random(3)
    robots = [f"r{i}" for i in range(20)]
    pool = [C(task_id=f"t{t}", robots=(r,), price=rng.uniform(1, 30)) for t in range(15) for r in robots]
    pool += [
        C(task_id=f"t{t}", robots=tuple(rng.sample(robots, 2)), price=rng.uniform(1, 20))
        for t in range(15)
        for _ in range(5)
    ]
    chosen = clear_combinatorial(pool, objective, 0.0)  # type: ignore[arg-type]
    assert feasible(chosen) and len(chosen) == 15
    assert value(chosen, objective, 0.0) <= value(_greedy_packing(pool, objective), objective, 0.0)


def _greedy_packing(pool: Sequence[Candidate], objective: str) -> list[Candidate]:
    chosen: list[Candidate] = []
    for c in sorted(pool, key=lambda c: c.price):
        if feasible([*chosen, c]):
            chosen.append(c)
    return chosen
