"""Say so when a live process hears nothing: no market clock, no auctioneer, no robots.

A swarm spread over machines that cannot reach each other looks, from inside one process, like a
swarm that has not started yet.  While a process waits, :class:`SilenceHint` logs one warning
after :data:`HINT_AFTER` seconds (then every :data:`HINT_EVERY` seconds) saying what has not been
heard, how many zenoh links the process has, and what to check.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import zenoh

HINT_AFTER = 5.0
"""Seconds of silence before the first warning."""

HINT_EVERY = 30.0
"""Seconds between repeated warnings."""

CONNECT_ADVICE = (
    "check that every piece uses the same scenario (or --swarm), that --connect names the hub's "
    "address as this host can reach it (not 127.0.0.1 across hosts; the port open in any "
    "firewall), and that across hosts the pieces connect as clients of one hub "
    "(`meetmarket hub --listen tcp/0.0.0.0:PORT`, then --connect tcp/HUB:PORT without --mode)"
)


def zenoh_links(session: zenoh.Session) -> dict[str, int]:
    """How many zenoh routers and peers ``session`` is connected to right now."""
    info = session.info
    return {"routers": len(list(info.routers_zid())), "peers": len(list(info.peers_zid()))}


class SilenceHint:
    """Call it while waiting; it logs ``event`` (warning) once the wait is :data:`HINT_AFTER`
    seconds old, then every :data:`HINT_EVERY` seconds, with the fields ``detail()`` returns
    (``None``: nothing to say this time, e.g. everyone arrived)."""

    def __init__(
        self,
        logger: logging.Logger,
        event: str,
        detail: Callable[[], Mapping[str, object] | None],
        *,
        after: float = HINT_AFTER,
        every: float = HINT_EVERY,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._logger = logger
        self._event = event
        self._detail = detail
        self._every = every
        self._clock = clock
        self._due = clock() + after
        self.count = 0
        """How many warnings were logged."""

    def __call__(self) -> None:
        if self._clock() < self._due:
            return
        self._due = self._clock() + self._every
        fields = self._detail()
        if fields is None:
            return
        from launch_scripts.runtime.live import log_event

        self.count += 1
        log_event(self._logger, "warning", self._event, **fields)


def no_clock_detail(
    session: zenoh.Session, swarm: str, auctioneer_seen: Callable[[], bool], waited: Callable[[], float]
) -> Callable[[], Mapping[str, object]]:
    """What a robot still waiting for the market clock should tell its user."""

    def detail() -> Mapping[str, object]:
        links = zenoh_links(session)
        if auctioneer_seen():
            hint = (
                "the auctioneer is up but has not started the market: it waits until every robot "
                "of the scenario is up (its --wait-robots); start the missing robots"
            )
        else:
            hint = f"no auctioneer of swarm {swarm!r} heard; " + CONNECT_ADVICE
        if not links["routers"] and not links["peers"]:
            hint = "not connected to any zenoh router or peer; " + CONNECT_ADVICE
        return {"swarm": swarm, "waited_s": round(waited(), 1), **links, "hint": hint}

    return detail


def robots_missing_detail(
    session: zenoh.Session,
    swarm: str,
    missing: Callable[[], list[str]],
    waited: Callable[[], float],
    wait_robots: float,
) -> Callable[[], Mapping[str, object] | None]:
    """What an auctioneer still waiting for robots should tell its user (``None``: none missing)."""

    def detail() -> Mapping[str, object] | None:
        robots = missing()
        if not robots:
            return None
        links = zenoh_links(session)
        hint = (
            f"start `meetmarket agent --id ID --scenario F --connect tcp/HUB:PORT` for each; "
            f"the market starts without them after {wait_robots:g} s (--wait-robots); " + CONNECT_ADVICE
        )
        if not links["routers"] and not links["peers"]:
            hint = "not connected to any zenoh router or peer; " + hint
        return {"swarm": swarm, "robots": robots, "waited_s": round(waited(), 1), **links, "hint": hint}

    return detail
