"""String ruins (:mod:`auctioneer.string_ruins`): which few held tasks the market recreates
together once no trade helps, from the last trade round's quotes only."""

from __future__ import annotations

from typing import Any

from auctioneer.string_ruins import IDLE_SHARE, MAX_BLOCK, leaves_idle, string_ruins
from protocol.messages import TradePrice


def _price(task: str, value: float, start: float) -> TradePrice:
    return TradePrice(task_id=task, value=value, start_time=start, finish_time=value)


# r1 (the makespan robot, 30 s) holds a (saves 12 s) and b (saves 4 s); r2 (20 s) holds c, d, e
# starting at 1, 5 and 9 s; r3 (10 s) holds f.  r2 quoted a and b; r3 quoted neither (left
# out above a cap).
VALUES = {"r1": 30.0, "r2": 20.0, "r3": 10.0}
RELEASE = {("r1", "a"): 18.0, ("r1", "b"): 26.0, ("r2", "c"): 15.0, ("r3", "f"): 2.0}
INSERT = {("r2", "a"): _price("a", 28.0, 4.0), ("r2", "b"): _price("b", 25.0, 12.0)}
ROUTES = {"r1": [(0.0, "a"), (8.0, "b")], "r2": [(1.0, "c"), (5.0, "d"), (9.0, "e")], "r3": [(0.0, "f")]}


def _ruins(**changes: Any) -> list[tuple[str, ...]]:
    args: dict[str, Any] = {
        "values": VALUES,
        "release": RELEASE,
        "insert": INSERT,
        "routes": ROUTES,
        "baseline": 0.0,
        "limit": 10,
        **changes,
    }
    return string_ruins(**args)


def test_the_largest_saving_first_quoted_robots_first_then_the_least_loaded() -> None:
    # a (saves 12 s) before b; for each, r2 (quoted) before r3 (not quoted); a route no longer
    # than MAX_BLOCK goes whole
    assert _ruins() == [("a", "c", "d", "e"), ("a", "f"), ("b", "c", "d", "e"), ("b", "f")]


def test_a_long_route_gives_the_block_of_at_most_max_block_tasks_from_the_quoted_place() -> None:
    long = [(float(i), f"t{i}") for i in range(MAX_BLOCK + 4)]
    insert = {("r2", "a"): _price("a", 28.0, 2.5)}  # between t2 and t3
    found = _ruins(routes={**ROUTES, "r2": long}, insert=insert, limit=1)
    assert found == [tuple(sorted(["a", *(f"t{i}" for i in range(3, 3 + MAX_BLOCK))]))]
    # with no quote (left out above a cap) the block is the route's tail
    found = _ruins(routes={**ROUTES, "r2": long}, insert={}, values={**VALUES, "r3": 25.0}, limit=1)
    assert found == [tuple(sorted(["a", *(f"t{i}" for i in range(4, 4 + MAX_BLOCK))]))]


def test_the_limit_cuts_the_list() -> None:
    assert _ruins(limit=2) == _ruins()[:2]
    assert _ruins(limit=0) == []


def test_none_where_no_trade_can_lower_the_makespan() -> None:
    assert _ruins(baseline=30.0) == []  # finished work sets the makespan
    assert _ruins(routes={k: v for k, v in ROUTES.items() if k != "r1"}) == []  # r1 holds nothing tradable
    assert _ruins(values={}) == []


def test_a_plan_leaves_robots_idle_when_a_fifth_of_them_at_least_two_are_below_the_fraction() -> None:
    two = {"r1": 30.0, "r2": 14.0, "r3": 10.0}
    assert leaves_idle(two, 0.5)  # r2 and r3 below 15 s
    assert not leaves_idle(two, 0.4)  # only r3 below 12 s
    assert not leaves_idle(VALUES, 0.5)  # only r3 (10 s of 30 s): one robot far from the work
    assert not leaves_idle({"r1": 30.0, "r2": 15.0, "r3": 15.0}, 0.5)  # not below
    assert not leaves_idle(two, 0.0)  # 0: never
    assert not leaves_idle({}, 0.5)
    # ten robots: two idle are a fifth; eleven: three are needed
    ten = {f"r{i}": 30.0 for i in range(8)} | {"a": 5.0, "b": 6.0}
    assert IDLE_SHARE == 5
    assert leaves_idle(ten, 0.5)
    assert not leaves_idle(ten | {"r9": 30.0}, 0.5)
    assert leaves_idle(ten | {"c": 7.0}, 0.5)


def test_a_quote_at_the_makespan_is_no_quote() -> None:
    """Only quotes below the makespan put a robot among the quoted ones, first (the quotes a
    capped round keeps): r3 (25 s) quoting a at exactly r1's 30 s stays behind the less loaded
    r2 (20 s), as with no quote; quoting it at 29 s it comes first."""
    values = {**VALUES, "r3": 25.0}
    unquoted = _ruins(values=values, insert={})
    assert unquoted[:2] == [("a", "c", "d", "e"), ("a", "f")]
    assert _ruins(values=values, insert={("r3", "a"): _price("a", 30.0, 0.5)}) == unquoted
    below = _ruins(values=values, insert={("r3", "a"): _price("a", 29.0, 0.5)})
    assert below[:2] == [("a", "f"), ("a", "c", "d", "e")]


def test_the_block_starts_at_the_task_the_quoted_insertion_displaces() -> None:
    """A task that starts exactly where the quote puts ``a`` is the one ``a`` takes the place
    of: the block starts there (tasks starting earlier stay)."""
    long = [(float(i), f"t{i}") for i in range(MAX_BLOCK + 4)]
    insert = {("r2", "a"): _price("a", 28.0, 3.0)}  # where t3 starts
    found = _ruins(routes={**ROUTES, "r2": long}, insert=insert, limit=1)
    assert found == [tuple(sorted(["a", *(f"t{i}" for i in range(3, 3 + MAX_BLOCK))]))]


def test_of_two_robots_at_the_makespan_the_smaller_id_is_the_makespan_robot() -> None:
    """Ties go to the smaller id: with r2 at r1's 30 s too the ruins are r1's (a and b, as
    without the tie); with r2 renamed r0 they are its own (d, its one releasable task) with
    the blocks of the others, the least loaded first (no quotes)."""
    assert _ruins(values={**VALUES, "r2": 30.0}) == [
        ("a", "c", "d", "e"),
        ("a", "f"),
        ("b", "c", "d", "e"),
        ("b", "f"),
    ]
    found = _ruins(
        values={"r1": 30.0, "r0": 30.0, "r3": 10.0},
        routes={"r1": ROUTES["r1"], "r0": ROUTES["r2"], "r3": ROUTES["r3"]},
        release={**RELEASE, ("r0", "d"): 20.0},
        insert={},
    )
    assert found == [("d", "f"), ("a", "b", "d")]
