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
    round_allows,
    task_allows,
)
from protocol.codec import ProtocolError

TASK_PAIRS = list(itertools.product(TaskState, TaskEvent))
ROUND_PAIRS = list(itertools.product(RoundState, RoundEvent))


@pytest.mark.parametrize(("state", "event"), TASK_PAIRS)
def test_every_task_pair_lands_in_a_state_or_is_refused_with_a_reason(
    state: TaskState, event: TaskEvent
) -> None:
    if task_allows(state, event):
        assert next_task_state(state, event) in TaskState
    else:
        with pytest.raises(TransitionRefused) as info:
            next_task_state(state, event)
        assert info.value.reason and info.value.state == state and info.value.event == event
        assert state.value in str(info.value) and event.value in str(info.value)
        assert isinstance(info.value, ProtocolError)


@pytest.mark.parametrize(("state", "event"), ROUND_PAIRS)
def test_every_round_pair_lands_in_a_state_or_is_refused_with_a_reason(
    state: RoundState, event: RoundEvent
) -> None:
    if round_allows(state, event):
        assert next_round_state(state, event) in RoundState
    else:
        with pytest.raises(TransitionRefused) as info:
            next_round_state(state, event)
        assert info.value.reason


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
