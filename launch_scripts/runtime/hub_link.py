"""Whether this process is connected to its hub, from zenoh's transport events.

A zenoh client reaches everyone through its hub (a router).  When the hub dies the client keeps
retrying it (``connect/retry`` in :mod:`launch_scripts.runtime.zenoh_config`) and, once the hub
is back on the same address, re-declares its subscriptions and liveliness tokens by itself
(measured with zenoh 1.10, over tcp, tls and unix sockets, after outages of 1 to 14 s).  What
the process must do itself is notice the outage: the tokens of every other process vanish at
once (their DELETEs arrive about a millisecond *before* the transport event), and whatever it
puts while the hub is away is lost.  :class:`HubLink` is the one record of the link that
:class:`~launch_scripts.runtime.presence.Presence` (who is really gone) and
:class:`~launch_scripts.runtime.outbox.Outbox` (what to send again) read.

A process that never saw a router (peers among themselves) is always "connected": there is no
hub whose loss could explain anything.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator

    import zenoh


class HubLink:
    """The state of this process's links to routers; updated from zenoh's callback threads.

    Times are Unix seconds from ``wall``.
    """

    def __init__(self, wall: Callable[[], float] = time.time) -> None:
        self._wall = wall
        self._lock = threading.Lock()
        self._routers = 0
        self._ever = False
        self.lost_at: float | None = None
        """When the last router link closed (``None`` while connected, or never lost)."""
        self.restored_at: float | None = None
        """When a router link opened again after the last loss."""
        self.outages = 0
        """How many times every router link closed."""

    def router(self, up: bool, wall: float | None = None) -> None:
        """A router transport opened (``up``) or closed."""
        at = self._wall() if wall is None else wall
        with self._lock:
            if up:
                self._routers += 1
                if self._routers == 1 and self._ever:
                    self.restored_at = at
                self._ever = True
            elif self._routers > 0:
                self._routers -= 1
                if self._routers == 0:
                    self.lost_at, self.restored_at = at, None
                    self.outages += 1

    @property
    def connected(self) -> bool:
        """True unless every router link this process had is closed."""
        with self._lock:
            return self._routers > 0 or not self._ever

    def lost_since(self, wall: float) -> bool:
        """Whether every router link closed at or after Unix time ``wall`` (and maybe reopened)."""
        with self._lock:
            return self.lost_at is not None and self.lost_at >= wall

    def lost_between(self, start: float, end: float) -> bool:
        """Whether the last loss of every router link happened between Unix times ``start`` and
        ``end``."""
        with self._lock:
            return self.lost_at is not None and start <= self.lost_at <= end

    def away_for(self, wall: float | None = None) -> float:
        """Seconds since the hub went away (0 while connected)."""
        with self._lock:
            if self._routers > 0 or not self._ever or self.lost_at is None:
                return 0.0
            return (self._wall() if wall is None else wall) - self.lost_at


def watch_hub_link(session: zenoh.Session, link: HubLink) -> AbstractContextManager[None]:
    """Feed ``link`` from ``session``'s transport events (the router links, present ones too)
    while the block runs."""
    import zenoh

    def on_event(event: zenoh.TransportEvent) -> None:
        if event.transport.whatami == zenoh.WhatAmI.ROUTER:
            link.router(event.kind == zenoh.SampleKind.PUT)

    @contextmanager
    def listening() -> Iterator[None]:
        listener = session.info.declare_transport_events_listener(on_event, history=True)
        try:
            yield
        finally:
            listener.undeclare()  # type: ignore[no-untyped-call]

    return listening()
