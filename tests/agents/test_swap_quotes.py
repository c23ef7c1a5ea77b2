"""A robot's swap quotes in a trade round: each value is what giving up one task and then taking
on another would make its value (the oracle: :func:`agents.trading.value_with_swap` on the
schedule as it was), and with ``swap_candidates`` only the tasks it would insert most cheaply
are quoted for."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.robot import RobotAgent
from agents.routes import TIME_TOLERANCE
from agents.schedule import Schedule, single_job
from agents.trading import trial_copy, value_with_swap
from protocol.actions import Send
from protocol.messages import AUCTIONEER_ID, TradeCall, TradeQuote, VisitTask
from tests.support.agents import SPEEDS, STARTS, WORLD


def _visits(rng: random.Random, prefix: str, count: int) -> list[VisitTask]:
    found: list[VisitTask] = []
    while len(found) < count:
        p = (round(rng.uniform(0.5, 19.5), 2), round(rng.uniform(0.5, 19.5), 2))
        if WORLD.is_free(p):
            found.append(
                VisitTask(id=f"{prefix}{len(found)}", location=p, service_time=rng.choice([0.0, 0.5]))
            )
    return found


def _quote(
    seed: int, mine: int, others: int, candidates: int | None, objective: str
) -> tuple[TradeQuote, list[VisitTask], list[VisitTask], Schedule]:
    """Robot r1 holding ``mine`` visits quotes a trade round of them and ``others`` held by r2;
    with the quote, a copy of its schedule as it was."""
    rng = random.Random(seed)
    robot = RobotAgent("r1", "s", WORLD, STARTS["r1"], SPEEDS["r1"], swap_candidates=candidates)
    robot.start(0.0)
    held, foreign = _visits(rng, "m", mine), _visits(rng, "o", others)
    for task in held:
        job = single_job(task, "r1", 0.0)
        assert job is not None
        robot.schedule.commit(robot.schedule.best_insertion(job, objective, 0.0))  # type: ignore[arg-type]
    before = trial_copy(robot.schedule)
    call = TradeCall(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id="m1",
        trade_id="t1",
        tasks=(*held, *foreign),
        holders=("r1",) * len(held) + ("r2",) * len(foreign),
        deadline=1.0,
        objective=objective,  # type: ignore[arg-type]
        improve_routes=False,
        swaps=True,
    )
    sent = [a.message for a in robot.handle(call, 0.0) if isinstance(a, Send)]
    (quote,) = [m for m in sent if isinstance(m, TradeQuote)]
    return quote, held, foreign, before


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    mine=st.integers(1, 5),
    others=st.integers(1, 7),
    objective=st.sampled_from(["makespan", "total-time"]),
)
def test_every_swap_value_is_the_value_after_giving_up_then_taking_on(
    seed: int, mine: int, others: int, objective: str
) -> None:
    quote, held, foreign, before = _quote(seed, mine, others, None, objective)
    now = 0.0 - 2 * TIME_TOLERANCE  # the instant trades see: a hair before now
    got = {(p.give, p.take): p.value for p in quote.swap}
    assert set(got) == {(g.id, t.id) for g in held for t in foreign}
    for task in foreign:
        job = single_job(task, "r1", now)
        assert job is not None
        for give in held:
            value, _ = value_with_swap(before, give.id, job, objective, now)  # type: ignore[arg-type]
            assert got[(give.id, task.id)] == pytest.approx(max(0.0, value), abs=1e-9)
    # listed per task taken, then per task given, in the call's order
    order = [(p.take, p.give) for p in quote.swap]
    ids = [t.id for t in (*held, *foreign)]
    assert order == sorted(order, key=lambda tg: (ids.index(tg[0]), ids.index(tg[1])))


@pytest.mark.parametrize("candidates", [1, 3, 6])
def test_swap_candidates_are_the_tasks_it_would_insert_most_cheaply(candidates: int) -> None:
    quote, held, foreign, _ = _quote(7, 3, 8, candidates, "makespan")
    inserted = sorted((p.value, p.task_id) for p in quote.insert)
    expected = {task_id for _, task_id in inserted[:candidates]}
    assert {p.take for p in quote.swap} == expected
    assert len(quote.swap) == len(held) * candidates
    # the insert and release quotes themselves are not cut
    assert {p.task_id for p in quote.insert} == {t.id for t in foreign}
    assert {p.task_id for p in quote.release} == {t.id for t in held}


def test_swap_candidates_must_not_be_negative() -> None:
    with pytest.raises(ValueError, match="swap_candidates must be >= 0"):
        RobotAgent("r1", "s", WORLD, STARTS["r1"], SPEEDS["r1"], swap_candidates=-1)
