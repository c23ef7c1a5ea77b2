"""Every rule of the auction's state, in two tables (after h11's ``_state.py``).

Two machines run side by side:

- an **auction round** (one call for bids): ``ANNOUNCED`` (collecting bids and team replies) ->
  ``CLEARING`` (winner determination, instantaneous) -> ``AWARDING`` (awaiting acks) ->
  ``CLOSED``; a round with nothing to award goes straight from ``CLEARING`` to ``CLOSED``;
- a **task**: ``PENDING`` (not yet released, or a withdrawn push waiting to hear where its box
  was left) -> ``OPEN`` (in the market) -> ``AWARDED`` (awards
  sent) -> ``COMMITTED`` (every awarded robot acknowledged) -> ``IN_PROGRESS`` -> ``DONE``; it
  goes back to ``OPEN`` when an award is refused or not acknowledged in time, when a holder
  reports failure, or when a holder is lost; it ends ``FAILED`` when the market gives up on it and
  ``CANCELLED`` when it is withdrawn.

``ROUND_TRANSITIONS[state][event]`` and ``TASK_TRANSITIONS[state][event]`` give the next state; a
pair missing from a table is not allowed, and :func:`next_round_state` / :func:`next_task_state`
raise :class:`TransitionRefused` with a stable reason code (``"late_bid"``, ``"task_finished"``...)
that the auctioneer logs and counts.  Whether an ack is the last one or a done report completes the
team is the auctioneer's to say (``ACK`` vs ``ALL_ACKED``, ``DONE`` vs ``ALL_DONE``); which state
that leads to is the table's.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum
from types import MappingProxyType
from typing import TypeVar

from protocol.codec import ProtocolError


class RoundState(StrEnum):
    ANNOUNCED = "announced"
    CLEARING = "clearing"
    AWARDING = "awarding"
    CLOSED = "closed"


class RoundEvent(StrEnum):
    BID = "bid"
    TEAM_REPLY = "team_reply"
    DEADLINE = "deadline"
    AWARDS_SENT = "awards_sent"
    NOTHING_TO_AWARD = "nothing_to_award"
    ACK = "ack"
    SETTLED = "settled"
    """Every award of the round was committed or withdrawn."""
    ACK_TIMEOUT = "ack_timeout"


class TaskState(StrEnum):
    PENDING = "pending"
    OPEN = "open"
    AWARDED = "awarded"
    COMMITTED = "committed"
    IN_PROGRESS = "in_progress"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


class TaskEvent(StrEnum):
    RELEASE = "release"
    BID = "bid"
    TEAM_REPLY = "team_reply"
    AWARD = "award"
    IDLE_ROUND = "idle_round"
    """A round closed without a valid bid for the task."""
    GIVE_UP = "give_up"
    """No robot can do it, it stayed idle too long, or too many awards fell through."""
    ACK = "ack"
    """One awarded robot accepted; others have not yet."""
    ALL_ACKED = "all_acked"
    REFUSAL = "refusal"
    ACK_TIMEOUT = "ack_timeout"
    STARTED = "started"
    DONE = "done"
    """One holder reported done; others have not yet."""
    ALL_DONE = "all_done"
    REPORTED_FAILED = "reported_failed"
    ROBOT_LOST = "robot_lost"
    CANCEL = "cancel"
    TRADE = "trade"
    """Its holder released it in a trade; the buyer has been sent the award."""
    AWAIT_BOX = "await_box"
    """Withdrawn after it started: off the market until its holders say where its box was left."""


TERMINAL_TASK_STATES: frozenset[TaskState] = frozenset(
    {TaskState.DONE, TaskState.FAILED, TaskState.CANCELLED}
)
HELD_TASK_STATES: frozenset[TaskState] = frozenset(
    {TaskState.AWARDED, TaskState.COMMITTED, TaskState.IN_PROGRESS}
)
"""States in which robots hold the task (it is in their schedules)."""


_S = TypeVar("_S")
_E = TypeVar("_E")


def _frozen(table: dict[_S, dict[_E, _S]]) -> Mapping[_S, Mapping[_E, _S]]:
    return MappingProxyType({state: MappingProxyType(row) for state, row in table.items()})


_R, _RE = RoundState, RoundEvent
ROUND_TRANSITIONS: Mapping[RoundState, Mapping[RoundEvent, RoundState]] = _frozen(
    {
        _R.ANNOUNCED: {
            _RE.BID: _R.ANNOUNCED,
            _RE.TEAM_REPLY: _R.ANNOUNCED,
            _RE.DEADLINE: _R.CLEARING,
        },
        _R.CLEARING: {
            _RE.AWARDS_SENT: _R.AWARDING,
            _RE.NOTHING_TO_AWARD: _R.CLOSED,
        },
        _R.AWARDING: {
            _RE.ACK: _R.AWARDING,
            _RE.SETTLED: _R.CLOSED,
            _RE.ACK_TIMEOUT: _R.CLOSED,
        },
        _R.CLOSED: {},
    }
)

_T, _TE = TaskState, TaskEvent
_HOLDER_EVENTS = {
    _TE.REPORTED_FAILED: _T.OPEN,
    _TE.ROBOT_LOST: _T.OPEN,
    _TE.CANCEL: _T.CANCELLED,
}
TASK_TRANSITIONS: Mapping[TaskState, Mapping[TaskEvent, TaskState]] = _frozen(
    {
        _T.PENDING: {_TE.RELEASE: _T.OPEN, _TE.CANCEL: _T.CANCELLED, _TE.GIVE_UP: _T.FAILED},
        _T.OPEN: {
            _TE.BID: _T.OPEN,
            _TE.TEAM_REPLY: _T.OPEN,
            _TE.AWARD: _T.AWARDED,
            _TE.IDLE_ROUND: _T.OPEN,
            _TE.GIVE_UP: _T.FAILED,
            _TE.CANCEL: _T.CANCELLED,
            _TE.AWAIT_BOX: _T.PENDING,
        },
        _T.AWARDED: {
            _TE.ACK: _T.AWARDED,
            _TE.ALL_ACKED: _T.COMMITTED,
            _TE.REFUSAL: _T.OPEN,
            _TE.ACK_TIMEOUT: _T.OPEN,
            # one robot of a pair may start (or finish its part) before its partner's ack arrives
            _TE.STARTED: _T.AWARDED,
            _TE.DONE: _T.AWARDED,
            **_HOLDER_EVENTS,
        },
        _T.COMMITTED: {
            _TE.TRADE: _T.AWARDED,
            _TE.STARTED: _T.IN_PROGRESS,
            _TE.DONE: _T.IN_PROGRESS,
            _TE.ALL_DONE: _T.DONE,
            **_HOLDER_EVENTS,
        },
        _T.IN_PROGRESS: {
            _TE.STARTED: _T.IN_PROGRESS,
            _TE.DONE: _T.IN_PROGRESS,
            _TE.ALL_DONE: _T.DONE,
            **_HOLDER_EVENTS,
        },
        _T.DONE: {},
        _T.FAILED: {},
        _T.CANCELLED: {},
    }
)


class TransitionRefused(ProtocolError):
    """An event the table does not allow in the current state.

    ``reason`` is a stable code for counting; ``state`` and ``event`` say what was refused.
    """

    def __init__(self, reason: str, machine: str, state: str, event: str) -> None:
        super().__init__(reason, f"{machine} in state {state!r} does not accept {event!r}")
        self.state = state
        self.event = event


_ROUND_REFUSALS: dict[tuple[RoundState, RoundEvent], str] = {
    **{(s, _RE.BID): "late_bid" for s in (_R.CLEARING, _R.AWARDING)},
    (_R.CLOSED, _RE.BID): "closed_auction",
    **{(s, _RE.TEAM_REPLY): "late_team_reply" for s in (_R.CLEARING, _R.AWARDING)},
    (_R.CLOSED, _RE.TEAM_REPLY): "closed_auction",
    **{(s, _RE.ACK): "ack_not_awarded" for s in (_R.ANNOUNCED, _R.CLEARING)},
    (_R.CLOSED, _RE.ACK): "late_ack",
}

_PROGRESS = (_TE.STARTED, _TE.DONE, _TE.ALL_DONE, _TE.REPORTED_FAILED)
_ACKS = (_TE.ACK, _TE.ALL_ACKED, _TE.REFUSAL)


def _task_refusal(state: TaskState, event: TaskEvent) -> str:
    if state in TERMINAL_TASK_STATES:
        return "task_finished"
    if event in (_TE.BID, _TE.TEAM_REPLY):
        return "task_not_open"
    if event in _ACKS:
        return "ack_not_awarded"
    if event in _PROGRESS:
        return "progress_not_holder"
    return "not_allowed"


def next_round_state(state: RoundState, event: RoundEvent) -> RoundState:
    """The round's state after ``event``, or :class:`TransitionRefused`."""
    try:
        return ROUND_TRANSITIONS[state][event]
    except KeyError:
        reason = _ROUND_REFUSALS.get((state, event), "not_allowed")
        raise TransitionRefused(reason, "auction round", state, event) from None


def next_task_state(state: TaskState, event: TaskEvent) -> TaskState:
    """The task's state after ``event``, or :class:`TransitionRefused`."""
    try:
        return TASK_TRANSITIONS[state][event]
    except KeyError:
        raise TransitionRefused(_task_refusal(state, event), "task", state, event) from None
