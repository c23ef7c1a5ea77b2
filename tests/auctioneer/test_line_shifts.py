"""Line shifts (:mod:`auctioneer.line_shifts`): work moved a block at a time along a line of
neighbouring robots from the makespan robot to an idle one, from the standing quotes only."""

from __future__ import annotations

from typing import Any

from auctioneer.line_shifts import line_shifts
from protocol.messages import TradePrice


def _price(task: str, value: float) -> TradePrice:
    return TradePrice(task_id=task, value=value, start_time=0.0, finish_time=value)


# r1 (the makespan robot, 30 s) holds a, b; r2 (20 s) holds c, d, e; r3 (5 s, idle: below 0.55
# of the makespan) holds f; r4 (18 s) holds g.  What each insert quote adds: r2 +8 s for a,
# +9 s for b; r3 +3 s for c, +4 s for d, +7 s for e; r4 +11 s for a (and nothing it could pass on).
VALUES = {"r1": 30.0, "r2": 20.0, "r3": 5.0, "r4": 18.0}
ROUTES = {
    "r1": [(0.0, "a"), (8.0, "b")],
    "r2": [(1.0, "c"), (5.0, "d"), (9.0, "e")],
    "r3": [(0.0, "f")],
    "r4": [(0.0, "g")],
}
INSERT = {
    ("r2", "a"): _price("a", 28.0),
    ("r2", "b"): _price("b", 29.0),
    ("r3", "c"): _price("c", 8.0),
    ("r3", "d"): _price("d", 9.0),
    ("r3", "e"): _price("e", 12.0),
    ("r4", "a"): _price("a", 29.0),
}


def _shifts(**changes: Any) -> list[tuple[tuple[str, tuple[str, ...]], ...]]:
    args: dict[str, Any] = {
        "values": VALUES,
        "insert": INSERT,
        "routes": ROUTES,
        "baseline": 0.0,
        "fraction": 0.55,
        "limit": 10,
        **changes,
    }
    return line_shifts(**args)


def test_the_cheapest_line_to_the_idle_robot_moves_a_block_per_link_far_end_first() -> None:
    # r1 -> r2 -> r3 (8 + 3 s added); r4 is no idle robot, so no line ends there
    assert _shifts() == [
        (("c", ("r3",)), ("d", ("r3",)), ("a", ("r2",)), ("b", ("r2",))),
        (("c", ("r3",)), ("d", ("r3",)), ("e", ("r3",)), ("a", ("r2",)), ("b", ("r2",))),
    ]


def test_the_limit_cuts_the_list() -> None:
    assert len(_shifts(limit=1)) == 1
    assert _shifts(limit=0) == []


def test_none_without_an_idle_robot_or_a_priced_link() -> None:
    assert _shifts(fraction=0.0) == []
    assert _shifts(fraction=0.1) == []  # r3 at 5 s is not below 3 s
    # without r3's quotes r2 has no link on: no line reaches an idle robot
    unlinked = {k: v for k, v in INSERT.items() if k[0] != "r3"}
    assert _shifts(insert=unlinked) == []


def test_none_where_finished_work_sets_the_makespan() -> None:
    assert _shifts(baseline=30.0) == []
    assert _shifts(routes={**ROUTES, "r1": []}) == []


def test_a_direct_link_to_an_idle_robot_is_a_line_of_one_link() -> None:
    insert = {**INSERT, ("r3", "a"): _price("a", 9.0)}  # r3 takes a for +4 s: cheaper than via r2
    assert _shifts(insert=insert)[0] == (("a", ("r3",)),)
