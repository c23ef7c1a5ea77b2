"""The market engine: standing bids, many awards per round, trading, route improvement.

- :func:`auctioneer.bid_book.standing_awards` gives the awards of one-at-a-time SSI whenever
  prices are monotone (a property test against a plain SSI loop written here);
- in the simulator, standing bids and multi-award give exactly the allocation of the
  one-award-per-round, re-price-everything market, whatever order same-time messages arrive in;
- trading never makes the team objective worse, never loses or doubles a task, never moves a
  started task, and keeps every route physically valid; logs stay byte-identical.
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer.bid_book import standing_awards
from auctioneer.clearing import Candidate, clear_regret, clear_sequential, ranking_key
from launch_scripts.drive.sim import SimResult
from launch_scripts.scenario.generate import generate_scenario
from tests.support.market_runs import run_shuffled as _run
from tests.support.market_runs import visit_only as _visit_only
from tests.support.sim_check import route_problems

# --------------------------------------------------------------------------- the bid book


@st.composite
def monotone_markets(draw: st.DrawFn) -> tuple[dict[tuple[str, str], float], dict[Any, float]]:
    robots = [f"r{i}" for i in range(draw(st.integers(1, 4)))]
    tasks = [f"t{i}" for i in range(draw(st.integers(1, 7)))]
    price = st.floats(0.0, 50.0, allow_nan=False).map(lambda x: round(x, 1))  # ties happen
    bids = {(t, r): draw(price) for t in tasks for r in robots if draw(st.booleans())}
    # how much a robot's price for a task rises when it gains its k-th task (never falls)
    rises = {(r, k, t): draw(price) for r in robots for k in range(len(tasks)) for t in tasks}
    return bids, rises


def _one_at_a_time(bids: dict[tuple[str, str], float], rises: dict[Any, float], objective: str) -> list[Any]:
    """Plain SSI: award the best bid, re-price its robot, repeat."""
    bids, gained, awards = dict(bids), dict.fromkeys({r for _, r in bids}, 0), []
    while bids:
        pool = [Candidate(task_id=t, robots=(r,), price=p) for (t, r), p in bids.items()]
        (best,) = clear_sequential(pool, objective, 0.0)  # type: ignore[arg-type]
        robot = best.robots[0]
        awards.append((best.task_id, robot))
        bids = {k: v for k, v in bids.items() if k[0] != best.task_id}
        for key in [k for k in bids if k[1] == robot]:
            bids[key] += rises[(robot, gained[robot], key[0])]
        gained[robot] += 1
    return awards


def _multi_award(bids: dict[tuple[str, str], float], rises: dict[Any, float], objective: str) -> list[Any]:
    """Rounds of :func:`standing_awards`; only the winners re-price between rounds."""
    bids, gained, awards = dict(bids), dict.fromkeys({r for _, r in bids}, 0), []
    while bids:
        pool = [Candidate(task_id=t, robots=(r,), price=p) for (t, r), p in bids.items()]
        winners = standing_awards(pool, objective, 0.0)  # type: ignore[arg-type]
        assert winners, "a round with bids always awards"
        assert len({w.robots[0] for w in winners}) == len(winners), "one award per robot per round"
        for w in winners:
            robot = w.robots[0]
            awards.append((w.task_id, robot))
            bids = {k: v for k, v in bids.items() if k[0] != w.task_id}
            for key in [k for k in bids if k[1] == robot]:
                bids[key] += rises[(robot, gained[robot], key[0])]
            gained[robot] += 1
    return awards


@settings(max_examples=300, deadline=None)
@given(monotone_markets(), st.sampled_from(["makespan", "total-time"]))
def test_multi_award_is_one_at_a_time_ssi_when_prices_are_monotone(market: Any, objective: str) -> None:
    bids, rises = market
    assert _multi_award(bids, rises, objective) == _one_at_a_time(bids, rises, objective)


def test_multi_award_stops_at_a_bid_of_a_robot_awarded_in_the_round() -> None:
    pool = [
        Candidate(task_id="a", robots=("r1",), price=1.0),
        Candidate(task_id="b", robots=("r2",), price=2.0),
        Candidate(task_id="c", robots=("r1",), price=3.0),  # stale once r1 has "a"
        Candidate(task_id="d", robots=("r3",), price=4.0),  # after a stale bid: not known yet
    ]
    got = [(c.task_id, c.robots) for c in standing_awards(pool, "makespan", 0.0)]
    assert got == [("a", ("r1",)), ("b", ("r2",))]
    # a pair shares robots with both singles: it stops the walk as soon as one of them won
    pair = [
        Candidate(task_id="a", robots=("r1",), price=1.0),
        Candidate(task_id="b", robots=("r1", "r2"), price=1.5),
    ]
    assert [c.task_id for c in standing_awards(pair, "makespan", 0.0)] == ["a"]
    assert standing_awards([], "makespan", 0.0) == []


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["t1", "t2", "t3", "t4"]),
            st.sampled_from([("r1",), ("r2",), ("r3",), ("r1", "r2"), ("r2", "r3")]),
            st.sampled_from([0.0, -0.0, 1.0, 1.0 + 2**-52, 3.0, 1e16, 1e16 + 2.0, 0.1 + 0.2, 0.3]),
        ),
        unique_by=lambda c: (c[0], tuple(sorted(c[1]))),
    ),
    st.sampled_from(["makespan", "total-time"]),
    st.sampled_from([0.0, 1.0, 3.0, 1e16, 0.1]),
)
def test_multi_award_walks_the_book_in_ssi_ranking_order(
    bids: list[tuple[str, tuple[str, ...], float]], objective: str, current: float
) -> None:
    # the walk of ranking_key's order (team objective after award first), written out here
    pool = [Candidate(task_id=t, robots=robots, price=p) for t, robots, p in bids]
    order = sorted(pool, key=lambda c: ranking_key(c, objective, current))  # type: ignore[arg-type]
    expected: list[Candidate] = []
    for c in order:
        if any(c.task_id == w.task_id for w in expected):
            continue
        if any(set(c.robots) & set(w.robots) for w in expected):
            break
        expected.append(c)
    assert standing_awards(pool, objective, current) == expected  # type: ignore[arg-type]


# --------------------------------------------------------------------------- in the simulator


def _allocation(result: SimResult) -> list[tuple[Any, ...]]:
    return sorted((t["id"], t["status"], tuple(t["team"]), t["finish_time"]) for t in result.results["tasks"])


ONE_AT_A_TIME = {"standing_bids": False, "multi_award": False, "trading": False}
NO_TRADING = {"trading": False}


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_standing_bids_and_multi_award_give_the_one_at_a_time_allocation(seed: int, objective: str) -> None:
    scenarios = [
        _visit_only(seed, 3, 8, objective=objective),
        generate_scenario(seed, 3, 5, objective=objective),  # mixed: pushes, rendezvous
    ]
    for scenario in scenarios:
        reference = _run(scenario.with_market(**ONE_AT_A_TIME))
        assert reference.finished
        for options, order in [
            ({"trading": False, "multi_award": False}, None),
            (NO_TRADING, None),
            (NO_TRADING, seed),  # another order of same-time messages
        ]:
            # without pair floors (they add rounds that only ask for pairs; tests/auctioneer/
            # test_pair_floors.py checks that they leave the allocation alone)
            got = _run(scenario.with_market(**options, pair_floors=False), shuffle=order)
            assert _allocation(got) == _allocation(reference), (scenario.name, options, order)
            assert got.results["rounds"] <= reference.results["rounds"]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_pipelined_rounds_give_the_results_of_rounds_that_wait_for_their_acks(seed: int) -> None:
    # the next call goes out with the awards: whatever order a robot gets the two in (shuffled
    # same-time messages), it prices on its schedule with its award, so nothing else changes
    scenario = _visit_only(seed, 4, 12)
    reference = _run(scenario.with_market(pipeline_rounds=False))
    assert reference.finished
    for order in (None, seed, seed + 10):
        got = _run(scenario.with_market(pipeline_rounds=True), shuffle=order)
        if order is None:
            assert got.results == reference.results
        # (shuffled, the trade log lists a round's moves in another order, pipelined or not)
        assert _allocation(got) == _allocation(reference), order
        assert got.results["rounds"] == reference.results["rounds"], order
        assert any('"after_awards":["' in line for line in got.log), "no call went out with its awards"


def test_standing_bids_cost_fewer_messages_and_rounds() -> None:
    scenario = _visit_only(5, 4, 12)
    reference = _run(scenario.with_market(**ONE_AT_A_TIME))
    got = _run(scenario.with_market(**NO_TRADING))
    assert _allocation(got) == _allocation(reference)
    assert got.stats.by_kind["bids"] < reference.stats.by_kind["bids"]
    assert got.results["rounds"] < reference.results["rounds"]


# --------------------------------------------------------------------------- trading


def _objective(result: SimResult, objective: str) -> float:
    return float(result.results["makespan" if objective == "makespan" else "total_time"])


@pytest.mark.parametrize("seed", [1, 2, 3, 6, 7])
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_trading_never_worsens_loses_or_doubles_and_routes_stay_valid(seed: int, objective: str) -> None:
    for scenario in (
        _visit_only(seed, 3, 9, objective=objective),
        generate_scenario(seed, 3, 6, push_heavy=True, objective=objective),
    ):
        without = _run(scenario.with_market(**NO_TRADING))
        traded = _run(scenario)
        assert traded.finished
        tasks = traded.results["tasks"]
        assert sorted(t["id"] for t in tasks) == sorted(
            t.id for t in scenario.tasks
        )  # none lost, none doubled
        assert all(t["status"] == "done" and t["team"] for t in tasks)
        assert _objective(traded, objective) <= _objective(without, objective) + 1e-6
        assert route_problems(scenario, traded.results) == []
        # a traded task had not started when it moved, and the team that did it is its last
        # buyer (one robot, or a team of a recreation: "r1+r3")
        start = {t["id"]: t["start_time"] for t in tasks}
        team = {t["id"]: sorted(t["team"]) for t in tasks}
        last_buyer: dict[str, str] = {}
        for trade in traded.results["trades"]:
            assert start[trade["task"]] >= trade["time"] - 1e-9
            last_buyer[trade["task"]] = trade["to"]
        for task_id, buyer in last_buyer.items():
            assert team[task_id] == sorted(buyer.split("+"))


STALLED_SWAPS = {"swap_limit": 0, "swap_candidates": 3}
"""Swaps only once single moves stall (as above the swap limit on large instances), few candidates."""


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_swaps_after_a_stall_never_worsen_lose_or_double_and_routes_stay_valid(
    seed: int, objective: str
) -> None:
    scenario = _visit_only(seed, 3, 9, objective=objective).with_market(**STALLED_SWAPS)
    singles = _run(scenario.with_market(swaps_after_stall=False))
    swapped = _run(scenario)
    assert swapped.finished
    tasks = swapped.results["tasks"]
    assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
    assert all(t["status"] == "done" and t["team"] for t in tasks)
    # the same trades up to the stall, then only moves that improve: never worse
    assert _objective(swapped, objective) <= _objective(singles, objective) + 1e-6
    assert route_problems(scenario, swapped.results) == []
    start = {t["id"]: t["start_time"] for t in tasks}
    assert all(start[trade["task"]] >= trade["time"] - 1e-9 for trade in swapped.results["trades"])
    assert "\n".join(swapped.log) == "\n".join(_run(scenario).log)


def test_swaps_after_a_stall_improve_some_allocations() -> None:
    gains = []
    for seed in range(1, 9):
        scenario = _visit_only(seed, 3, 9).with_market(**STALLED_SWAPS)
        singles = _run(scenario.with_market(swaps_after_stall=False))
        gains.append(_objective(singles, "makespan") - _objective(_run(scenario), "makespan"))
    assert min(gains) >= -1e-9 and max(gains) > 0.01


def test_trading_improves_a_myopic_allocation() -> None:
    gains = []
    for seed in range(1, 7):
        scenario = _visit_only(seed, 3, 8)
        gains.append(
            _objective(_run(scenario.with_market(**NO_TRADING)), "makespan")
            - _objective(_run(scenario), "makespan")
        )
    assert min(gains) >= -1e-9 and max(gains) > 0.1


def test_logs_are_byte_identical_with_trading_on() -> None:
    scenario = _visit_only(1, 3, 8)
    first, second = _run(scenario), _run(scenario)
    assert first.results["trades"], "the scenario should trade"
    assert "\n".join(first.log) == "\n".join(second.log)
    mixed = generate_scenario(2, 3, 6, push_heavy=True)
    assert "\n".join(_run(mixed).log) == "\n".join(_run(mixed).log)


def test_every_trade_is_a_logged_message_exchange() -> None:
    result = _run(_visit_only(1, 3, 8))
    kinds = result.stats.by_kind
    moved = len(result.results["trades"])
    assert moved > 0
    assert kinds["release"] >= moved and kinds["release_ack"] >= moved
    assert kinds["trade_call"] >= 1 and kinds["trade_quote"] >= 1
    lines = [line for line in result.log if '"kind":"release"' in line]
    assert len(lines) == kinds["release"]


@pytest.mark.parametrize("seed", [1, 4])
def test_trading_with_a_robot_dying_leaves_every_task_done_once(seed: int) -> None:
    scenario = _visit_only(seed, 3, 9)
    data_robots = list(scenario.robots)
    # r2 dies a little after the start: its unfinished work is re-auctioned and traded again
    robots = tuple(r.model_copy(update={"fail_at": 1.0}) if r.id == "r2" else r for r in data_robots)
    import dataclasses

    dying = dataclasses.replace(scenario, robots=robots)
    result = _run(dying)
    assert result.finished
    tasks = result.results["tasks"]
    assert all(t["status"] == "done" for t in tasks)
    assert all("r2" not in t["team"] or (t["finish_time"] or 0) <= 1.0 + 1e-9 for t in tasks)
    assert route_problems(dying, result.results) == []


def test_pairs_of_tasks_are_never_traded() -> None:
    """Trade rounds (``t<n>``) move single-robot tasks only; team tasks move in re-auctions and
    recreations (``p<n>``), which this instance makes too."""
    scenario = generate_scenario(2, 3, 5)
    result = _run(scenario)
    pair_tasks = {t["id"] for t in result.results["tasks"] if len(t["team"]) == 2}
    assert pair_tasks
    assert not pair_tasks & {t["task"] for t in result.results["trades"] if t["trade"].startswith("t")}


# --------------------------------------------------------------------------- regret clearing


def test_regret_clearing_awards_the_task_with_the_largest_gap_first() -> None:
    pool = [
        Candidate(task_id="a", robots=("r1",), price=1.0),
        Candidate(task_id="a", robots=("r2",), price=1.5),  # gap 0.5
        Candidate(task_id="b", robots=("r1",), price=2.0),
        Candidate(task_id="b", robots=("r2",), price=9.0),  # gap 7: b goes first, to r1
    ]
    assert [(c.task_id, c.robots) for c in clear_regret(pool, "total-time", 0.0)] == [("b", ("r1",))]
    assert clear_sequential(pool, "total-time", 0.0)[0].task_id == "a"  # SSI would take a
    only = [*pool, Candidate(task_id="c", robots=("r3",), price=30.0)]  # one bid: infinite regret
    assert [c.task_id for c in clear_regret(only, "total-time", 0.0)] == ["c"]
    assert clear_regret([], "makespan", 0.0) == []


@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_regret_clearing_finishes_every_task(objective: str) -> None:
    for scenario in (
        _visit_only(2, 3, 8, objective=objective),
        generate_scenario(3, 3, 5, objective=objective),
    ):
        result = _run(scenario.with_market(clearing="regret"))
        assert result.finished and all(t["status"] == "done" for t in result.results["tasks"])
        assert route_problems(scenario, result.results) == []


# --------------------------------------------------------------------------- team order, insertion

BEFORE_OPTIONS = {
    "team_first": False,
    "meetings_last": False,
    "insert_before_meetings": False,
    "pair_slots": 1,
}


def _task_cases(scenario: Any) -> set[str]:
    """The kinds of task of ``scenario`` as the team options see them: ``visit``, ``rendezvous``,
    ``gather3``, ``push`` (one robot may push it), ``push2``/``push3`` (only two/three can)."""
    cases = set()
    for task in scenario.protocol_tasks():
        sizes = task.team_sizes()
        if task.kind == "push":
            cases.add("push" if min(sizes) == 1 else f"push{max(sizes)}")
        else:
            cases.add(task.kind + ("3" if max(sizes) > 2 else ""))
    return cases


# Two instances of each mix: together they hold every kind of task the mix draws (a visit, a
# rendezvous, a push one robot may do, a push only two can, and in the coalition mix a gathering
# and a push of three), and trades happen in each mix (seeds 11-16 of all three mixes took 4x
# the CPU for no case these lack).
@pytest.mark.parametrize(
    ("mix", "seed", "cases"),
    [
        ("mixed", 13, {"visit", "rendezvous", "push"}),
        ("mixed", 14, {"rendezvous", "push", "push2"}),
        ("push", 13, {"visit", "push"}),
        ("push", 15, {"visit", "push"}),
        ("coalition", 13, {"visit", "rendezvous", "push", "push2", "push3"}),
        ("coalition", 14, {"visit", "rendezvous", "gather3", "push", "push2"}),
    ],
)
def test_team_order_and_insertion_keep_every_task_once_and_routes_valid(
    mix: str, seed: int, cases: set[str]
) -> None:
    scenario = generate_scenario(
        seed, 3 if mix != "coalition" else 4, 6, push_heavy=mix == "push", coalition=mix == "coalition"
    )
    assert _task_cases(scenario) == cases, "the instance no longer holds the cases it stands for"
    for options in ({}, {"team_order": "largest"}, {"clearing": "combinatorial"}):
        result = _run(scenario.with_market(**options))
        assert result.finished, options
        tasks = result.results["tasks"]
        assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
        assert all(t["status"] == "done" and t["team"] for t in tasks), options
        assert route_problems(scenario, result.results) == [], options
        # a traded task had not started when it moved
        start = {t["id"]: t["start_time"] for t in tasks}
        assert all(start[tr["task"]] >= tr["time"] - 1e-9 for tr in result.results["trades"])


def test_logs_are_byte_identical_with_team_order_and_insertion() -> None:
    for scenario in (generate_scenario(3, 3, 6, push_heavy=True), generate_scenario(4, 4, 5, coalition=True)):
        first, second = _run(scenario), _run(scenario)
        assert "\n".join(first.log) == "\n".join(second.log)
        assert '"slots":[{' in "\n".join(first.log) or '"team_first"' not in "\n".join(first.log)


def test_team_order_and_insertion_shorten_mixed_days_on_average() -> None:
    gains = []
    for seed in range(1, 7):
        scenario = generate_scenario(seed, 3, 5)
        gains.append(
            _objective(_run(scenario.with_market(**BEFORE_OPTIONS)), "makespan")
            - _objective(_run(scenario), "makespan")
        )
    assert sum(gains) > 0.0, gains


def test_meetings_last_shortens_coalition_days_on_average() -> None:
    gains = []
    for seed in range(1, 7):
        scenario = generate_scenario(seed, 4, 4, coalition=True)
        gains.append(
            _objective(_run(scenario.with_market(meetings_last=False)), "makespan")
            - _objective(_run(scenario), "makespan")
        )
    assert sum(gains) > 0.0, gains


def test_a_robot_dying_with_team_work_inserted_leaves_every_task_done_once() -> None:
    import dataclasses

    for seed in (2, 5):
        scenario = generate_scenario(seed, 3, 6, push_heavy=True)
        robots = tuple(r.model_copy(update={"fail_at": 2.0}) if r.id == "r2" else r for r in scenario.robots)
        dying = dataclasses.replace(scenario, robots=robots)
        result = _run(dying)
        assert result.finished
        tasks = result.results["tasks"]
        assert sorted(t["id"] for t in tasks) == sorted(t.id for t in scenario.tasks)
        assert all("r2" not in t["team"] or (t["finish_time"] or 0) <= 2.0 + 1e-9 for t in tasks)
        assert route_problems(dying, result.results) == []
