"""The driver kernel: what every driver of the state machines shares.

The simulator (:mod:`launch_scripts.drive.sim`), the zenoh driver
(:mod:`launch_scripts.runtime.live`) and the test harnesses all drive the same sans-I/O machines
(``start(now)``, ``handle(event, now) -> [Action]``).  What they must agree on lives here, once:

- :class:`Machine`, what a driver needs of an ``Auctioneer`` or a ``RobotAgent``;
- the ordering rule: at one instant messages come before peer events, and both before timers
  (:data:`MESSAGE` < :data:`PEER` < :data:`TIMER`; :func:`handled_before_timer`), so an auction
  round whose deadline is "now" closes only after every bid already sent has arrived;
- :class:`TimerHeap`, named one-shot timers per owner, where restarting a name replaces it;
- :func:`perform`, the one action interpreter: ``Send`` and ``Log`` go to the driver's
  :class:`Effects`, ``StartTimer``/``CancelTimer`` to its :class:`TimerHeap`, ``Persist`` (a
  journaling auctioneer's record, first in its list) to its :class:`Journal`.

Times are market seconds.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterable
from typing import Protocol

from protocol.actions import Action, CancelTimer, Event, Log, Persist, Send, StartTimer


class Machine(Protocol):
    """A sans-I/O state machine: the auctioneer or a robot agent."""

    def start(self, now: float) -> list[Action]: ...

    def handle(self, event: Event, now: float) -> list[Action]: ...


# --------------------------------------------------------------------------- the ordering rule

MESSAGE, PEER, TIMER = 0, 1, 2
"""Priorities at one instant, lower first: messages, then peer events, then timers."""


def handled_before_timer(at: float, priority: int, timer_at: float) -> bool:
    """Whether a message or peer event of ``priority`` at time ``at`` comes before a timer due at
    ``timer_at`` (same clock for both): earlier first; at a tie, by :data:`TIMER`'s priority."""
    return (at, priority) < (timer_at, TIMER)


# --------------------------------------------------------------------------- timers


PROMPT_TIMER_PREFIX = "prompt:"
"""Timers named so fire before every other timer due at the same instant (still after its
messages and peer events).  Receipted delivery re-sends on them: in the simulator, where messages
take no time, a lost frame is re-sent within the instant it was lost, before a deadline due at
that instant closes a round on it."""


class TimerHeap:
    """Named one-shot timers of several owners, by due time (market s).

    ``(owner, name)`` names a timer; starting a running name replaces it, cancelling removes it
    (lazy deletion: a replaced or cancelled entry is dropped when it reaches the top).  Timers due
    at the same time fire in the order they were started, the :data:`PROMPT_TIMER_PREFIX` ones
    first.
    """

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, int, str, str]] = []
        self._live: dict[tuple[str, str], int] = {}
        self._seq = itertools.count()

    def start(self, owner: str, name: str, at: float) -> None:
        seq = next(self._seq)
        self._live[(owner, name)] = seq
        rank = 0 if name.startswith(PROMPT_TIMER_PREFIX) else 1
        heapq.heappush(self._heap, (at, rank, seq, owner, name))

    def cancel(self, owner: str, name: str) -> None:
        self._live.pop((owner, name), None)

    def cancel_all(self, owner: str) -> None:
        """Cancel every timer of ``owner`` (a robot that died)."""
        for key in [key for key in self._live if key[0] == owner]:
            del self._live[key]

    def _drop_stale(self) -> None:
        while self._heap and self._live.get((self._heap[0][3], self._heap[0][4])) != self._heap[0][2]:
            heapq.heappop(self._heap)

    def next_at(self) -> float | None:
        """Market time of the earliest live timer, or ``None``."""
        self._drop_stale()
        return self._heap[0][0] if self._heap else None

    def pop(self) -> tuple[float, str, str]:
        """Remove and return ``(at, owner, name)`` of the earliest live timer."""
        self._drop_stale()
        at, _, _, owner, name = heapq.heappop(self._heap)
        del self._live[(owner, name)]
        return at, owner, name

    def armed(self, owner: str) -> dict[str, float]:
        """``owner``'s live timers: name -> due time (market s)."""
        due = {(o, n): at for at, _, seq, o, n in self._heap if self._live.get((o, n)) == seq}
        return {name: due[(o, name)] for o, name in self._live if o == owner}

    def __len__(self) -> int:
        return len(self._live)


# --------------------------------------------------------------------------- actions


class Effects(Protocol):
    """What a driver does with the actions that leave the machine: messages and log lines."""

    def send(self, owner: str, action: Send) -> None: ...

    def log_action(self, owner: str, action: Log) -> None: ...


class Journal(Protocol):
    """Where a journaling machine's records go (:class:`launch_scripts.drive.ledger.Ledger`, or a
    list in a test)."""

    def append(self, record: str, *, durable: bool) -> None: ...


class Timers(Protocol):
    """Where a driver's timers go: a :class:`TimerHeap`, or a recorder of what was asked of it."""

    def start(self, owner: str, name: str, at: float) -> None: ...

    def cancel(self, owner: str, name: str) -> None: ...


class UnknownActionError(TypeError):
    """A machine returned something that is not an action of :mod:`protocol.actions`."""


def perform(
    owner: str,
    actions: Iterable[Action],
    now: float,
    timers: Timers,
    effects: Effects,
    journal: Journal | None = None,
) -> None:
    """Carry out ``owner``'s ``actions`` at market time ``now``, in order (so a ``Persist``, which
    comes first, is written before anything else is done).

    A timer is never due before the instant it was started at (``StartTimer.at`` in the past means
    "now").  A ``Persist`` without a ``journal`` is an error: the machine was told to journal by
    a driver that keeps none.
    """
    for action in actions:  # the commonest kinds first (the kinds are disjoint)
        if isinstance(action, Send):
            effects.send(owner, action)
        elif isinstance(action, Log):
            effects.log_action(owner, action)
        elif isinstance(action, StartTimer):
            timers.start(owner, action.name, max(float(action.at), now))
        elif isinstance(action, CancelTimer):
            timers.cancel(owner, action.name)
        elif isinstance(action, Persist):
            if journal is None:
                raise UnknownActionError(
                    f"{owner} asked to persist a record, but this driver keeps no journal"
                )
            journal.append(action.record, durable=action.durable)
        else:
            raise UnknownActionError(f"{owner} returned an unknown action {action!r}")
