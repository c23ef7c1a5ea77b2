"""The index of :func:`auctioneer.trading.choose_moves` (:mod:`auctioneer.move_index`) chooses
exactly the moves of the plain scan, which builds a trial for every candidate in every step: on
random rounds full of ties and near-ties, with swaps, under both objectives; and a mutated index
(its rounding margin of the wrong sign, or the candidates of the critical robot not bounded apart) chooses
differently on a round made for it."""

from __future__ import annotations

import typing
from typing import Any
from unittest import mock

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer import move_index, trading
from protocol.messages import Objective, SwapPrice, TradePrice

ROBOTS = ("r1", "r2", "r3", "r4", "r5", "r6")
TASKS = ("t1", "t2", "t3", "t4", "t5", "t6", "t7", "t8")
# few distinct values, and values a rounding apart: ties and near-ties are the hard cases
VALUES = st.one_of(
    st.sampled_from([0.0, 10.0, 10.0 + 1e-13, 10.001, 20.0, 20.0 - 1e-12, 30.0, 30.0 - 1e-12, 0.1 + 0.2]),
    st.floats(0.0, 40.0, allow_nan=False),
)


@st.composite
def rounds(draw: st.DrawFn) -> tuple[Any, ...]:
    values = {r: draw(VALUES) for r in ROBOTS}
    holders = {t: draw(st.sampled_from(ROBOTS)) for t in draw(st.sets(st.sampled_from(TASKS), min_size=1))}
    release = {(h, t): draw(VALUES) for t, h in holders.items() if draw(st.integers(0, 4)) > 0}
    insert = {
        (r, t): TradePrice(task_id=t, value=draw(VALUES), start_time=0.0, finish_time=1.0)
        for t in holders
        for r in ROBOTS
        if draw(st.integers(0, 3)) > 0
    }
    swap = {
        (holders[give], give, take): SwapPrice(
            give=give, take=take, value=draw(VALUES), start_time=0.0, finish_time=1.0
        )
        for give in holders
        for take in holders
        if holders[give] != holders[take] and draw(st.integers(0, 2)) == 0
    }
    objective = draw(st.sampled_from(["makespan", "total-time"]))
    baseline = draw(st.sampled_from([0.0, 5.0, 30.0]))
    threshold = draw(st.sampled_from([0.0, 1e-3, 1e-12]))
    return values, release, insert, holders, objective, baseline, threshold, swap


def scanned(case: tuple[Any, ...]) -> list[trading.Move]:
    """The plain scan: every candidate's trial built in every step (the screen off too)."""
    with mock.patch.object(trading._MoveScreen, "rules_out", return_value=False):
        return trading.choose_moves(*case, indexed=False)


def indexed(case: tuple[Any, ...]) -> list[trading.Move]:
    return trading.choose_moves(*case, indexed=True)


@settings(max_examples=600, deadline=None)
@given(rounds())
def test_the_index_chooses_the_moves_of_the_plain_scan(case: tuple[Any, ...]) -> None:
    assert indexed(case) == scanned(case)


def test_the_index_is_used_on_finite_values_and_makes_a_trade() -> None:
    # r1 holds the makespan; moving t1 to r2 lowers it, then r3's t2 to r4 lowers the sum
    values = {"r1": 30.0, "r2": 10.0, "r3": 20.0, "r4": 5.0}
    release = {("r1", "t1"): 15.0, ("r3", "t2"): 12.0}
    insert = {
        ("r2", "t1"): TradePrice(task_id="t1", value=25.0, start_time=0.0, finish_time=1.0),
        ("r4", "t2"): TradePrice(task_id="t2", value=9.0, start_time=0.0, finish_time=1.0),
    }
    case: tuple[Any, ...] = (values, release, insert, {"t1": "r1", "t2": "r3"}, "makespan", 0.0, 0.0, {})
    judged: list[tuple[str, ...]] = []
    real = move_index.MoveIndex.best

    def spy(self: move_index.MoveIndex[Any], *args: Any) -> Any:
        found = real(self, *args)
        if found is not None:
            judged.append(found[1][:2])
        return found

    with mock.patch.object(move_index.MoveIndex, "best", spy):
        moves = indexed(case)
    assert [(m.task_id, m.seller, m.buyer) for m in moves] == [("t1", "r1", "r2"), ("t2", "r3", "r4")]
    assert judged == [("t1", "r2"), ("t2", "r4")]
    assert moves == scanned(case)


def test_infinite_values_fall_back_to_the_scan() -> None:
    values = {"r1": 30.0, "r2": float("inf")}
    index: move_index.MoveIndex[None] = move_index.MoveIndex.of([], values, "makespan", 0.0, 0.0)
    assert not index.usable
    negative: move_index.MoveIndex[None] = move_index.MoveIndex.of([], {"r1": 1.0}, "makespan", 0.0, -1.0)
    assert not negative.usable


def test_no_robots_no_move() -> None:
    for objective in typing.get_args(Objective):
        index: move_index.MoveIndex[None] = move_index.MoveIndex.of([], {}, objective, 0.0, 0.0)
        assert index.best({}, (0.0, 0.0), (), lambda *args: None) is None


def _price(task_id: str, value: float) -> TradePrice:
    return TradePrice(task_id=task_id, value=value, start_time=0.0, finish_time=1.0)


# r2 gives t1 to r3, whose value grows by a hair less than r2's falls (r1 keeps the makespan):
# the sum falls by 1e-12, an improvement at threshold 0 under both objectives
A_ROUNDING = (
    {"r1": 30.0, "r2": 10.0, "r3": 10.0},
    {("r2", "t1"): 0.0},
    {("r3", "t1"): _price("t1", 20.0 - 1e-12)},
    {"t1": "r2"},
)
# r1 holds the makespan and gives t1 to r2: the makespan falls, the sum does not
THE_CRITICAL = (
    {"r1": 30.0, "r2": 10.0, "r3": 20.0},
    {("r1", "t1"): 15.0},
    {("r2", "t1"): _price("t1", 25.0)},
    {"t1": "r1"},
)


def test_a_margin_of_the_wrong_sign_is_caught() -> None:
    for objective in ("makespan", "total-time"):
        case: tuple[Any, ...] = (*A_ROUNDING, objective, 0.0, 0.0, {})
        assert [m.task_id for m in scanned(case)] == ["t1"] == [m.task_id for m in indexed(case)]
        with mock.patch.object(move_index.MoveIndex, "rounding", -1e-12):  # the bound above the estimate
            assert indexed(case) == []


def test_the_critical_robot_walked_with_the_others_is_caught() -> None:
    case: tuple[Any, ...] = (*THE_CRITICAL, "makespan", 0.0, 0.0, {})
    assert [m.buyer for m in scanned(case)] == ["r2"] == [m.buyer for m in indexed(case)]
    with mock.patch.object(move_index.MoveIndex, "_best_of_top", return_value=None):
        assert indexed(case) == []
