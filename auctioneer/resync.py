"""A restarted auctioneer's wait for its robots (see :mod:`auctioneer.auctioneer`, 5.): after a
``Resync`` it starts nothing new until every robot alive answered with a ``SyncReport`` (or
``ack_timeout`` passed), and each robot asked reconciles once, a late one too.

A component of :class:`auctioneer.auctioneer.Auctioneer` holding who it waits for and who still
owes an answer; the auctioneer sends the ``Resync`` and reconciles each report's holdings
(:func:`holds_current` says which holdings are still the robot's own).
"""

from __future__ import annotations

from collections.abc import Iterable

from auctioneer.lifecycle import HELD_TASK_STATES
from auctioneer.records import TaskRecord
from auctioneer.refusals import Refuse
from auctioneer.timers import RESYNC_TIMER
from protocol.actions import Action, CancelTimer, Log
from protocol.messages import Holding, SyncReport


class ResyncWait:
    """The robots a ``Resync`` waits for."""

    def __init__(self) -> None:
        self.pending: set[str] = set()
        """Robots whose ``SyncReport`` the market waits for before it starts anything new."""
        self.owed: set[str] = set()
        """Robots the last ``Resync`` asked that have not answered: each reconciles once (late too)."""

    @property
    def waiting(self) -> bool:
        return bool(self.pending)

    def begin(self, alive: Iterable[str]) -> bool:
        """Ask every robot of ``alive`` (a new ``Resync``); whether there is any to ask."""
        self.pending = set(alive)
        self.owed = set(self.pending)
        return bool(self.pending)

    def take(self, msg: SyncReport, term: int) -> None:
        """Take ``msg`` as its sender's one answer to the ``Resync`` of ``term`` (else refuse it)."""
        if msg.resync_term != term:
            raise Refuse("stale_sync", f"a report for term {msg.resync_term}, this is term {term}")
        if msg.sender not in self.owed:
            # an empty report would withdraw every task awarded to it, not as a failed attempt:
            # a robot answers one resync once, and a report nobody asked for takes nothing back
            raise Refuse("sync_not_asked", f"{msg.sender!r} was not asked to resync, or already did")
        self.owed.discard(msg.sender)

    def answered(self, robot: str) -> None:
        self.pending.discard(robot)

    def on_timer(self, out: list[Action]) -> None:
        """``ack_timeout`` passed: stop waiting for the robots that did not answer."""
        if self.pending:
            out.append(
                Log(
                    level="warning",
                    event="resync_unanswered",
                    detail={"robots": sorted(self.pending)},
                )
            )
            self.pending.clear()

    def prune(self, alive: Iterable[str], term: int, out: list[Action]) -> None:
        """Stop waiting for robots no longer alive; once nobody is left, the market is resynced."""
        if self.pending:
            self.pending &= set(alive)
            if not self.pending:
                out.append(CancelTimer(name=RESYNC_TIMER))
                out.append(Log(level="info", event="resynced", detail={"term": term}))


def holds_current(rec: TaskRecord | None, sender: str, holding: Holding) -> bool:
    """Whether ``holding`` of robot ``sender`` is the award the market has on record for it."""
    award = None if rec is None else rec.award
    return (
        rec is not None
        and award is not None
        and rec.state in HELD_TASK_STATES
        and not award.withdrawn
        and sender in award.plan.robots
        and award.auction_id == holding.auction_id
    )
