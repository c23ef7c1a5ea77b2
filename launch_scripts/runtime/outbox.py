"""What a process sends while its hub is away, and again once it is back.

A zenoh client's ``put`` while no router link is open reaches nobody, and the frames put shortly
before the hub died may have died with it (in its queues, or written to a socket whose other end
was already gone).  :class:`Outbox` wraps the ``put``:

- while the hub is away (:class:`~launch_scripts.runtime.hub_link.HubLink`) frames are held, in
  order, up to :data:`MAX_HELD` (the oldest are dropped beyond it, and counted);
- every frame sent is remembered for ``resend_window`` seconds (the link lease: a hung hub is
  noticed only when it expires);
- once the hub is back *and* ``ready()`` (the receivers are back too: a put reaches only the
  subscribers present at that moment, and the clients reconnect one by one), :meth:`Outbox.flush`
  sends the remembered frames of the last ``resend_window`` seconds before the loss again, then
  the held ones; until then every new frame is held behind them, in order.

A frame that had arrived before is a ``duplicate`` to its receiver's gate (same message id, same
bytes; counted apart from refusals): re-sending costs a copy, losing a ``done`` report would
cost the task.
Only the driver's worker thread calls :meth:`publish` and :meth:`flush`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from launch_scripts.runtime.hub_link import HubLink

MAX_HELD = 10_000
"""Frames held at most while the hub is away."""


@dataclass
class OutboxStats:
    held: int = 0
    """Frames put while the hub was away (sent on its return)."""
    resent: int = 0
    """Frames sent again after the hub's return (they may have died with it)."""
    dropped: int = 0
    """Held frames dropped beyond :data:`MAX_HELD`."""
    outages: int = 0
    """Returns of the hub this outbox flushed for."""

    def as_dict(self) -> dict[str, int]:
        return {"held": self.held, "resent": self.resent, "dropped": self.dropped, "outages": self.outages}


class Outbox:
    """``publish(key, payload)`` through ``put``, holding and re-sending across hub outages."""

    def __init__(
        self,
        put: Callable[[str, bytes], None],
        link: HubLink,
        *,
        resend_window: float = 1.0,
        ready: Callable[[], bool] = lambda: True,
        wall: Callable[[], float] = time.time,
    ) -> None:
        self._put = put
        self.link = link
        self._ready = ready
        self.resend_window = resend_window
        self._wall = wall
        self._recent: deque[tuple[float, str, bytes]] = deque()
        self._held: deque[tuple[str, bytes]] = deque()
        self._flushed_outages = 0
        self.stats = OutboxStats()

    def publish(self, key: str, payload: bytes) -> None:
        self.flush()
        now = self._wall()
        if not self.link.connected or self.link.outages != self._flushed_outages:
            if len(self._held) >= MAX_HELD:
                self._held.popleft()
                self.stats.dropped += 1
            self._held.append((key, payload))
            self.stats.held += 1
            return
        self._put(key, payload)
        self._recent.append((now, key, payload))
        while self._recent and self._recent[0][0] < now - self.resend_window:
            self._recent.popleft()

    def flush(self) -> int:
        """If the hub came back since the last flush: send the frames that may have died with it,
        then the held ones.  Returns how many frames were sent."""
        outages = self.link.outages
        if outages == self._flushed_outages or not self.link.connected or not self._ready():
            return 0
        self._flushed_outages = outages
        self.stats.outages += 1
        lost_at = self.link.lost_at or self._wall()
        again = [(k, p) for t, k, p in self._recent if t >= lost_at - self.resend_window]
        self._recent.clear()
        held, self._held = list(self._held), deque()
        for key, payload in again + held:
            self._put(key, payload)
        self.stats.resent += len(again)
        now = self._wall()
        self._recent.extend((now, k, p) for k, p in held)
        return len(again) + len(held)
