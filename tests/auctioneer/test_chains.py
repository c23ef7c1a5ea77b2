"""Ejection chains and cyclic exchanges (:mod:`auctioneer.chains`): chosen from the robots' own
release, swap and insert quotes only when they improve the team objective where no single move
or swap does, and made as one compound trade (every release first, then every award)."""

from __future__ import annotations

from typing import Any

import pytest

from auctioneer.chains import choose_chain
from auctioneer.lifecycle import TaskState
from auctioneer.trading import choose_moves
from launch_scripts.bench.world_families import family_scenario
from launch_scripts.drive.sim import simulate
from protocol.messages import SwapPrice, TradePrice
from tests.support.auctioneer import Market, logs, sends, visit
from tests.support.sim_check import route_problems
from tests.support.trading import TRADING, quote


def _price(task: str, value: float) -> TradePrice:
    return TradePrice(task_id=task, value=value, start_time=0.0, finish_time=value)


def _swap(give: str, take: str, value: float) -> SwapPrice:
    return SwapPrice(give=give, take=take, value=value, start_time=0.0, finish_time=value)


# r1 (the makespan robot, 10 s) holds a, r2 (8 s) holds b, r3 (2 s) holds c.  a is cheap for r2
# only once r2 gives b up (its swap quote: 9 s), and r3 takes b at 7 s: the chain
# r1 -a-> r2 -b-> r3 ends at max(2, 9, 7) = 9 s, while every single move or swap ends above 10 s
# or keeps it and raises the sum (b alone to r3: 4 + 7 s against 8 + 2 s).
VALUES = {"r1": 10.0, "r2": 8.0, "r3": 2.0}
HOLDERS = {"a": "r1", "b": "r2", "c": "r3"}
RELEASE = {("r1", "a"): 2.0, ("r2", "b"): 4.0, ("r3", "c"): 1.0}
INSERT = {
    ("r2", "a"): _price("a", 14.0),
    ("r3", "a"): _price("a", 12.0),
    ("r3", "b"): _price("b", 7.0),
    ("r1", "b"): _price("b", 13.0),
}
SWAP = {("r2", "b", "a"): _swap("b", "a", 9.0), ("r1", "a", "b"): _swap("a", "b", 11.0)}


def _chain(**changes: Any) -> list[tuple[str, str, str, float, tuple[str, ...]]]:
    args: dict[str, Any] = {
        "values": VALUES,
        "release": RELEASE,
        "insert": INSERT,
        "holders": HOLDERS,
        "objective": "makespan",
        "baseline": 0.0,
        "threshold": 1e-3,
        "swap": SWAP,
        **changes,
    }
    return [(m.task_id, m.seller, m.buyer, m.quote.value, m.linked) for m in choose_chain(**args)]


def test_no_single_move_or_swap_improves_the_example() -> None:
    assert choose_moves(VALUES, RELEASE, INSERT, HOLDERS, "makespan", 0.0, 1e-3, SWAP) == []


def test_an_ejection_chain_moves_a_task_from_each_robot_to_the_next() -> None:
    assert _chain() == [("a", "r1", "r2", 9.0, ("b",)), ("b", "r2", "r3", 7.0, ("a",))]


def test_a_chain_is_made_only_when_every_changed_robot_stays_below_the_makespan() -> None:
    # r3 with b at 10 s: the chain would leave the makespan where it is
    assert _chain(insert={**INSERT, ("r3", "b"): _price("b", 10.0)}) == []
    # r2's swap quote at the makespan: the same
    assert _chain(swap={**SWAP, ("r2", "b", "a"): _swap("b", "a", 10.0)}) == []


def test_a_cyclic_exchange_gives_the_first_robot_the_last_task() -> None:
    # r3 cannot take b on top of c, but can for c (its swap quote), and r1 takes c for a
    insert = {k: v for k, v in INSERT.items() if k != ("r3", "b")}
    swap = {**SWAP, ("r3", "c", "b"): _swap("c", "b", 6.0), ("r1", "a", "c"): _swap("a", "c", 7.0)}
    assert _chain(insert=insert, swap=swap) == [
        ("a", "r1", "r2", 9.0, ("b", "c")),
        ("b", "r2", "r3", 6.0, ("a", "c")),
        ("c", "r3", "r1", 7.0, ("a", "b")),
    ]


def test_no_chain_without_swap_quotes_or_under_total_time() -> None:
    assert _chain(swap={}) == []
    assert _chain(objective="total-time") == []


def test_the_best_chain_wins() -> None:
    # r4 (1 s) could take b at 5.5 s: the same makespan as through r3, a lower sum
    values = {**VALUES, "r4": 1.0}
    insert = {**INSERT, ("r4", "b"): _price("b", 5.5)}
    assert choose_moves(values, RELEASE, insert, HOLDERS, "makespan", 0.0, 1e-3, SWAP) == []
    assert [m[:3] for m in _chain(values=values, insert=insert)] == [("a", "r1", "r2"), ("b", "r2", "r4")]


# --------------------------------------------------------------------------- at the auctioneer


def _three_robots() -> Market:
    """r1 holds a, r2 holds b, r3 holds c, each by an award of its own; swaps quoted at once."""
    m = Market([visit("a"), visit("b"), visit("c")], robots=("r1", "r2", "r3"), **TRADING)
    m.join("r1", "r2", "r3")
    for task, robot in (("a", "r1"), ("b", "r2"), ("c", "r3")):
        m.award(task, robot)
    assert [m.auctioneer.task_team(t) for t in "abc"] == [("r1",), ("r2",), ("r3",)]
    return m


def _quote(m: Market, robot: str, trade: str) -> list[Any]:
    return quote(
        m,
        robot,
        trade,
        VALUES[robot],
        release={t: v for (r, t), v in RELEASE.items() if r == robot},
        insert={t: p.value for (r, t), p in INSERT.items() if r == robot},
        swap={(p.give, p.take): p.value for (r, _, _), p in SWAP.items() if r == robot},
    )


def _chain_round(m: Market) -> tuple[str, list[Any]]:
    (call, *_) = sends(m.history, "trade_call")
    trade = call.message.trade_id
    assert call.message.swaps
    out: list[Any] = []
    for robot in ("r1", "r2", "r3"):
        out += _quote(m, robot, trade)
    return trade, out


def test_a_chain_releases_every_task_first_then_awards_them_all() -> None:
    m = _three_robots()
    trade, out = _chain_round(m)
    assert logs(out, "trade_cleared")[0].detail["moves"] == [["a", "r1", "r2", 9.0], ["b", "r2", "r3", 7.0]]
    assert sorted((s.to, s.message.task_id, s.message.buyer) for s in sends(out, "release")) == [
        ("r1", "a", "r2"),
        ("r2", "b", "r3"),
    ]
    assert sends(m.release_ack("r1", trade, "a"), "award") == []  # b is not released yet
    awards = sends(m.release_ack("r2", trade, "b"), "award")
    assert sorted((s.to, s.message.task_id) for s in awards) == [("r2", "a"), ("r3", "b")]
    m.ack("r2", "a", auction=trade)
    m.ack("r3", "b", auction=trade)
    assert [m.auctioneer.task_team(t) for t in "abc"] == [("r2",), ("r3",), ("r3",)]
    assert [(e["task"], e["from"], e["to"]) for e in m.auctioneer.results()["trades"]] == [
        ("a", "r1", "r2"),
        ("b", "r2", "r3"),
    ]


def test_a_refused_release_breaks_the_chain_and_the_released_task_goes_back_on_the_market() -> None:
    m = _three_robots()
    trade, _ = _chain_round(m)
    m.release_ack("r1", trade, "a")
    out = m.release_ack("r2", trade, "b", accepted=False)
    assert sends(out, "award") == []
    assert m.auctioneer.task_team("b") == ("r2",)  # r2 kept b: it stays with r2
    assert m.auctioneer.task_state("a") is TaskState.OPEN  # r1 let a go: nobody holds it
    assert m.auctioneer.task_team("a") == ()
    assert m.auctioneer.results()["trades"] == []


def test_quotes_at_or_above_the_bar_change_nothing() -> None:
    # what a capped round leaves out (quotes certainly above the makespan) is never in a chain
    insert = {k: v for k, v in INSERT.items() if v.value < 10.0}
    swap = {k: v for k, v in SWAP.items() if v.value < 10.0}
    assert _chain(insert=insert, swap=swap) == _chain()


def test_of_chains_that_lower_the_makespan_alike_the_one_that_levels_the_robots_wins() -> None:
    values = {**VALUES, "r4": 0.0}
    insert = {**INSERT, ("r4", "b"): _price("b", 8.95), ("r3", "b"): _price("b", 7.0)}
    # b to r3 at 7 s: values (2, 9, 7, 0), sum 18; b to r4 at 8.95 s: (2, 9, 2, 8.95), sum
    # 21.95.  Both leave the makespan at r2's 9 s; r3 ranks first on the levels and the sum.
    assert [m[2] for m in _chain(values=values, insert=insert)] == ["r2", "r3"]
    # b to r3 at 8.99 s: (2, 9, 8.99, 0), sum 19.99: still the lower sum, but r4's levels
    # (9, 8.95, 2, 2) are lower from the second robot down: r4's chain wins
    insert[("r3", "b")] = _price("b", 8.99)
    assert [m[2] for m in _chain(values=values, insert=insert)] == ["r2", "r4"]


@pytest.mark.parametrize("seed", [500])
def test_chains_in_the_simulator_never_worsen_lose_or_double_and_routes_stay_valid(seed: int) -> None:
    scenario = family_scenario("corridors", seed, 3, 8, mix="visit", obstacles=13)
    without = simulate(scenario.with_market(chains=False))
    chained = simulate(scenario)
    tasks = chained.document.tasks
    assert sorted(t.id for t in tasks) == sorted(t.id for t in scenario.tasks)
    assert all(t.status is TaskState.DONE and t.team for t in tasks)
    assert route_problems(scenario, chained.results) == []
    # a corridor world where a chain helps (measured: 2.3 % lower)
    assert chained.document.makespan < without.document.makespan - 0.1
