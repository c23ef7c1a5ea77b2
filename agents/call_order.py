"""Calls for bids in the order a robot can price them.  Live transports do not order messages
on different keys, so a call may arrive before what it builds on:

- a call of changes only (``CallForBids.since``) before the earlier call it names: it waits
  for that call and is handled right after it;
- a call that went out with an award of mine (``CallForBids.after_awards``) before that award:
  it waits for the award (whose ``reprice_in`` names it), since I price it, and answer its
  invitations, on my schedule with the awarded task.

A component of :class:`agents.robot.RobotAgent` holding the calls and awards that wait; it reads
the robot's remembered calls (shared, not copied) and hands each call that may go ahead to the
robot's handler, in order.  At most :data:`~agents.auctions.KEEP_AUCTIONS` wait of each kind.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from agents.auctions import KEEP_AUCTIONS, Auction
from agents.outbox import Outbox
from protocol.messages import Award, CallForBids


class CallOrder:
    """The calls and awards of ``robot_id`` that wait for each other; ``remembered``: the robot's
    calls by auction id (it adds them as it handles them)."""

    def __init__(self, robot_id: str, remembered: Mapping[str, Auction]) -> None:
        self.robot_id = robot_id
        self._auctions = remembered
        self._calls_after_award: dict[str, CallForBids] = {}
        """Calls that name me in ``after_awards`` whose award has not arrived: handled with it."""
        self._awards_before_call: set[str] = set()
        """Calls named by an award's ``reprice_in`` that have not arrived yet."""
        self._calls_without_base: dict[str, list[CallForBids]] = {}
        """Calls of changes only, by the earlier call they name (``since``), which has not arrived."""

    def base_of(self, cfb: CallForBids) -> Auction | None:
        """The earlier ordinary call ``cfb.since`` names, if I have it."""
        base = self._auctions.get(cfb.since) if cfb.since is not None else None
        return base if base is not None and not base.held else None

    def on_call(self, out: Outbox, cfb: CallForBids, handle: Callable[[CallForBids], None]) -> None:
        """``handle`` ``cfb`` now, or once what it waits for is here."""
        if cfb.since is not None and self.base_of(cfb) is None:
            # it carries only the changes since a call I do not have (yet): handled with it
            if sum(map(len, self._calls_without_base.values())) < KEEP_AUCTIONS:
                self._calls_without_base.setdefault(cfb.since, []).append(cfb)
            out.log("info", "call_base_missing", auction=cfb.auction_id, since=cfb.since)
            return
        waits = self.robot_id in cfb.after_awards and cfb.auction_id not in self._awards_before_call
        if waits and len(self._calls_after_award) < KEEP_AUCTIONS:
            self._calls_after_award[cfb.auction_id] = cfb
            return
        self._awards_before_call.discard(cfb.auction_id)
        self._handle_call(out, cfb, handle)

    def after_award(self, out: Outbox, award: Award, handle: Callable[[CallForBids], None]) -> None:
        """``handle`` the call this award was sent with, if it is here and waited for the award."""
        if award.reprice_in is None:
            return
        waiting = self._calls_after_award.pop(award.reprice_in, None)
        if waiting is not None:
            self._handle_call(out, waiting, handle)
        elif award.reprice_in not in self._auctions and len(self._awards_before_call) < KEEP_AUCTIONS:
            self._awards_before_call.add(award.reprice_in)

    def _handle_call(self, out: Outbox, cfb: CallForBids, handle: Callable[[CallForBids], None]) -> None:
        """``handle`` ``cfb``, then the calls that waited for it (``CallForBids.since``)."""
        handle(cfb)
        for waiting in self._calls_without_base.pop(cfb.auction_id, ()):
            self.on_call(out, waiting, handle)
