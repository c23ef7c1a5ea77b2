"""The transition tables themselves: every (state, event) pair, exhaustively."""

from __future__ import annotations

import itertools

import pytest

from auctioneer.lifecycle import (
    HELD_TASK_STATES,
    ROUND_TRANSITIONS,
    TASK_TRANSITIONS,
    TERMINAL_TASK_STATES,
    RoundEvent,
    RoundState,
    TaskEvent,
    TaskState,
    TransitionRefused,
    next_round_state,
    next_task_state,
)
from protocol.codec import ProtocolError

TASK_PAIRS = list(itertools.product(TaskState, TaskEvent))
ROUND_PAIRS = list(itertools.product(RoundState, RoundEvent))


def _table(text: str) -> dict[tuple[str, str], str]:
    rows = (line.split() for line in text.strip().splitlines())
    return {(state, event): after for state, event, after in rows}


# The lifecycle as docs/CONTRACTS.md describes it, written out: (state, event) -> next state.
# Every pair not listed is refused.
EXPECTED_TASK = _table(
    """
    pending release open
    pending cancel cancelled
    pending give_up failed
    open await_box pending
    open bid open
    open team_reply open
    open award awarded
    open idle_round open
    open give_up failed
    open cancel cancelled
    awarded ack awarded
    awarded all_acked committed
    awarded refusal open
    awarded ack_timeout open
    awarded started awarded
    awarded done awarded
    awarded reported_failed open
    awarded robot_lost open
    awarded cancel cancelled
    committed trade awarded
    committed started in_progress
    committed done in_progress
    committed all_done done
    committed reported_failed open
    committed robot_lost open
    committed cancel cancelled
    in_progress started in_progress
    in_progress done in_progress
    in_progress all_done done
    in_progress reported_failed open
    in_progress robot_lost open
    in_progress cancel cancelled
    """
)
EXPECTED_ROUND = _table(
    """
    announced bid announced
    announced team_reply announced
    announced deadline clearing
    clearing awards_sent awarding
    clearing nothing_to_award closed
    awarding ack awarding
    awarding settled closed
    awarding ack_timeout closed
    """
)
# Refusal codes the auctioneer counts (results "refusals"), for the round's refused pairs.
EXPECTED_ROUND_REFUSALS = {
    ("clearing", "bid"): "late_bid",
    ("awarding", "bid"): "late_bid",
    ("closed", "bid"): "closed_auction",
    ("clearing", "team_reply"): "late_team_reply",
    ("awarding", "team_reply"): "late_team_reply",
    ("closed", "team_reply"): "closed_auction",
    ("announced", "ack"): "ack_not_awarded",
    ("clearing", "ack"): "ack_not_awarded",
    ("closed", "ack"): "late_ack",
}


def _expected_task_refusal(state: str, event: str) -> str:
    if state in ("done", "failed", "cancelled"):
        return "task_finished"
    if event in ("bid", "team_reply"):
        return "task_not_open"
    if event in ("ack", "all_acked", "refusal"):
        return "ack_not_awarded"
    if event in ("started", "done", "all_done", "reported_failed"):
        return "progress_not_holder"
    return "not_allowed"


def test_the_tables_allow_exactly_the_documented_pairs() -> None:
    assert len(EXPECTED_TASK) == 32 and len(EXPECTED_ROUND) == 8
    task_allowed = {(s.value, e.value) for s, row in TASK_TRANSITIONS.items() for e in row}
    round_allowed = {(s.value, e.value) for s, row in ROUND_TRANSITIONS.items() for e in row}
    assert task_allowed == set(EXPECTED_TASK)
    assert round_allowed == set(EXPECTED_ROUND)


@pytest.mark.parametrize(("state", "event"), TASK_PAIRS)
def test_every_task_pair_lands_in_its_state_or_is_refused_with_its_reason(
    state: TaskState, event: TaskEvent
) -> None:
    expected = EXPECTED_TASK.get((state.value, event.value))
    if expected is not None:
        assert next_task_state(state, event) == TaskState(expected)
    else:
        with pytest.raises(TransitionRefused) as info:
            next_task_state(state, event)
        assert info.value.reason == _expected_task_refusal(state.value, event.value)
        assert info.value.state == state and info.value.event == event
        assert state.value in str(info.value) and event.value in str(info.value)
        assert isinstance(info.value, ProtocolError)


@pytest.mark.parametrize(("state", "event"), ROUND_PAIRS)
def test_every_round_pair_lands_in_its_state_or_is_refused_with_its_reason(
    state: RoundState, event: RoundEvent
) -> None:
    expected = EXPECTED_ROUND.get((state.value, event.value))
    if expected is not None:
        assert next_round_state(state, event) == RoundState(expected)
    else:
        with pytest.raises(TransitionRefused) as info:
            next_round_state(state, event)
        assert info.value.reason == EXPECTED_ROUND_REFUSALS.get((state.value, event.value), "not_allowed")


def test_tables_cover_every_state() -> None:
    assert set(TASK_TRANSITIONS) == set(TaskState)
    assert set(ROUND_TRANSITIONS) == set(RoundState)


def test_tables_are_read_only() -> None:
    with pytest.raises(TypeError):
        TASK_TRANSITIONS[TaskState.OPEN][TaskEvent.RELEASE] = TaskState.DONE  # type: ignore[index]


def test_terminal_task_states_have_no_way_out() -> None:
    for state in TERMINAL_TASK_STATES:
        assert not TASK_TRANSITIONS[state]
    assert not ROUND_TRANSITIONS[RoundState.CLOSED]


def _reachable(table: object, start: object) -> set[object]:
    seen, todo = {start}, [start]
    while todo:
        for nxt in table[todo.pop()].values():  # type: ignore[index]
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def test_every_task_state_is_reachable_and_every_task_can_end() -> None:
    assert _reachable(TASK_TRANSITIONS, TaskState.PENDING) == set(TaskState)
    for state in TaskState:
        assert _reachable(TASK_TRANSITIONS, state) & TERMINAL_TASK_STATES


def test_every_round_state_is_reachable_and_every_round_closes() -> None:
    assert _reachable(ROUND_TRANSITIONS, RoundState.ANNOUNCED) == set(RoundState)
    for state in RoundState:
        assert RoundState.CLOSED in _reachable(ROUND_TRANSITIONS, state)


def test_a_task_can_be_cancelled_until_it_ends() -> None:
    for state in set(TaskState) - TERMINAL_TASK_STATES:
        assert next_task_state(state, TaskEvent.CANCEL) is TaskState.CANCELLED


@pytest.mark.parametrize("event", [TaskEvent.ROBOT_LOST, TaskEvent.REPORTED_FAILED, TaskEvent.CANCEL])
def test_a_held_task_can_always_be_taken_back(event: TaskEvent) -> None:
    for state in HELD_TASK_STATES:
        assert next_task_state(state, event) in (TaskState.OPEN, TaskState.CANCELLED)


def test_awards_that_fall_through_go_back_to_auction() -> None:
    for event in (TaskEvent.REFUSAL, TaskEvent.ACK_TIMEOUT, TaskEvent.ROBOT_LOST):
        assert next_task_state(TaskState.AWARDED, event) is TaskState.OPEN


def test_done_needs_a_commitment() -> None:
    for state in TaskState:
        if TASK_TRANSITIONS[state].get(TaskEvent.ALL_DONE) is TaskState.DONE:
            assert state in (TaskState.COMMITTED, TaskState.IN_PROGRESS)


@pytest.mark.parametrize(
    ("state", "event", "reason"),
    [
        (RoundState.AWARDING, RoundEvent.BID, "late_bid"),
        (RoundState.CLEARING, RoundEvent.BID, "late_bid"),
        (RoundState.CLOSED, RoundEvent.BID, "closed_auction"),
        (RoundState.CLOSED, RoundEvent.ACK, "late_ack"),
        (RoundState.ANNOUNCED, RoundEvent.ACK, "ack_not_awarded"),
        (RoundState.AWARDING, RoundEvent.TEAM_REPLY, "late_team_reply"),
    ],
)
def test_round_refusal_reasons(state: RoundState, event: RoundEvent, reason: str) -> None:
    with pytest.raises(TransitionRefused) as info:
        next_round_state(state, event)
    assert info.value.reason == reason


@pytest.mark.parametrize(
    ("state", "event", "reason"),
    [
        (TaskState.DONE, TaskEvent.DONE, "task_finished"),
        (TaskState.CANCELLED, TaskEvent.BID, "task_finished"),
        (TaskState.AWARDED, TaskEvent.BID, "task_not_open"),
        (TaskState.OPEN, TaskEvent.STARTED, "progress_not_holder"),
        (TaskState.OPEN, TaskEvent.ACK, "ack_not_awarded"),
        (TaskState.PENDING, TaskEvent.AWARD, "not_allowed"),
    ],
)
def test_task_refusal_reasons(state: TaskState, event: TaskEvent, reason: str) -> None:
    with pytest.raises(TransitionRefused) as info:
        next_task_state(state, event)
    assert info.value.reason == reason
