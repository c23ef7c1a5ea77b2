"""Holding the market clock while the auctioneer deliberates, so bidding takes no market time.

The simulator delivers every message of an instant before any timer: a whole auction (calls,
invitations, bids, awards, acknowledgements, trade rounds) happens at one market instant.  A live
swarm at time scale 10 spends ten market seconds per wall second of pricing and message trips,
and every plan starts that much later.  So an auctioneer whose clock ``holds`` stops it when a
round (or a trade round) opens, announces the stopped clock on the clock key *before* the call
goes out, and lets it run again once the round and everything it led to are settled.  The clock
also starts held at 0 while the robots announce themselves, so the first round opens at 0.  Every
process follows the announcements (:meth:`LiveDriver.set_clock`); while the clock stands, market
timers wait (robots' progress reports, the round's own deadline) and messages are handled at the
held instant.

A deliberation holds the clock as long as messages keep coming: one that has heard nothing for
``limit`` wall seconds (a robot that never answers), or has held it for :data:`TOTAL_LIMITS` x
``limit`` in all, lets it run; its deadline then passes as it would without a hold, and the round
clears with the bids in hand.  Fifty robot processes pricing on two loaded cores take many wall
seconds per round but keep talking, so the limit counts silence, not the round's length.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from launch_scripts.runtime.live import LiveDriver, MarketClock
    from protocol.json_types import JsonObject

DEFAULT_LIMIT = 5.0
"""Wall seconds a deliberation may hold the market clock without hearing from any robot."""
REANNOUNCE = 1.0
"""Wall seconds between repeats of an unchanged clock (a frame lost in a hub outage is not the
last word: a robot must not stand still, or run, because it missed one)."""
TOTAL_LIMITS = 12
"""A deliberation holds the clock for at most this many ``limit`` s in all, however chatty."""


class ClockHold:
    """A :class:`LiveDriver` ``after_step``: stops and restarts the driver's clock.

    ``deliberation()`` names what the machine is deliberating (a round or trade round id), or is
    ``None`` when it waits for nothing but time; ``announce(clock)`` publishes a changed clock;
    ``limit``: wall seconds a deliberation may hold the clock without hearing any message
    (and :data:`TOTAL_LIMITS` x ``limit`` in all).
    """

    def __init__(
        self,
        deliberation: Callable[[], str | None],
        announce: Callable[[MarketClock], None],
        limit: float,
        *,
        wall: Callable[[], float] = time.time,
    ) -> None:
        if not limit > 0:
            raise ValueError(f"a clock hold's limit must be > 0 wall s, got {limit!r}")
        self._deliberation = deliberation
        self._announce = announce
        self.limit = float(limit)
        self._wall = wall
        self._current: str | None = None
        self._since = 0.0
        self._heard_at = 0.0
        self._heard = -1
        self.held_wall = 0.0
        """Wall seconds the clock stood still, over the run."""
        self.holds = 0
        self.overruns = 0
        """Deliberations that reached ``limit`` and let the clock run."""
        self._stopped_at = 0.0
        self._announced_at = wall()

    def start(self, clock: MarketClock) -> MarketClock:
        """The swarm's first clock: held at 0 if the machine is busy from the start (robots
        join at market time 0, as in the simulator)."""
        self._current = self._deliberation()
        self._announced_at = self._wall()
        if self._current is None:
            return clock
        self._since = self._stopped_at = self._heard_at = self._announced_at = self._wall()
        self.holds += 1
        return clock.held(0.0)

    def __call__(self, driver: LiveDriver) -> None:
        clock = driver.clock
        if clock is None or not clock.holds:
            return
        now = self._wall()
        current = self._deliberation()
        heard = driver.stats.rejected + sum(driver.stats.received.values())
        if current != self._current:
            self._current, self._since = current, now
            self._heard_at = now
        if heard != self._heard:
            self._heard, self._heard_at = heard, now
        hold = (
            current is not None
            and now - self._heard_at <= self.limit
            and now - self._since <= TOTAL_LIMITS * self.limit
        )
        if hold and clock.held_at is None:
            changed = clock.held(driver.last_now)
            self.holds += 1
            self._stopped_at = now
        elif not hold and clock.held_at is not None:
            changed = clock.resumed(now)
            self.held_wall += now - self._stopped_at
            if current is not None:
                self.overruns += 1
        else:
            if now - self._announced_at >= REANNOUNCE:
                self._announced_at = now
                self._announce(clock)
            return
        driver.set_clock(changed)
        self._announced_at = now
        self._announce(changed)

    def summary(self) -> JsonObject:
        """What the hold did, for the run's report."""
        return {"holds": self.holds, "held_wall_s": round(self.held_wall, 3), "overruns": self.overruns}
