"""Property tests over the auctioneer's states (h2 style).

1. Every (task state, message kind) pair: put a task in each lifecycle state, hand the auctioneer
   any message of each kind (Hypothesis draws the fields from small pools of real and bogus ids),
   and check that it never raises and either refuses the message with a reason (state unchanged)
   or moves only along the transition table.
2. Random event sequences (messages, timers, robots lost and back), then a cooperative swarm: the
   invariants hold at every step, and from wherever the random events left it, the market finishes
   with every task done, failed with a reason, or cancelled; none is done twice.
"""

from __future__ import annotations

from collections import Counter
from functools import cache

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from auctioneer.auctioneer import team_sizes
from auctioneer.lifecycle import (
    HELD_TASK_STATES,
    ROUND_TRANSITIONS,
    TASK_TRANSITIONS,
    TERMINAL_TASK_STATES,
    RoundState,
    TaskState,
)
from protocol.actions import Action, Log, PeerJoined, PeerLost, Rejected, TimerFired
from protocol.codec import MESSAGE_KINDS
from protocol.messages import Award, CallForBids, Message
from tests.support.auctioneer import SWARM, Market, push, sends, visit
from tests.support.strategies import messages

ROBOTS = ("r1", "r2", "r3")
ROBOT_POOL = [*ROBOTS, "r9", "auctioneer"]
TASK_POOL = ["t", "u", "p", "zz"]
AUCTION_POOL = ["a1", "a2", "a3", "a9"]
SWARM_POOL = [SWARM, SWARM, SWARM, "other"]


def tasks() -> list[object]:
    # t: a push one robot or a pair can do; u: a visit; p: released late
    return [push("t", solo_speed=0.5), visit("u"), visit("p", release_at=100.0)]


def _award_t(m: Market, pair: bool = False) -> None:
    if pair:
        m.reply("r2", "r1", "t")
        m.bid("r1", "t", 5.0, team=("r1", "r2"))
    else:
        m.bid("r1", "t", 5.0)
    m.fire("deadline")


def setup(state: str, **market: object) -> tuple[Market, str]:
    """A market whose task (the returned id) is in lifecycle state ``state``."""
    if state == "failed":
        m = Market(tasks(), ROBOTS, **{**market, "max_idle_rounds": 1})
        m.join(*ROBOTS)
        m.fire("deadline")
        return m, "t"
    if state == "cancelled":
        m = Market(tasks(), ROBOTS, cancellations={"t": 0.0}, **market)
        m.join(*ROBOTS)
        return m, "t"
    m = Market(tasks(), ROBOTS, **market)
    if state == "pending":
        m.join(*ROBOTS)
        return m, "p"
    m.join(*ROBOTS)
    if state == "open":
        return m, "t"
    pair = state.endswith("pair")
    _award_t(m, pair)
    if state.startswith("awarded"):
        if pair:
            m.ack("r1", "t")  # half acknowledged
        return m, "t"
    for robot in ("r1", "r2") if pair else ("r1",):
        m.ack(robot, "t", auction="a1")
    if state.startswith("committed"):
        return m, "t"
    m.progress("r1", "t", "started")
    if state.startswith("in_progress"):
        return m, "t"
    for robot in ("r1", "r2") if pair else ("r1",):
        m.progress(robot, "t", "done", time=5.0)
    return m, "t"


SETUPS = [
    "pending",
    "open",
    "awarded",
    "awarded_pair",
    "committed",
    "committed_pair",
    "in_progress",
    "in_progress_pair",
    "done",
    "done_pair",
    "failed",
    "cancelled",
]


def test_setups_reach_their_states() -> None:
    for name in SETUPS:
        m, task = setup(name)
        assert m.auctioneer.task_state(task).value == name.removesuffix("_pair")


def transitions(actions: list[Action]) -> list[tuple[str, str, str, str]]:
    return [
        (a.detail["task"], a.detail["from"], a.detail["event"], a.detail["to"])
        for a in actions
        if isinstance(a, Log) and a.event == "task_state"
    ]


def check_transitions(actions: list[Action]) -> None:
    for _, before, what, after in transitions(actions):
        assert TASK_TRANSITIONS[TaskState(before)][what] == TaskState(after), (before, what, after)  # type: ignore[index]
    for a in actions:
        if isinstance(a, Log) and a.event == "round_state":
            row = ROUND_TRANSITIONS[RoundState(a.detail["from"])]
            assert row[a.detail["event"]] == RoundState(a.detail["to"])  # type: ignore[index]


def refused(actions: list[Action]) -> list[Log]:
    return [a for a in actions if isinstance(a, Log) and a.event == "refused"]


@cache  # one strategy per kind: building (and validating) it anew for every draw was most of the cost
def any_message(kind: str) -> st.SearchStrategy[Message]:
    return messages(
        swarm=SWARM_POOL, robots=ROBOT_POOL, task_ids=TASK_POOL, auctions=AUCTION_POOL, kinds=[kind]
    )


@pytest.mark.parametrize("kind", MESSAGE_KINDS)
@pytest.mark.parametrize("state", SETUPS)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_state_and_message_kind(state: str, kind: str, data: st.DataObject) -> None:
    m, task = setup(state)
    before = m.auctioneer.task_state(task)
    counts = dict(m.auctioneer.refusals)
    msg = data.draw(any_message(kind))
    late = data.draw(st.sampled_from([0.0, 0.05, 1.0]))
    out = m.deliver(msg, at=m.now + late)  # must not raise
    check_transitions(out)
    after = m.auctioneer.task_state(task)
    rejections = refused(out)
    for log in rejections:
        assert log.detail["reason"] and log.detail["detail"]
    moves = [(b, e, a) for tid, b, e, a in transitions(out) if tid == task]
    if rejections:
        assert transitions(out) == [] and after is before  # a refused message changes nothing
    # the task moved along the table, from where it was to where it is
    path = [before.value] + [a for _, _, a in moves]
    assert all(b == path[i] for i, (b, _, _) in enumerate(moves))
    assert path[-1] == after.value
    if kind in ("call_for_bids", "team_invite", "award", "cancel"):
        assert [r.detail["reason"] for r in rejections] in (["unexpected_kind"], ["wrong_swarm"])
    if before in TERMINAL_TASK_STATES:
        assert after is before
    total = sum(m.auctioneer.refusals.values()) - sum(counts.values())
    assert total == len(rejections)


# --------------------------------------------------------------------------- random sequences


def last_call(m: Market) -> CallForBids | None:
    calls = [s.message for s in sends(m.history, "call_for_bids")]
    last = calls[-1] if calls else None
    return last if isinstance(last, CallForBids) else None


def current_awards(m: Market) -> list[Award]:
    auction = m.auctioneer.current_auction
    return [
        s.message
        for s in sends(m.history, "award")
        if isinstance(s.message, Award) and s.message.auction_id == auction
    ]


def check_invariants(m: Market) -> None:
    a = m.auctioneer
    check_transitions(m.history)
    assert sum(a.refusals.values()) == len(refused(m.history))
    alive = set(a.alive_robots)
    for tid in ("t", "u", "p"):
        state = a.task_state(tid)
        if state in HELD_TASK_STATES:
            # a held task is held by live robots only: a loss puts it back on the market
            assert set(a.task_team(tid)) <= alive
    done = Counter(
        log.detail["task"] for log in m.history if isinstance(log, Log) and log.event == "task_done"
    )
    assert all(n == 1 for n in done.values())
    results = a.results()
    for task in results["tasks"]:
        if task["status"] == "failed":
            assert task["reason"]
        if task["status"] == "done":
            assert task["finish_time"] is not None and task["team"]


def random_step(m: Market, data: st.DataObject) -> None:
    a = m.auctioneer
    auction = data.draw(st.one_of(st.just(a.current_auction or "a1"), st.sampled_from(AUCTION_POOL)))
    robot = data.draw(st.sampled_from(ROBOT_POOL[:4]))
    task = data.draw(st.sampled_from(TASK_POOL))
    step = data.draw(
        st.sampled_from(["bid", "pair", "reply", "ack", "progress", "timer", "lost", "joined", "any"])
    )
    if step == "bid":
        m.bid(robot, task, data.draw(st.floats(0, 20)), auction=auction)
    elif step == "pair":
        partner = data.draw(st.sampled_from(ROBOT_POOL[:4]))
        if data.draw(st.booleans()):
            m.reply(partner, robot, task, auction=auction)
        m.bid(robot, task, data.draw(st.floats(0, 20)), team=(robot, partner), auction=auction)
    elif step == "reply":
        m.reply(
            robot, data.draw(st.sampled_from(ROBOTS)), task, consent=data.draw(st.booleans()), auction=auction
        )
    elif step == "ack":
        awards = current_awards(m)
        if awards and data.draw(st.booleans()):
            award = data.draw(st.sampled_from(awards))
            robot = data.draw(st.sampled_from(award.plan.robots))
            task, auction = award.task_id, award.auction_id
        m.ack(robot, task, accepted=data.draw(st.booleans()), auction=auction)
    elif step == "progress":
        team = a.task_team(task) if task in ("t", "u", "p") else ()
        if team and data.draw(st.booleans()):
            robot = data.draw(st.sampled_from(team))
        m.progress(robot, task, data.draw(st.sampled_from(["started", "done", "failed"])))
    elif step == "timer":
        if m.timers:
            # mostly the next one due, as a driver would; sometimes any (a stale or early timer)
            due = sorted(m.timers, key=lambda n: (m.timers[n], n))
            name = data.draw(st.one_of(st.just(due[0]), st.sampled_from(due)))
            at = m.timers.pop(name)
            m.event(TimerFired(name=name), at)
    elif step == "lost":
        m.event(PeerLost(robot=robot))
    elif step == "joined":
        m.event(PeerJoined(robot=robot))
        m.join(robot)
    else:
        m.deliver(data.draw(any_message(data.draw(st.sampled_from(MESSAGE_KINDS)))))


def cooperate(m: Market, max_steps: int = 300) -> None:
    """A well-behaved swarm: everyone alive bids, partners consent, awards are acked, work is done."""
    a = m.auctioneer
    for _ in range(max_steps):
        if a.finished:
            return
        alive = list(a.alive_robots)
        call = last_call(m)
        if a.round_state is RoundState.ANNOUNCED and call is not None:
            for task in call.tasks:
                if a.task_state(task.id) is not TaskState.OPEN:
                    continue
                sizes = team_sizes(task, call.team_bids)
                if 1 in sizes:
                    for i, robot in enumerate(alive):
                        m.bid(robot, task.id, m.now + 1.0 + i)
                elif len(alive) >= 2:
                    m.reply(alive[1], alive[0], task.id)
                    m.bid(alive[0], task.id, m.now + 2.0, team=(alive[0], alive[1]))
            m.fire("deadline")
        elif a.round_state is RoundState.AWARDING:
            for award in current_awards(m):
                for robot in award.plan.robots:
                    if a.task_state(award.task_id) is TaskState.AWARDED:
                        m.ack(robot, award.task_id, auction=award.auction_id)
        else:
            held = [tid for tid in ("t", "u", "p") if a.task_state(tid) in HELD_TASK_STATES]
            if held:
                tid = held[0]
                for robot in a.task_team(tid):
                    m.progress(robot, tid, "done", time=m.now + 1.0, at=m.now + 1.0)
            elif m.timers:
                name, at = min(m.timers.items(), key=lambda item: (item[1], item[0]))
                del m.timers[name]
                m.event(TimerFired(name=name), at)
            else:
                pytest.fail(f"market stuck: {a.results()['tasks']}")
        check_invariants(m)
    pytest.fail("market did not finish")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), clearing=st.sampled_from(["sequential", "combinatorial"]))
def test_random_events_then_a_cooperative_swarm_finishes(data: st.DataObject, clearing: str) -> None:
    """From a fresh market or any lifecycle state, random events, then cooperation."""
    # generous idle limit: random robots that never bid would otherwise fail most tasks early
    market = {"clearing": clearing, "max_award_attempts": 3, "max_idle_rounds": 8}
    start = data.draw(st.sampled_from(["fresh", *SETUPS]))
    if start == "fresh":
        m = Market(tasks(), ROBOTS, **market)
        if data.draw(st.integers(0, 4)):
            m.join(*ROBOTS)
    else:
        m, _ = setup(start, **market)
    for _ in range(data.draw(st.integers(0, 30))):
        random_step(m, data)
        check_invariants(m)
    cooperate(m)
    results = m.auctioneer.results()
    statuses = {t["id"]: t["status"] for t in results["tasks"]}
    event(f"statuses {sorted(statuses.values())}")
    event(f"reauctions {sorted({r['cause'] for r in results['reauctions']})}")
    for t in results["tasks"]:
        if t["status"] == "failed":
            event(f"failed: {t['reason'].split(' (')[0]}")
    assert set(statuses.values()) <= {"done", "failed", "cancelled"}
    # a task fails only for a reason a cooperative swarm could not fix
    for t in results["tasks"]:
        if t["status"] == "failed":
            assert t["reason"]


def test_a_cooperative_swarm_does_everything() -> None:
    m = Market(tasks(), ROBOTS, clearing="combinatorial")
    m.join(*ROBOTS)
    cooperate(m)
    assert {t["status"] for t in m.auctioneer.results()["tasks"]} == {"done"}


@settings(max_examples=40, deadline=None)
@given(
    events=st.lists(
        st.one_of(
            st.builds(
                TimerFired,
                name=st.one_of(
                    st.text(max_size=12),
                    st.sampled_from(["join", "deadline:a1", "acks:a1", "release:zz", "cancel:u", "acks:a7"]),
                ),
            ),
            st.builds(PeerLost, robot=st.one_of(st.text(max_size=8), st.sampled_from(ROBOT_POOL))),
            st.builds(PeerJoined, robot=st.one_of(st.text(max_size=8), st.sampled_from(ROBOT_POOL))),
            st.builds(Rejected, sender_hint=st.text(max_size=20), reason=st.text(max_size=40)),
        ),
        max_size=12,
    ),
    start=st.sampled_from(SETUPS),
)
def test_local_events_with_any_content_never_break_the_market(events: list[object], start: str) -> None:
    m, _ = setup(start)
    for ev in events:
        m.event(ev, at=m.now + 0.1)  # type: ignore[arg-type]
        check_invariants(m)
    cooperate(m)
