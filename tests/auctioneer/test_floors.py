"""Bidding with floors gives exactly the market of full pricing.

- :func:`agents.floors.price_cheapest` states an honest floor: no task it did not price costs
  less, and it found ``k`` prices below it;
- :func:`auctioneer.floors.floor_cut` keeps the awards below every floor and names who deepens;
- in the simulator, on random visit-only instances (both objectives, one or many awards per
  round, pipelined or not, trading on), floors on give the same awards in the same order and the
  same results document as floors off (all but the round count), whatever order same-time
  messages arrive in; and they price fewer insertions.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.floors import PriceBounds, is_subsequence, price_cheapest, reach_bound
from agents.pricing import quote_single
from agents.routes import Geometry
from agents.schedule import Schedule
from auctioneer.clearing import Candidate
from auctioneer.config import DEFAULT_FLOORS, MarketConfig
from auctioneer.floors import floor_cut
from launch_scripts.drive.build import build_auctioneer, build_machines
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop, MemoryJournal, SimResult
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from tests.support.market_runs import run_shuffled, visit_only

# --------------------------------------------------------------------------- the robot's floor


@settings(max_examples=300, deadline=None)
@given(
    st.dictionaries(
        st.sampled_from([f"t{i}" for i in range(12)]),
        st.tuples(st.floats(0, 40).map(lambda x: round(x, 1)), st.floats(0, 10).map(lambda x: round(x, 1))),
    ),
    st.sets(st.sampled_from([f"t{i}" for i in range(12)])),
    st.integers(1, 6),
)
def test_a_floor_is_below_every_price_not_sent(
    tasks: dict[str, tuple[float, float]], no_bid: set[str], k: int
) -> None:
    # each task: (its price, how far its bound lies below it); some tasks cannot be bid for
    bounds = PriceBounds()
    for task_id, (price, slack) in tasks.items():
        if task_id not in no_bid and len(task_id) % 2:  # some tasks were never priced: bound 0
            bounds.record(task_id, max(0.0, price - slack))
    asked: list[str] = []

    def price(task_id: str) -> float | None:
        asked.append(task_id)
        return None if task_id in no_bid else tasks[task_id][0]

    got = price_cheapest(tasks, bounds, price, k)
    assert sorted(asked) == sorted(got.tried) and len(asked) == len(set(asked))
    assert got.prices == {t: tasks[t][0] for t in got.tried if t not in no_bid}
    rest = [tasks[t][0] for t in tasks if t not in got.tried and t not in no_bid]
    if got.floor is None:
        assert set(got.tried) == set(tasks)
    else:
        assert all(p >= got.floor for p in rest), "a floor above a price it did not send"
        assert sum(p < got.floor for p in got.prices.values()) >= k
    assert all(bounds.bound(t) == p for t, p in got.prices.items())


def test_bounds_are_forgotten_unless_the_schedule_only_gained_legs() -> None:
    assert is_subsequence(["a", "c"], ["a", "b", "c"])
    assert not is_subsequence(["c", "a"], ["a", "b", "c"])
    assert not is_subsequence(["a", "d"], ["a", "b", "c"])


@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_the_geometric_bound_is_below_every_price(objective: str) -> None:
    scenario = visit_only(3, 3, 18)
    geometry = Geometry(scenario.world)
    tasks = [t.to_task() for t in scenario.tasks]
    checked = 0
    for robot in scenario.robots:
        schedule = Schedule(geometry=geometry, speed=robot.speed, origin_position=tuple(robot.position))
        for step, task in enumerate(tasks):
            earliest = 0.5 * step
            for other in tasks[step:]:
                quote = quote_single(
                    schedule, other, robot.id, objective, now=earliest, earliest_start=earliest
                )  # type: ignore[arg-type]
                assert reach_bound(schedule, other, earliest, objective) <= quote.price  # type: ignore[arg-type]
                checked += 1
            if step % 3 == 0:  # the robot gains every third task
                first = quote_single(
                    schedule, task, robot.id, objective, now=earliest, earliest_start=earliest
                )  # type: ignore[arg-type]
                assert first.insertion is not None
                schedule.commit(first.insertion)
    assert checked > 100


# --------------------------------------------------------------------------- the cut


def _c(task: str, robot: str, price: float) -> Candidate:
    return Candidate(task_id=task, robots=(robot,), price=price)


def test_awards_below_every_floor_stand_and_the_first_a_floor_reaches_stops_the_walk() -> None:
    winners = [_c("a", "r1", 1.0), _c("b", "r2", 2.0), _c("c", "r3", 3.0)]
    assert floor_cut(winners, {"r4": 5.0}) == (winners, [])
    kept, deepen = floor_cut(winners, {"r4": 2.5, "r5": 2.9, "r6": 3.5, "r2": 0.5})
    # r2's floor (0.5) is below every award: its unpriced tasks could beat "a"; only it deepens
    assert kept == [] and deepen == ["r2"]
    kept, deepen = floor_cut(winners, {"r4": 2.5, "r5": 2.9, "r6": 3.5})
    assert kept == winners[:2] and deepen == ["r4", "r5"]


def test_a_floor_equal_to_a_price_stops_the_walk() -> None:
    # its unseen bid could tie the price and win on the task id
    assert floor_cut([_c("b", "r1", 2.0)], {"r2": 2.0}) == ([], ["r2"])


def test_a_round_with_floors_and_no_bid_asks_every_robot_with_a_floor() -> None:
    assert floor_cut([], {"r2": 7.0, "r1": 3.0}) == ([], ["r1", "r2"])


def test_a_winner_whose_own_floor_stops_the_walk_is_not_asked_to_deepen() -> None:
    winners = [_c("a", "r1", 1.0), _c("b", "r2", 2.0)]
    assert floor_cut(winners, {"r1": 1.5}) == (winners[:1], [])


def test_floors_need_standing_bids_and_sequential_clearing() -> None:
    with pytest.raises(ValueError, match="floors = 8 needs standing_bids = true"):
        MarketConfig(floors=8, standing_bids=False)
    with pytest.raises(ValueError, match="needs clearing = 'sequential', not 'regret'"):
        MarketConfig(floors=8, clearing="regret")
    with pytest.raises(ValueError, match="greater than or equal to 0"):
        MarketConfig(floors=-1)


def test_floors_are_on_by_default_only_where_they_apply() -> None:
    assert MarketConfig().floors is None and MarketConfig().floors_in_use == DEFAULT_FLOORS > 0
    # unset, another clearing or no standing bids is valid and simply goes without floors
    assert MarketConfig(clearing="combinatorial").floors_in_use == 0
    assert MarketConfig(clearing="regret").floors_in_use == 0
    assert MarketConfig(standing_bids=False).floors_in_use == 0
    assert MarketConfig(floors=0).floors_in_use == 0
    assert MarketConfig(floors=3).floors_in_use == 3


# --------------------------------------------------------------------------- in the simulator


def _awards(result: SimResult) -> list[Any]:
    """Every award, in the order the rounds made them."""
    return [
        award
        for line in result.log
        if '"round_cleared"' in line
        for award in json.loads(line)["detail"]["awards"]
    ]


def _quotes(result: SimResult) -> int:
    """Single-robot bids the robots priced and sent."""
    return sum(1 for line in result.log if '"event":"bid"' in line and '"who":"auctioneer"' not in line)


def _but_rounds(result: SimResult) -> dict[str, Any]:
    return {k: v for k, v in result.results.items() if k != "rounds"}


@settings(max_examples=14, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    robots=st.integers(2, 6),
    tasks=st.integers(3, 18),
    k=st.integers(1, 4),
    objective=st.sampled_from(["makespan", "total-time"]),
    multi_award=st.booleans(),
    pipeline=st.booleans(),
    shuffle=st.integers(0, 1000),
)
def test_floors_give_the_awards_and_results_of_full_pricing(
    seed: int,
    robots: int,
    tasks: int,
    k: int,
    objective: str,
    multi_award: bool,
    pipeline: bool,
    shuffle: int,
) -> None:
    options = {"objective": objective, "multi_award": multi_award, "pipeline_rounds": pipeline}
    scenario = visit_only(seed, robots, tasks, **options)
    reference = run_shuffled(scenario)
    assert reference.finished
    got = run_shuffled(scenario.with_market(floors=k))
    assert _awards(got) == _awards(reference)
    assert _but_rounds(got) == _but_rounds(reference)
    # another order of same-time messages: the same awards
    shuffled = run_shuffled(scenario.with_market(floors=k), shuffle=shuffle)
    assert _awards(shuffled) == _awards(reference)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_floors_leave_mixed_markets_alone_until_their_team_tasks_are_awarded(seed: int) -> None:
    """A mixed market whose visits come 20 s after its team tasks: every round open to a team
    task prices without floors, the visits' later rounds with them, and the awards are those of
    the market without floors."""
    base = generate_scenario(seed, 4, 8)
    team_tasks = {t.id for t in base.tasks if t.kind != "visit"}
    assert team_tasks and len(team_tasks) < len(base.tasks)
    tasks = tuple(t if t.id in team_tasks else t.model_copy(update={"release_at": 20.0}) for t in base.tasks)
    scenario = dataclasses.replace(base, tasks=tasks)
    reference = run_shuffled(scenario)
    got = run_shuffled(scenario.with_market(floors=2))
    assert _awards(got) == _awards(reference)
    assert _but_rounds(got) == _but_rounds(reference)
    opened = [json.loads(line)["detail"] for line in got.log if '"round_open"' in line]
    with_team = [d.get("floors", 0) for d in opened if team_tasks & set(d["tasks"])]
    singles_only = [d.get("floors", 0) for d in opened if not team_tasks & set(d["tasks"])]
    assert with_team and set(with_team) == {0}, with_team
    assert 2 in singles_only, singles_only


def test_floors_price_fewer_insertions() -> None:
    scenario = visit_only(7, 6, 30, trading=False)
    reference = run_shuffled(scenario)
    got = run_shuffled(scenario.with_market(floors=2))
    assert _awards(got) == _awards(reference)
    assert _quotes(got) < _quotes(reference)
    assert any('"deepen":["' in line for line in got.log), "no floor ever stopped a clearing"


def _staged(seed: int, *, fail_at: float | None) -> Scenario:
    """A visit-only market in three waves (tasks released at 0, 15 and 30 s), one robot lost at
    ``fail_at`` (its work goes back on the market), with floors of ``k = 2``."""
    base = visit_only(seed, 4, 15)
    tasks = tuple(t.model_copy(update={"release_at": 15.0 * (i % 3)}) for i, t in enumerate(base.tasks))
    robots = base.robots
    if fail_at is not None:
        robots = (robots[0].model_copy(update={"fail_at": fail_at}), *robots[1:])
    return dataclasses.replace(base, tasks=tasks, robots=robots)


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("fail_at", [None, 20.0])
def test_floors_give_the_same_market_over_releases_and_a_lost_robot(seed: int, fail_at: float | None) -> None:
    scenario = _staged(seed, fail_at=fail_at)
    reference = run_shuffled(scenario)
    assert reference.finished
    got = run_shuffled(scenario.with_market(floors=2))
    assert _awards(got) == _awards(reference)
    assert _but_rounds(got) == _but_rounds(reference)
    assert any('"floors":2' in line for line in got.log if '"round_open"' in line)


def test_a_journal_replayed_with_floors_rebuilds_the_same_market() -> None:
    # a restarted auctioneer replays its journal (the calls, bids and floors it took in)
    scenario = _staged(3, fail_at=None).with_market(floors=2)
    built = build_machines(scenario)
    built.auctioneer.journal = True
    loop = EventLoop({AUCTIONEER_ID: built.auctioneer, **built.robots}, journal=MemoryJournal())
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    assert loop.run(until=lambda: built.auctioneer.finished, horizon=scenario.sim.horizon)
    assert loop.journal is not None
    copy = build_auctioneer(scenario)
    copy.replay(loop.journal.records)
    assert copy.results() == built.auctioneer.results()
    assert copy._msg_count == built.auctioneer._msg_count
    assert any('"floors":2' in line for line in loop.log if '"round_open"' in line)
