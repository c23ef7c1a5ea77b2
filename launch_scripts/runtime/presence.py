"""Who is present in the swarm, telling a peer's own departure from the hub's.

Liveliness tokens say who is there, but a client sees them only through the hub: when the hub
dies every token vanishes at once, and when it is back (on the same address) they all reappear.
:class:`Presence` turns raw token events into decided changes:

- an arrival is decided at once;
- a departure waits :data:`LOSS_GRACE` seconds: if the hub link closes meanwhile (zenoh reports
  the tokens' DELETEs about a millisecond *before* the transport event), the peer is *away*, not
  gone; a departure while the hub is away makes it away too;
- an away peer whose token returns never left (no change at all); one that has not returned
  :data:`REJOIN_GRACE` seconds after the hub came back is gone then.

After an outage, what a process held back (:class:`~launch_scripts.runtime.outbox.Outbox`) may
go out only once its receivers are back: a zenoh put reaches the subscribers present *now*, and
the clients reconnect one by one.  :meth:`Presence.ready_to_flush` is true :data:`FLUSH_DELAY`
seconds after every away peer is back (or given up); :meth:`Presence.settling`, until
:data:`SETTLE` seconds after that, long enough for the peers' own flushes to arrive.

Thread-safe: token events come from zenoh's threads, :meth:`Presence.due` is polled by whoever
acts on the changes.  Times are Unix seconds.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from launch_scripts.runtime.hub_link import HubLink

LOSS_GRACE = 0.2
"""Seconds a vanished token waits for a hub loss that would explain it."""
REJOIN_GRACE = 3.0
"""Seconds after the hub's return for away peers to come back: each client retries the hub at
most a second apart (``connect/retry``), then re-declares its token."""
FLUSH_DELAY = 0.2
"""Seconds after the last away peer returned before held frames go out (its subscriptions
travel with its token, and may trail it)."""
SETTLE = 1.0
"""Seconds after the last away peer returned for every peer's held frames to arrive."""


@dataclass(frozen=True, slots=True)
class Change:
    """``name`` joined (``present``) or is gone, as of Unix time ``at`` (when its token appeared
    or vanished; for a peer that did not come back with the hub, when the hub went away)."""

    name: str
    present: bool
    at: float


class Presence:
    """Decided presence of named peers (robots, the auctioneer), see the module docstring."""

    def __init__(
        self,
        link: HubLink,
        *,
        loss_grace: float = LOSS_GRACE,
        rejoin_grace: float = REJOIN_GRACE,
        flush_delay: float = FLUSH_DELAY,
        settle: float = SETTLE,
    ) -> None:
        self.link = link
        self.loss_grace = loss_grace
        self.rejoin_grace = rejoin_grace
        self.flush_delay = flush_delay
        self.settle = settle
        self._lock = threading.Lock()
        self.present: set[str] = set()
        """Peers decided present."""
        self._leaving: dict[str, float] = {}
        """Vanished tokens not decided yet: name -> Unix time of the DELETE."""
        self.away: set[str] = set()
        """Present peers whose token the hub's loss took away (still present as far as anyone acts)."""
        self._returned_at: float | None = None

    def token(self, name: str, up: bool, wall: float) -> list[Change]:
        """A token appeared (``up``) or vanished at Unix time ``wall``; the changes decided now."""
        with self._lock:
            if up:
                if name in self.away:
                    self.away.discard(name)
                    self._returned_at = wall
                    return []  # it never left, as far as anyone acts on it
                if self._leaving.pop(name, None) is not None:
                    self._returned_at = wall
                    return []  # back within the grace: it never left either
                if name in self.present:
                    return []
                self.present.add(name)
                return [Change(name, True, wall)]
            if name not in self.present:
                self._leaving.pop(name, None)
                return []
            if not self.link.connected:
                self.away.add(name)
            else:
                self._leaving[name] = wall
            return []

    def due(self, wall: float) -> list[Change]:
        """Departures decided by Unix time ``wall`` (see the module docstring)."""
        with self._lock:
            out: list[Change] = []
            for name, left in sorted(self._leaving.items(), key=lambda item: item[1]):
                if self.link.lost_between(left - self.loss_grace, left + self.loss_grace):
                    del self._leaving[name]
                    self.away.add(name)
                elif wall >= left + self.loss_grace and self.link.connected:
                    del self._leaving[name]
                    self.present.discard(name)
                    out.append(Change(name, False, left))
            back = self.link.restored_at
            if self.away and self.link.connected and back is not None and wall >= back + self.rejoin_grace:
                lost = self.link.lost_at or back
                for name in sorted(self.away):
                    self.present.discard(name)
                    out.append(Change(name, False, lost))
                self.away.clear()
                self._returned_at = wall
            return out

    def _quiet_since(self) -> float | None:
        """Since when the hub is back and no peer is away or leaving (``None``: not yet)."""
        if not self.link.connected or self.away or self._leaving:
            return None
        return max(self.link.restored_at or 0.0, self._returned_at or 0.0)

    def ready_to_flush(self, wall: float) -> bool:
        """Whether frames held during an outage may go out at Unix time ``wall``."""
        with self._lock:
            quiet = self._quiet_since()
            return quiet is not None and wall >= quiet + self.flush_delay

    def settling(self, wall: float) -> bool:
        """True after a hub outage began, until :data:`SETTLE` seconds after the hub and every
        away peer are back (always false before any outage)."""
        with self._lock:
            if self.link.outages == 0:
                return False
            quiet = self._quiet_since()
            return quiet is None or wall < quiet + self.settle
