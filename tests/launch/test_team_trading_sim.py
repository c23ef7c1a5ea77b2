"""Team trades in the simulator: a held, unstarted team task is re-auctioned and re-paired
when that improves the team objective, never when it does not; no task is lost, doubled or
moved once started; routes stay physically valid; a robot dying in the middle of a team trade
leaves every task with exactly one team; the same scenario gives byte-identical logs."""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.scenario.generate import generate_scenario, released_over_time
from launch_scripts.scenario.schema import Scenario, bundled_scenario_path, load_scenario, scenario_from_dict
from tests.support.sim_check import route_problems


def re_pairing(
    r2_x: float = 28.0,
    service: float = 10.0,
    busy: float = 30.0,
    cancel_at: float = 1.0,
    fail_at: float | None = None,
    **market: Any,
) -> Scenario:
    """r1 and r2 each do a long visit; r3, near r1, holds a longer one (``busy`` s) that is
    cancelled at ``cancel_at``; rendezvous m1 comes at 0.5 s, when r3 is still busy, so it goes
    to r1 + r2, who must cross the world; once r3 is free, r1 + r3 meet far sooner."""
    r3: dict[str, Any] = {"id": "r3", "position": [3, 5], "speed": 1.0}
    if fail_at is not None:
        r3["fail_at"] = fail_at
    return scenario_from_dict(
        {
            "name": "re-pairing",
            "seed": 1,
            "world": {"bounds": [0, 0, 30, 10], "clearance": 0.2, "obstacles": []},
            "robots": [
                {"id": "r1", "position": [1, 5], "speed": 1.0},
                {"id": "r2", "position": [r2_x, 5], "speed": 1.0},
                r3,
            ],
            "tasks": [
                {"id": "va", "kind": "visit", "location": [1, 8], "service_time": service},
                {"id": "vb", "kind": "visit", "location": [r2_x, 8], "service_time": service},
                {
                    "id": "v1",
                    "kind": "visit",
                    "location": [3, 9],
                    "service_time": busy,
                    "cancel_at": cancel_at,
                },
                {"id": "m1", "kind": "rendezvous", "release_at": 0.5},
            ],
            "market": {"objective": "makespan", "team_trading": True, **market},
        }
    )


def _value(result: SimResult, objective: str) -> float:
    return float(result.results["makespan" if objective == "makespan" else "total_time"])


def team_trades(result: SimResult) -> list[dict[str, Any]]:
    return [t for t in result.results["trades"] if "+" in t["from"] or "+" in t["to"]]


def check_trades_are_sound(scenario: Scenario, result: SimResult) -> None:
    """Every task ends with one team (none lost, none doubled), each traded task moved before it
    started and was done by the team of its last trade, and every route is physically valid."""
    assert result.finished
    tasks = result.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    for task in tasks:
        assert task["status"] in ("done", "cancelled"), task
        assert task["status"] == "cancelled" or task["team"], task
    start = {t["id"]: t["start_time"] for t in tasks}
    team = {t["id"]: "+".join(t["team"]) for t in tasks}
    last: dict[str, str] = {}
    for trade in result.results["trades"]:
        if start[trade["task"]] is not None:
            assert start[trade["task"]] >= trade["time"] - 1e-9  # a started task never moves
        last[trade["task"]] = trade["to"]
    for task_id, to in last.items():
        done = next(t for t in tasks if t["id"] == task_id)
        if done["status"] == "done":
            assert sorted(to.split("+")) == sorted(team[task_id].split("+"))
    assert route_problems(scenario, result.results) == []


def test_a_held_rendezvous_is_re_paired_once_a_closer_robot_is_free() -> None:
    scenario = re_pairing()
    without = simulate(scenario.with_market(team_trading=False))
    traded = simulate(scenario)
    assert team_trades(without) == [] and without.results["makespan"] == pytest.approx(26.5, abs=0.5)
    moves = team_trades(traded)
    assert moves and moves[0]["from"] == "r1+r2" and moves[0]["to"] == "r1+r3"
    assert traded.results["makespan"] < without.results["makespan"] - 10.0
    check_trades_are_sound(scenario, traded)
    # every trade is a message exchange the log keeps: the re-auction, the releases, the awards
    kinds = [line for line in traded.log if '"auction_id":"p1"' in line or '"trade_id":"p1"' in line]
    for kind in ("call_for_bids", "trade_quote", "bids", "team_reply", "release", "release_ack", "award"):
        assert any(f'"kind":"{kind}"' in line for line in kinds), kind
    assert any('"event":"task_traded_away"' in line and '"who":"r2"' in line for line in traded.log)


def test_team_trading_gives_byte_identical_logs() -> None:
    scenario = re_pairing()
    first, second = simulate(scenario), simulate(scenario)
    assert team_trades(first)
    assert list(first.log) == list(second.log)


@pytest.mark.parametrize("fail_at", [0.5, 1.0, 5.0])
def test_a_robot_dying_around_a_team_trade_leaves_every_task_with_one_team(fail_at: float) -> None:
    scenario = re_pairing(fail_at=fail_at)
    result = simulate(scenario)
    assert result.finished
    tasks = {t["id"]: t for t in result.results["tasks"]}
    assert tasks["m1"]["status"] == "done" and "r3" not in tasks["m1"]["team"]
    assert len(tasks["m1"]["team"]) == 2
    assert route_problems(scenario, result.results) == []


@settings(max_examples=12, deadline=None)
@given(
    r2_x=st.floats(6.0, 29.0),
    service=st.floats(0.5, 15.0),
    busy=st.floats(1.0, 40.0),
    cancel_at=st.floats(0.6, 12.0),
    objective=st.sampled_from(["makespan", "total-time"]),
)
def test_team_trades_on_random_re_pairing_instances_never_make_things_worse(
    r2_x: float, service: float, busy: float, cancel_at: float, objective: str
) -> None:
    """A move is judged on what the market knows when it is made: one made before v1's cancel
    (which nobody foresees) may end worse once r3 is freed early, so the end result is compared
    only when every team trade came at or after the cancel (the moves before it are still sound)."""
    scenario = re_pairing(r2_x, service, busy, cancel_at, objective=objective)
    without = simulate(scenario.with_market(team_trading=False))
    traded = simulate(scenario)
    check_trades_are_sound(scenario, traded)
    if all(t["time"] >= cancel_at - 1e-9 for t in team_trades(traded)):
        assert _value(traded, objective) <= _value(without, objective) + 1e-6


def test_a_move_made_before_an_unforeseen_cancel_is_judged_on_what_was_known() -> None:
    """At 0.5 s r3 is busy until 7.0 s with v1, the makespan: moving m1 from r1+r2 (done at
    6.5 s) to r1+r3 (7.0 s) keeps the makespan and frees r2 at 4.0 s (robot finishes 6.5 + 6.5
    + 7.0 -> 7.0 + 4.0 + 7.0), an improvement of the lexicographic objective.  v1's cancel at
    5.0 s then frees r3 early, and the makespan ends at 7.0 s against 6.5 s without the move."""
    scenario = re_pairing(6.0, 1.0, 3.0, 5.0, objective="makespan")
    without = simulate(scenario.with_market(team_trading=False))
    traded = simulate(scenario)
    moves = team_trades(traded)
    assert [(m["from"], m["to"], m["time"]) for m in moves] == [("r1+r2", "r1+r3", 0.5)]
    assert without.results["makespan"] == pytest.approx(6.5)
    assert traded.results["makespan"] == pytest.approx(7.0)
    check_trades_are_sound(scenario, traded)


@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_team_trades_on_generated_instances_never_make_things_worse(seed: int, objective: str) -> None:
    for scenario in (
        generate_scenario(seed, 3, 5, objective=objective).with_market(team_trading=True),
        generate_scenario(seed, 3, 6, push_heavy=True, objective=objective).with_market(team_trading=True),
    ):
        without = simulate(scenario.with_market(team_trading=False))
        traded = simulate(scenario)
        check_trades_are_sound(scenario, traded)
        assert _value(traded, objective) <= _value(without, objective) + 1e-6


def re_auction_times(result: SimResult) -> list[float]:
    """When each re-auction of held team tasks opened (market s)."""
    events = (json.loads(line) for line in result.log)
    return [e["t"] for e in events if e["type"] == "log" and e["event"] == "team_trade_open"]


def test_team_re_auctions_wait_for_the_last_release() -> None:
    # push_heavy releases b6 at 10 s.  A re-auction at 0 s moved b4 for a gain of 0.007 s that
    # left r3 busy 4.6 s longer, and once b6 came the plan ended 4.6 s later than without trades.
    scenario = load_scenario(bundled_scenario_path("push_heavy")).with_market(team_trading=True)
    assert max(t.release_at for t in scenario.tasks) == 10.0
    traded = simulate(scenario)
    without = simulate(scenario.with_market(team_trading=False))
    assert re_auction_times(traded) and min(re_auction_times(traded)) >= 10.0
    check_trades_are_sound(scenario, traded)
    assert traded.results["makespan"] <= without.results["makespan"] + 1e-6


@pytest.mark.parametrize("seed", [28, 39])
def test_team_trades_with_tasks_released_over_time_never_make_things_worse(seed: int) -> None:
    # Seeds where re-auctions before the last release ended 8 % and 13 % later than without.
    scenario = released_over_time(generate_scenario(seed, 4, 8, push_heavy=True), seed)
    traded = simulate(scenario.with_market(team_trading=True))
    without = simulate(scenario.with_market(team_trading=False))
    check_trades_are_sound(scenario, traded)
    assert traded.results["makespan"] <= without.results["makespan"] + 1e-6
