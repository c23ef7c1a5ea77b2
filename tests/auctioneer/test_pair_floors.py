"""Pair floors give exactly the awards of pricing every pair.

- :func:`auctioneer.pair_floors.pair_floor_walk` awards the standing walk's bids when no floor is
  read before its end, and otherwise awards nothing and asks for every floor it read;
- in the simulator, on random mixed instances (both objectives, one or many awards per round,
  tasks released over time, a robot lost), pair floors on give the same awards in the same order
  and the same results document as pair floors off (all but the round count), every asked pair's
  bid is at or above its floor, and they ask fewer pair questions;
- a floor that is not a lower bound (5 s too high) changes some market: the check can fail.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.pair_quotes import PairQuotes
from agents.robot import RobotAgent
from auctioneer.bid_book import standing_awards
from auctioneer.clearing import Candidate
from auctioneer.config import MarketConfig
from auctioneer.pair_floors import StandingPairFloor, pair_floor_walk
from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario

# --------------------------------------------------------------------------- the walk


def _c(task: str, robots: tuple[str, ...], price: float) -> Candidate:
    return Candidate(task_id=task, robots=robots, price=price)


def _f(task: str, inviter: str, partner: str, floor: float) -> StandingPairFloor:
    return StandingPairFloor(task, inviter, partner, floor, 0.0, "a1")


def test_floors_after_the_walks_end_leave_its_awards() -> None:
    exact = [_c("v1", ("r1",), 3.0), _c("v2", ("r2",), 4.0), _c("v3", ("r1",), 5.0)]
    # the walk stops at r1's second bid (5.0): a floor after it changes nothing
    winners, asked = pair_floor_walk(exact, [_f("b1", "r2", "r3", 5.5)], multi_award=True)
    assert winners == standing_awards(exact, "makespan", 0.0) and asked == []


def test_a_floor_before_the_walks_end_asks_for_it_and_awards_nothing() -> None:
    exact = [_c("v1", ("r1",), 3.0), _c("v2", ("r2",), 4.0), _c("v3", ("r1",), 5.0)]
    floor = _f("b1", "r2", "r3", 3.5)
    assert pair_floor_walk(exact, [floor], multi_award=True) == ([], [floor])


def test_a_floor_whose_task_the_walk_awarded_before_it_changes_nothing() -> None:
    exact = [_c("b1", ("r1",), 3.0), _c("v2", ("r2",), 4.0)]
    winners, asked = pair_floor_walk(exact, [_f("b1", "r2", "r3", 3.5)], multi_award=True)
    assert [w.task_id for w in winners] == ["b1", "v2"] and asked == []


def test_a_floor_equal_to_a_price_is_read_first_when_its_task_id_is_smaller() -> None:
    exact = [_c("v1", ("r1",), 3.0)]
    floor = _f("b1", "r2", "r3", 3.0)  # its bid at 3.0 would rank first ("b1" < "v1")
    assert pair_floor_walk(exact, [floor], multi_award=True) == ([], [floor])
    later = _f("w1", "r2", "r3", 3.0)
    assert pair_floor_walk(exact, [later], multi_award=False) == (exact, [])


def test_floors_read_as_bids_stop_the_walk_at_their_robots() -> None:
    # the first floor takes r2 and r3 as if it won: the second, of r3, stops the walk there
    first, second, third = _f("b1", "r2", "r3", 1.0), _f("b2", "r3", "r4", 2.0), _f("b3", "r4", "r5", 2.5)
    winners, asked = pair_floor_walk([_c("v1", ("r1",), 1.5)], [first, second, third], multi_award=True)
    assert winners == [] and asked == [first, second]


def test_pair_floors_need_standing_bids_and_sequential_clearing() -> None:
    assert MarketConfig().pair_floors_in_use
    assert not MarketConfig(clearing="regret").pair_floors_in_use
    assert not MarketConfig(standing_bids=False).pair_floors_in_use
    assert not MarketConfig(pair_floors=False).pair_floors_in_use
    with pytest.raises(ValueError, match="pair_floors = true needs"):
        MarketConfig(pair_floors=True, clearing="combinatorial")
    with pytest.raises(ValueError, match="pair_floors = true needs"):
        MarketConfig(pair_floors=True, standing_bids=False)


# --------------------------------------------------------------------------- in the simulator


def _awards(result: SimResult) -> list[Any]:
    """Every award, in the order the rounds made them."""
    return [
        award
        for line in result.log
        if '"round_cleared"' in line
        for award in json.loads(line)["detail"]["awards"]
    ]


def _but_rounds(result: SimResult) -> dict[str, Any]:
    return {k: v for k, v in result.results.items() if k != "rounds"}


def _asked_bids_are_above_their_floors(result: SimResult) -> int:
    """Check every pair bid that answered a call's ``price_pairs`` against the floor its inviter
    stated for it; how many there were."""
    floors: dict[tuple[str, frozenset[str]], float] = {}
    asked: dict[str, set[tuple[str, frozenset[str]]]] = {}
    checked = 0
    for line in result.log:
        if '"kind":"call_for_bids"' in line:
            call = json.loads(line)["msg"]
            asked[call["auction_id"]] = {(a["task_id"], frozenset(a["robots"])) for a in call["price_pairs"]}
        if '"kind":"bids"' not in line or '"to":"auctioneer"' not in line:
            continue
        frame = json.loads(line)["msg"]
        for bid in frame["bids"]:
            key = (bid["task_id"], frozenset(bid["plan"]["robots"]))
            if key in asked.get(frame["auction_id"], ()):
                assert bid["price"] >= floors[key], f"a bid below its floor: {bid}"
                checked += 1
        for pair_floor in frame["pair_floors"]:
            pair = frozenset((frame["sender"], pair_floor["partner"]))
            floors[(pair_floor["task_id"], pair)] = pair_floor["floor"]
    return checked


def _mixed(seed: int, robots: int, tasks: int, *, staged: bool, lost: bool, **market: Any) -> Scenario:
    """A generated mixed market (``staged``: tasks released at 0, 15 and 30 s; ``lost``: one
    robot fails at 20 s and its work goes back on the market)."""
    base = generate_scenario(seed, robots, tasks).with_market(**market)
    tasks_ = base.tasks
    if staged:
        tasks_ = tuple(t.model_copy(update={"release_at": 15.0 * (i % 3)}) for i, t in enumerate(tasks_))
    robots_ = base.robots
    if lost:
        robots_ = (robots_[0].model_copy(update={"fail_at": 20.0}), *robots_[1:])
    return dataclasses.replace(base, tasks=tasks_, robots=robots_)


@settings(max_examples=8, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    robots=st.integers(2, 5),
    tasks=st.integers(3, 10),
    objective=st.sampled_from(["makespan", "total-time"]),
    multi_award=st.booleans(),
    staged=st.booleans(),
    lost=st.booleans(),
)
def test_pair_floors_give_the_awards_and_results_of_pricing_every_pair(
    seed: int, robots: int, tasks: int, objective: str, multi_award: bool, staged: bool, lost: bool
) -> None:
    scenario = _mixed(
        seed, robots, tasks, staged=staged, lost=lost, objective=objective, multi_award=multi_award
    )
    reference = simulate(scenario.with_market(pair_floors=False))
    got = simulate(scenario.with_market(pair_floors=True))
    assert _awards(got) == _awards(reference)
    assert _but_rounds(got) == _but_rounds(reference)
    _asked_bids_are_above_their_floors(got)


def _questions(scenario: Scenario) -> tuple[SimResult, int]:
    """A run and the pair questions its robots priced (distinct, over every robot)."""
    asked = 0
    original = PairQuotes.quote

    def counting(self: PairQuotes, *args: Any) -> Any:
        nonlocal asked
        before = self.misses
        try:
            return original(self, *args)
        finally:
            asked += self.misses - before

    PairQuotes.quote = counting  # type: ignore[method-assign]
    try:
        return simulate(scenario), asked
    finally:
        PairQuotes.quote = original  # type: ignore[method-assign]


def test_pair_floors_ask_fewer_pair_questions() -> None:
    scenario = generate_scenario(4, 6, 16)
    reference, every = _questions(scenario.with_market(pair_floors=False))
    got, fewer = _questions(scenario.with_market(pair_floors=True))
    assert _awards(got) == _awards(reference)
    assert fewer < every / 2, (fewer, every)
    assert _asked_bids_are_above_their_floors(got) > 0, "no pair was ever asked for"


def test_a_floor_above_the_price_changes_the_market(monkeypatch: pytest.MonkeyPatch) -> None:
    # the mutation the tests above must catch: a "floor" 5 s above the pair's lower bound
    honest = RobotAgent._pair_floor

    def too_high(self: RobotAgent, *args: Any) -> tuple[float, float] | None:
        bound = honest(self, *args)
        return None if bound is None else (bound[0] + 5.0, bound[1])

    def changed(seed: int) -> bool:
        scenario = generate_scenario(seed, 4, 8)
        reference = _awards(simulate(scenario.with_market(pair_floors=False)))
        with monkeypatch.context() as patch:
            patch.setattr(RobotAgent, "_pair_floor", too_high)
            return _awards(simulate(scenario.with_market(pair_floors=True))) != reference

    # the same six markets as before, run one at a time until one changes (``any`` stops there):
    # the assertion is the same, and a market that changed needs no more company
    assert any(changed(seed) for seed in range(6)), (
        "a dishonest floor left every market as it was: the checks cannot fail"
    )
