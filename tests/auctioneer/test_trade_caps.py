"""Capped trade quotes make exactly the moves of full quotes.

- :func:`auctioneer.trade_caps.short_floors` passing means :func:`choose_moves` on the cut quotes
  (every quote a robot left out at or above its floor) makes the moves of the full quotes, with
  and without swaps, the move screen on and off; a floor at or below the makespan can change
  them, and is caught;
- :class:`agents.insertion_bound.MakespanBound` is below every insertion's makespan;
- message by message: the call's cap, the floors refused, a short cap (no move, asked again,
  uncapped from then on);
- in the simulator, on random instances (visit-only and mixed, both objectives, with and without
  team trades), capped calls give the results document, trade rounds and moves of uncapped ones
  while pricing fewer quotes; and a bound raised by a few seconds (a dishonest one) does not.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any
from unittest import mock

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from agents import insertion_bound, swap_screen
from agents.insertion_bound import MakespanBound
from agents.routes import Geometry
from agents.schedule import Schedule, single_job
from auctioneer import trading
from auctioneer.trade_caps import insert_cap, short_floors, values_after
from launch_scripts.drive.sim import SimResult
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from protocol.messages import SwapPrice, TradePrice
from tests.support.auctioneer import logs, refusals, sends
from tests.support.market_runs import run_shuffled, visit_only
from tests.support.strategies import TRADE_ROBOTS, TRADE_VALUES, trade_quotes
from tests.support.trading import market_with_a_bad_allocation, quote

# --------------------------------------------------------------------------- the cut


@st.composite
def capped_rounds(draw: st.DrawFn) -> dict[str, Any]:
    """A round's full quotes, each robot's floor (or none), and the quotes it left out: some of
    those at or above its floor."""
    values, release, insert, holders = draw(trade_quotes())
    insert = {k: q for k, q in insert.items() if k[0] != holders[k[1]]}
    swap = {}
    if draw(st.booleans()):
        for give, seller in holders.items():
            for take, buyer in holders.items():
                if buyer != seller and draw(st.booleans()):
                    swap[(seller, give, take)] = SwapPrice(
                        give=give, take=take, value=draw(TRADE_VALUES), start_time=0.0, finish_time=1.0
                    )
    floors = {r: draw(TRADE_VALUES) for r in TRADE_ROBOTS if draw(st.booleans())}
    left = st.booleans()
    cut_insert = {
        k: q for k, q in insert.items() if not (k[0] in floors and q.value >= floors[k[0]] and draw(left))
    }
    cut_swap = {
        k: q for k, q in swap.items() if not (k[0] in floors and q.value >= floors[k[0]] and draw(left))
    }
    return {
        "values": values,
        "release": release,
        "insert": insert,
        "swap": swap,
        "cut_insert": cut_insert,
        "cut_swap": cut_swap,
        "holders": holders,
        "floors": floors,
        "objective": draw(st.sampled_from(["makespan", "total-time"])),
        "baseline": draw(st.sampled_from([0.0, 5.0, 30.0])),
        "threshold": draw(st.sampled_from([0.0, 1e-3, 1e-12])),
    }


def _moves(case: dict[str, Any], insert: str, swap: str) -> list[trading.Move]:
    return trading.choose_moves(
        case["values"],
        case["release"],
        case[insert],
        case["holders"],
        case["objective"],
        case["baseline"],
        case["threshold"],
        case[swap],
    )


@settings(max_examples=500)
@given(capped_rounds(), st.booleans())
def test_when_no_floor_is_short_the_cut_quotes_make_the_moves_of_the_full_ones(
    case: dict[str, Any], screen: bool
) -> None:
    short = short_floors(case["values"], case["floors"], case["objective"], case["baseline"])
    if case["objective"] == "total-time":
        assert short == sorted(case["floors"])  # no cap there: any floor is short
    if short:
        return
    with mock.patch.object(trading._MoveScreen, "min_robots", 0 if screen else 1000):
        assert _moves(case, "cut_insert", "cut_swap") == _moves(case, "insert", "swap")


def test_a_floor_at_the_makespan_is_short_and_could_hide_the_best_move() -> None:
    # r1 ends at 10 s holding t1 (1 s without it); r2 would end at 10 s with it: equal to the
    # makespan, yet the move lowers the sum, so it is made.  A floor of 10 s may hide that quote.
    case: dict[str, Any] = {
        "values": {"r1": 10.0, "r2": 3.0},
        "release": {("r1", "t1"): 1.0},
        "insert": {("r2", "t1"): TradePrice(task_id="t1", value=10.0, start_time=3.0, finish_time=10.0)},
        "cut_insert": {},
        "swap": {},
        "cut_swap": {},
        "holders": {"t1": "r1"},
        "objective": "makespan",
        "baseline": 0.0,
        "threshold": 1e-3,
    }
    assert [m.task_id for m in _moves(case, "insert", "swap")] == ["t1"]
    assert _moves(case, "cut_insert", "cut_swap") == []  # what an unchecked floor would do
    assert short_floors(case["values"], {"r2": 10.0}, "makespan", 0.0) == ["r2"]
    assert short_floors(case["values"], {"r2": 10.0 + 1e-9}, "makespan", 0.0) == []
    assert short_floors(case["values"], {"r2": 11.0}, "makespan", 11.0) == ["r2"]  # the baseline counts


def test_the_cap_is_the_largest_known_end_under_makespan_only() -> None:
    assert insert_cap("makespan", [3.0, 12.5, 7.0]) == 12.5
    assert insert_cap("total-time", [3.0, 12.5]) is None


def test_the_values_after_the_moves_are_their_quotes() -> None:
    price = TradePrice(task_id="t1", value=8.0, start_time=0.0, finish_time=8.0)
    moves = [trading.Move(task_id="t1", seller="r1", buyer="r2", quote=price)]
    assert values_after({"r1": 10.0, "r2": 3.0, "r3": 5.0}, {("r1", "t1"): 4.0}, moves) == {
        "r1": 4.0,
        "r2": 8.0,
        "r3": 5.0,
    }


# --------------------------------------------------------------------------- the robot's bound


@pytest.mark.parametrize("seed", [3, 11])
def test_the_straight_line_bound_is_below_every_insertions_makespan(seed: int) -> None:
    scenario = visit_only(seed, 3, 24)
    geometry = Geometry(scenario.world)
    tasks = [t.to_task() for t in scenario.tasks]
    checked = tight = 0
    for robot in scenario.robots:
        schedule = Schedule(geometry=geometry, speed=robot.speed, origin_position=tuple(robot.position))
        for step, task in enumerate(tasks):
            now = 0.7 * step  # legs depart as time goes on: fewer positions
            bound = MakespanBound(schedule, now)
            for other in tasks[step + 1 :]:
                job = single_job(other, robot.id, now + (step % 4))  # some wait for their start
                assert job is not None
                least = bound.of(job)
                makespan = schedule.best_insertion(job, "makespan", now).makespan
                assert least <= makespan
                checked += 1
                tight += least >= 0.95 * makespan
            if step % 2 == 0:  # the robot gains every other task, anywhere in its schedule
                job = single_job(task, robot.id, now)
                assert job is not None
                schedule.commit(schedule.best_insertion(job, "makespan", now))
    assert checked > 300 and tight > checked // 2  # and it is close enough to cut


# --------------------------------------------------------------------------- message by message


def test_a_trade_call_carries_the_cap_under_makespan_only() -> None:
    (call, *_) = sends(market_with_a_bad_allocation().history, "trade_call")
    assert call.message.insert_cap == 10.0  # r1's last award; r2 has none and is ready at 0 s
    (call, *_) = sends(market_with_a_bad_allocation(objective="total-time").history, "trade_call")
    assert call.message.insert_cap is None
    (call, *_) = sends(market_with_a_bad_allocation(trade_caps=False).history, "trade_call")
    assert call.message.insert_cap is None


def test_a_floor_not_above_the_cap_or_without_one_is_refused() -> None:
    m = market_with_a_bad_allocation()
    assert refusals(quote(m, "r2", "t1", 0.0, floor=10.0, insert={"v1": 5.0})) == ["floor_not_above_cap"]
    m = market_with_a_bad_allocation(trade_caps=False)
    assert refusals(quote(m, "r2", "t1", 0.0, floor=50.0, insert={"v1": 5.0})) == ["floor_not_above_cap"]


def test_floors_above_the_makespan_leave_the_moves_alone() -> None:
    m = market_with_a_bad_allocation()
    quote(m, "r1", "t1", 10.0, release={"v1": 6.0, "v2": 4.0})
    out = quote(m, "r2", "t1", 0.0, floor=10.5, insert={"v1": 5.0, "v2": 6.0})
    (release,) = sends(out, "release")
    assert release.message.task_id == "v2" and release.message.buyer == "r2"


def test_a_short_cap_makes_no_move_and_asks_again_uncapped() -> None:
    m = market_with_a_bad_allocation()
    # r1's schedule grew past what the auctioneer knew: the makespan is 12 s, above r2's floor
    quote(m, "r1", "t1", 12.0, release={"v1": 6.0, "v2": 4.0})
    out = quote(m, "r2", "t1", 0.0, floor=11.0, insert={"v1": 5.0, "v2": 6.0})
    assert sends(out, "release") == []
    (short,) = logs(out, "trade_cap_short")
    assert short.detail == {"trade": "t1", "robots": ["r2"]}
    calls = sends(out, "trade_call")
    assert [c.to for c in calls] == ["r2"] and calls[0].message.insert_cap is None
    out = quote(m, "r2", "t2", 0.0, insert={"v1": 5.0, "v2": 6.0})
    (release,) = sends(out, "release")
    assert release.message.task_id == "v2"


# --------------------------------------------------------------------------- in the simulator


def _trade_lines(result: SimResult) -> list[Any]:
    """Every trade round opened and cleared, with whom it asked and the moves it made."""
    events = ('"trade_open"', '"trade_cleared"', '"trade_closed"', '"trade_cap_short"')
    return [json.loads(line)["detail"] for line in result.log if any(e in line for e in events)]


def _quotes(result: SimResult) -> int:
    """Insert and swap quotes the robots sent."""
    count = 0
    for line in result.log:
        if '"kind":"trade_quote"' in line and '"type":"msg"' in line:
            msg = json.loads(line)["msg"]
            count += len(msg["insert"]) + len(msg["swap"])
    return count


def _same_market(scenario: Scenario) -> tuple[SimResult, SimResult]:
    reference = run_shuffled(scenario.with_market(trade_caps=False))
    assert reference.finished
    got = run_shuffled(scenario)
    assert got.results == reference.results
    assert _trade_lines(got) == _trade_lines(reference)
    return got, reference


@settings(max_examples=10, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    robots=st.integers(2, 6),
    tasks=st.integers(4, 24),
    objective=st.sampled_from(["makespan", "total-time"]),
)
@example(seed=2, robots=5, tasks=13, objective="makespan")  # string ruins once read capped quotes
def test_capped_quotes_give_the_market_of_full_ones_on_visits(
    seed: int, robots: int, tasks: int, objective: str
) -> None:
    got, reference = _same_market(visit_only(seed, robots, tasks, objective=objective))
    assert _quotes(got) <= _quotes(reference)


def _capped(result: SimResult) -> bool:
    """Whether a trade call carried a cap."""
    return any('"insert_cap":' in line and '"insert_cap":null' not in line for line in result.log)


@settings(max_examples=6, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    objective=st.sampled_from(["makespan", "total-time"]),
    team_trading=st.booleans(),
)
def test_capped_quotes_give_the_market_of_full_ones_with_team_tasks(
    seed: int, objective: str, team_trading: bool
) -> None:
    scenario = generate_scenario(seed, 3, 5).with_market(objective=objective, team_trading=team_trading)
    _same_market(scenario)


@pytest.mark.parametrize(
    ("seed", "tasks", "objective", "team_trading"),
    [
        (0, 10, "makespan", True),
        (0, 10, "makespan", False),
        (1, 5, "total-time", True),
        (1, 5, "total-time", False),
    ],
)
def test_capped_quotes_leave_quotes_out_with_team_tasks_and_keep_the_market(
    seed: int, tasks: int, objective: str, team_trading: bool
) -> None:
    # the random instances above need not cut anything; these do (makespan: 45 of 72 quotes
    # sent), so the comparison is not vacuous.  A bound raised by 10 s changes this market.
    scenario = generate_scenario(seed, 3, tasks).with_market(objective=objective, team_trading=team_trading)
    assert any(max(t.to_task().team_sizes()) > 1 for t in scenario.tasks)
    got, reference = _same_market(scenario)
    assert any('"team_trade_open"' in line for line in got.log) == team_trading
    if objective == "makespan":
        assert _capped(got) and _quotes(got) < _quotes(reference)
    else:
        assert not _capped(got) and _quotes(got) == _quotes(reference)  # no cap under total-time


def test_capped_quotes_price_fewer_quotes_and_no_cap_is_short() -> None:
    got, reference = _same_market(visit_only(5, 5, 30))
    assert _quotes(got) < 0.7 * _quotes(reference)
    assert _capped(got)
    assert not any('"trade_cap_short"' in line for line in got.log)


@contextmanager
def _bound_raised_by(seconds: float) -> Iterator[None]:
    honest, honest_estimates = insertion_bound.MakespanBound.of_task, insertion_bound.MakespanBound._estimates

    def of_task(self: MakespanBound, task: Any, not_before: float) -> float:
        return honest(self, task, not_before) + seconds

    def estimates(self: MakespanBound, tasks: Any, not_before: Any) -> Any:  # the screen's, of ``of_task``
        return honest_estimates(self, tasks, not_before) + seconds

    honest_swaps = swap_screen._estimates

    def swap_estimates(bounds: Any, jobs: Any) -> Any:  # the swap round's screen, of ``of_task``
        return honest_swaps(bounds, jobs) + seconds

    with (
        mock.patch.object(insertion_bound.MakespanBound, "of_task", of_task),
        mock.patch.object(insertion_bound.MakespanBound, "_estimates", estimates),
        mock.patch.object(swap_screen, "_estimates", swap_estimates),
    ):
        yield


def test_a_bound_raised_by_a_few_seconds_changes_the_market() -> None:
    # the same comparison the tests above make, with a dishonest bound: it must fail
    scenario = visit_only(5, 5, 30)
    reference = run_shuffled(scenario.with_market(trade_caps=False))
    with _bound_raised_by(3.0):
        got = run_shuffled(scenario)
    assert got.results != reference.results or _trade_lines(got) != _trade_lines(reference)
