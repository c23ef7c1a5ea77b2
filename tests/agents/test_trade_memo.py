"""A robot's trade quotes with what it already worked out: asked again about an unchanged
schedule it answers as a robot asked for the first time; once its schedule changes it prices
anew; a capped swap round ranks and floors as the full quote does.

The oracles are robots that never answered a call before (no memo), and the contract of capped
quotes (:mod:`auctioneer.trade_caps`): every quote left out is above the cap, the rest are the
full quote's, the swap candidates are the full quote's, and the floor is the least exact bound
(:class:`agents.insertion_bound.MakespanBound`) of what was left out.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.insertion_bound import MakespanBound
from agents.price_book import PriceBook
from agents.robot import RobotAgent
from agents.routes import TIME_TOLERANCE, Geometry
from agents.schedule import single_job
from agents.trade_memo import ScheduleState, TradeMemo
from agents.trading import schedule_without
from protocol.actions import Send
from protocol.messages import AUCTIONEER_ID, TradeCall, TradeQuote, VisitTask
from tests.support.market_runs import visit_only

_SCENARIO = visit_only(3, 3, 24)
_GEOMETRY = Geometry(_SCENARIO.world)
_TASKS: list[VisitTask] = [t.to_task() for t in _SCENARIO.tasks]  # type: ignore[misc]
_NOW = -2 * TIME_TOLERANCE  # the instant a trade call at 0 s sees


def _robot(held: list[int], candidates: int | None) -> RobotAgent:
    spec = _SCENARIO.robots[0]
    robot = RobotAgent(
        spec.id, "s", _SCENARIO.world, tuple(spec.position), spec.speed, geometry=_GEOMETRY,
        swap_candidates=candidates,
    )  # fmt: skip
    robot.start(0.0)
    for k in held:
        job = single_job(_TASKS[k], spec.id, 0.0)
        assert job is not None
        robot.schedule.commit(robot.schedule.best_insertion(job, "makespan", 0.0))
    return robot


def _ask(robot: RobotAgent, held: list[int], trade: str, cap: float | None, swaps: bool) -> TradeQuote:
    others = [k for k in range(len(_TASKS)) if k not in held]
    call = TradeCall(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id=f"m{trade}",
        trade_id=trade,
        tasks=tuple(_TASKS[k] for k in (*held, *others)),
        holders=(robot.robot_id,) * len(held) + ("r9",) * len(others),
        deadline=1.0,
        objective="makespan",
        improve_routes=True,
        swaps=swaps,
        insert_cap=cap,
    )
    (quote,) = [
        m for a in robot.handle(call, 0.0) if isinstance(a, Send) and isinstance(m := a.message, TradeQuote)
    ]
    return quote


def _entries(quote: TradeQuote) -> tuple[object, ...]:
    return (quote.value, quote.release, quote.insert, quote.swap, quote.floor)


@settings(max_examples=25, deadline=None)
@given(
    held=st.lists(st.integers(0, 23), min_size=1, max_size=6, unique=True),
    cap_at=st.floats(0.0, 1.0),
    swaps=st.booleans(),
    candidates=st.sampled_from([None, 2, 5]),
)
def test_asked_again_it_answers_as_a_robot_asked_first(
    held: list[int], cap_at: float, swaps: bool, candidates: int | None
) -> None:
    robot = _robot(held, candidates)
    first = _ask(robot, held, "t1", None, swaps)
    values = sorted(p.value for p in first.insert)
    cap = values[int(cap_at * (len(values) - 1))] if values else None
    again = _ask(robot, held, "t2", cap, swaps)  # the memo's answers, the route already improved
    fresh = _robot(held, candidates)
    _ask(fresh, held, "t1", None, False)  # the same route improvement, nothing else remembered
    fresh._trade_memo, fresh._price_book = TradeMemo(), PriceBook()
    assert _entries(again) == _entries(_ask(fresh, held, "t2", cap, swaps))
    # a changed schedule: priced anew, as a robot that has that schedule from the start
    extra = next(k for k in range(24) if k not in held)
    job = single_job(_TASKS[extra], robot.robot_id, 0.0)
    assert job is not None
    robot.schedule.commit(robot.schedule.best_insertion(job, "makespan", 0.0))
    after = _ask(robot, [*held, extra], "t3", None, swaps)
    other = _robot([*held, extra], candidates)
    other.schedule.legs[:] = robot.schedule.legs
    assert _entries(after) == _entries(_ask(other, [*held, extra], "t3", None, swaps))


@settings(max_examples=25, deadline=None)
@given(
    held=st.lists(st.integers(0, 23), min_size=1, max_size=6, unique=True),
    cap_at=st.floats(0.0, 1.0),
    candidates=st.sampled_from([1, 3, 8]),
)
def test_a_capped_swap_round_ranks_and_floors_as_the_full_quote(
    held: list[int], cap_at: float, candidates: int
) -> None:
    full = _ask(_robot(held, candidates), held, "t1", None, True)
    values = sorted(p.value for p in full.insert)
    cap = values[int(cap_at * (len(values) - 1))]
    robot = _robot(held, candidates)
    cut = _ask(robot, held, "t1", cap, True)
    schedule = robot.schedule
    kept = {p.task_id: p for p in cut.insert}
    inserts_out = [p for p in full.insert if p.task_id not in kept]
    assert all(kept[p.task_id] == p for p in full.insert if p.task_id in kept)
    assert all(p.value > cap for p in inserts_out)
    swaps_kept = {(p.give, p.take): p for p in cut.swap}
    swaps_out = [p for p in full.swap if (p.give, p.take) not in swaps_kept]
    assert all(swaps_kept[(p.give, p.take)] == p for p in full.swap if (p.give, p.take) in swaps_kept)
    assert set(swaps_kept) <= {(p.give, p.take) for p in full.swap}  # the same candidates
    assert all(p.value > cap for p in swaps_out)
    by_id = {t.id: t for t in _TASKS}
    bound = MakespanBound(schedule, _NOW)
    left = [bound.of_task(by_id[p.task_id], _NOW) for p in inserts_out]
    for p in swaps_out:
        without = schedule_without(schedule, p.give, _NOW)
        left.append(MakespanBound(without, _NOW).of_task(by_id[p.take], _NOW))
    assert cut.floor == (max(0.0, min(left)) if left else None)


def test_a_state_holds_only_for_the_same_schedule_unchanged() -> None:
    robot = _robot([0, 1], None)
    schedule = robot.schedule
    state = ScheduleState.of(schedule)
    assert state.holds_for(schedule)
    assert not state.holds_for(_robot([0, 1], None).schedule)  # equal, not the same
    schedule.mark_started(schedule.legs[0].task_id)
    assert not state.holds_for(schedule)
    state = ScheduleState.of(schedule)
    schedule.legs[1] = schedule.legs[1]
    assert state.holds_for(schedule)
    schedule.remove(schedule.legs[1].task_id, 0.0)
    assert not state.holds_for(schedule)
