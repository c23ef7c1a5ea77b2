"""Recreations in the simulator (``recreate``, on by default in small markets): the market
recreates every held, unstarted task through hypothetical re-auctions and makes the best
recreation only if it improves the team objective — the compound move (a push given to one
robot so that another pair meets earlier) that no single trade or re-auction makes.  No task
is lost, doubled or moved once started; routes stay physically valid; the end is never worse
than without; logs are byte-identical."""

from __future__ import annotations

import json
from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.evaluation.offline import exhaustive_optimum
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from tests.support.sim_check import route_problems


def mixed(seed: int, robots: int = 3, tasks: int = 5) -> Scenario:
    """The instances of ``bench.market --sizes 3x5-mixed`` (13 obstacles)."""
    return generate_scenario(seed, robots, tasks, obstacles=13)


def check_sound(scenario: Scenario, result: SimResult) -> None:
    """Every task done by exactly one team, none moved after it started, every route valid."""
    assert result.finished
    tasks = result.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    assert all(t["status"] == "done" and t["team"] for t in tasks), tasks
    start = {t["id"]: t["start_time"] for t in tasks}
    last: dict[str, str] = {}
    for trade in result.results["trades"]:
        assert start[trade["task"]] >= trade["time"] - 1e-9
        last[trade["task"]] = trade["to"]
    team = {t["id"]: sorted(t["team"]) for t in tasks}
    for task_id, to in last.items():
        assert sorted(to.split("+")) == team[task_id]
    assert route_problems(scenario, result.results) == []


def recreations(result: SimResult) -> list[dict[str, object]]:
    events = (json.loads(line) for line in result.log)
    return [e["detail"] for e in events if e["type"] == "log" and e["event"] == "recreation_closed"]


def test_the_compound_move_of_3x5_mixed_seed_103() -> None:
    """The market pairs both pushes around r3 (b4 by r2 + r3, then b3 by r1 + r3, done at
    34.95 s); the optimum pushes b4 with r2 alone so that r1 + r3 start b3 at once (24.35 s)."""
    scenario = mixed(103)
    plain = simulate(scenario.with_market(recreate=False))
    redone = simulate(scenario.with_market(recreate=True))
    assert plain.results["makespan"] == pytest.approx(34.95, abs=0.01)
    assert redone.results["makespan"] < 26.0
    teams = {t["id"]: sorted(t["team"]) for t in redone.results["tasks"]}
    assert teams["b4"] == ["r2"] and teams["b3"] == ["r1", "r3"]
    moved = [d for d in recreations(redone) if d["moved"]]
    assert len(moved) == 1
    check_sound(scenario, redone)
    # the move is a message exchange in the log: the steps' calls with placed tasks, the
    # releases, the awards
    assert any('"kind":"call_for_bids"' in line and '"placed":[{' in line for line in redone.log)
    assert any('"kind":"release"' in line for line in redone.log)
    assert any('"event":"task_traded_away"' in line and '"who":"r3"' in line for line in redone.log)


def test_recreations_give_byte_identical_logs() -> None:
    scenario = mixed(103).with_market(recreate=True)
    first, second = simulate(scenario), simulate(scenario)
    assert list(first.log) == list(second.log)


def test_a_recreation_that_finds_nothing_better_moves_nothing() -> None:
    scenario = mixed(101)  # the market's plan is the optimum already
    plain = simulate(scenario.with_market(recreate=False))
    redone = simulate(scenario.with_market(recreate=True))
    assert recreations(redone) and not any(d["moved"] for d in recreations(redone))
    assert redone.results["makespan"] == plain.results["makespan"]
    assert redone.results["tasks"] == plain.results["tasks"]


def test_more_held_tasks_than_the_limit_are_not_recreated() -> None:
    scenario = mixed(103).with_market(recreate=True, recreate_limit=4)
    assert not recreations(simulate(scenario))


def test_recreations_are_on_by_default_in_small_markets() -> None:
    """Unset, ``recreate`` is on: the default market makes the compound move of seed 103."""
    scenario = mixed(103)
    assert scenario.market.recreate is None
    assert simulate(scenario).results["makespan"] < 26.0


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(1000, 100_000), robots=st.integers(2, 3), tasks=st.integers(3, 4))
def test_recreations_never_make_things_worse_nor_beat_the_optimum(seed: int, robots: int, tasks: int) -> None:
    scenario = mixed(seed, robots, tasks)
    plain = simulate(scenario.with_market(recreate=False))
    redone = simulate(scenario.with_market(recreate=True))
    check_sound(scenario, redone)
    assert redone.results["makespan"] <= plain.results["makespan"] + 1e-6
    assert redone.results["makespan"] >= exhaustive_optimum(scenario, "makespan").makespan - 1e-6


@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_recreations_with_team_trades_and_joint_re_auctions(objective: str) -> None:
    scenario = mixed(108).with_market(objective=objective)
    every = scenario.with_market(recreate=True, team_trading=True, joint_team_trades=True)
    plain, redone = simulate(scenario.with_market(recreate=False)), simulate(every)
    check_sound(scenario, redone)
    key = "makespan" if objective == "makespan" else "total_time"
    assert redone.results[key] <= plain.results[key] + 1e-6


def test_exchanges_shorten_push_heavy_seed_1() -> None:
    """Push-heavy 4 x 8 seed 1: the best rollout and detour leave the plan at 39.33 s (r1 + r4
    pushing b4 before b3); replays of its exchanges, every other placement kept, find shorter
    plans (38.09 s places b3 first).  Sound: every task once, none moved after it started."""
    scenario = generate_scenario(1, 4, 8, push_heavy=True).with_market(
        objective="makespan", clearing="sequential"
    )
    plain = simulate(scenario.with_market(recreate_exchanges=0))
    redone = simulate(scenario)
    check_sound(scenario, redone)
    assert redone.results["makespan"] < plain.results["makespan"] - 0.5


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(1000, 100_000), robots=st.integers(2, 3), tasks=st.integers(3, 4))
def test_exchanges_never_make_things_worse_nor_beat_the_optimum(seed: int, robots: int, tasks: int) -> None:
    scenario = mixed(seed, robots, tasks).with_market(recreate=True)
    plain = simulate(scenario.with_market(recreate_exchanges=0))
    redone = simulate(scenario)
    check_sound(scenario, redone)
    assert redone.results["makespan"] <= plain.results["makespan"] + 1e-6
    assert redone.results["makespan"] >= exhaustive_optimum(scenario, "makespan").makespan - 1e-6


def test_a_replay_step_is_priced_only_as_its_call_names() -> None:
    """Push-heavy 4 x 8 seed 0: the replays' calls name the bids they need
    (``CallForBids.wanted``); every robot bids in such a call only for a task and team it
    names, with a team of its own, and only robots of ``repricing`` answer (a pair's partner
    only answers its invitation).  No step after the first is answered with a trade quote, so
    a robot such a call asks sends the auctioneer one frame.  The recreation searches past the
    robots' memory and prices its best plan again before it is made: every award of it is
    accepted, and the end is the plan the recreation found."""
    scenario = generate_scenario(0, 4, 8, push_heavy=True).with_market(
        objective="makespan", clearing="sequential"
    )
    result = simulate(scenario)
    check_sound(scenario, result)
    frames = [json.loads(line) for line in result.log]
    messages = [f for f in frames if f["type"] == "msg"]
    calls = {
        m["msg"]["auction_id"]: m["msg"]
        for m in messages
        if m["kind"] == "call_for_bids" and m["msg"]["wanted"]
    }
    assert len(calls) > 50
    named = 0
    for m in messages:
        call = calls.get(m["msg"].get("auction_id", ""))
        if call is None or m["kind"] not in ("bids", "trade_quote", "team_invite"):
            continue
        assert m["from"] in call["repricing"]
        for bid in m["msg"].get("bids", []):
            wanted = {(w["task_id"], tuple(w["team"])) for w in call["wanted"]}
            assert (bid["task_id"], tuple(sorted(bid["plan"]["robots"]))) in wanted
            named += 1
    assert named >= len(calls)
    later = {
        m["msg"]["auction_id"]
        for m in messages
        if m["kind"] == "call_for_bids"
        and m["msg"]["held_jointly"]
        and (m["msg"]["placed"] or m["msg"]["wanted"])
    }
    quotes = [m for m in messages if m["kind"] == "trade_quote"]
    assert quotes and not [q for q in quotes if q["msg"]["trade_id"] in later]
    answers = Counter(
        (m["msg"]["auction_id"], m["from"])
        for m in messages
        if m["to"] == "auctioneer" and m["kind"] in ("bids", "team_reply") and m["msg"]["auction_id"] in calls
    )
    assert answers and max(answers.values()) == 1
    refused = [m for m in messages if m["kind"] == "award_ack" and not m["msg"]["accepted"]]
    assert refused == []
    closed = recreations(result)
    assert closed and closed[0]["moved"]
    assert result.results["makespan"] == pytest.approx(closed[0]["best"][0], abs=1e-6)
