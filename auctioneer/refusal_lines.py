"""How many ``refused`` log lines one event may write.

A ``Bids`` frame carries up to thousands of bids (``protocol.authority.Limits``: 32 per task of a
call) and each is refused on its own, as is each answer of a ``TeamReply``.  With one log line
per refused item, one frame of bogus bids near the 1 MiB frame limit (about 7,000 bids for an
unknown auction) made the auctioneer write about 7,000 lines, more bytes than the frame itself:
a robot with its own valid key, within its byte rate, could fill the auctioneer's disk at several
MB/s.  So the first :data:`LINES_PER_EVENT` refusals of an event are logged as before, and the
rest of them in one ``refused_more`` line with their counts by reason.  Every refusal is still
counted in the results' ``refusals``.  An honest frame is refused for at most a few bids (a late
frame), so its lines do not change.
"""

from __future__ import annotations

from collections import Counter

from protocol.actions import Log

LINES_PER_EVENT = 8
"""``refused`` lines one event (a frame or a local event) may write before the rest are summed."""


class RefusalLines:
    """Counts the ``refused`` lines of the event being handled (:meth:`begin` at each)."""

    def __init__(self) -> None:
        self._lines = 0
        self._unlogged: Counter[str] = Counter()

    def begin(self) -> None:
        """A new event: it may write :data:`LINES_PER_EVENT` lines again."""
        self._lines = 0
        self._unlogged.clear()

    def take(self, reason: str) -> bool:
        """Whether a refusal for ``reason`` gets its own line (else it is summed)."""
        if self._lines < LINES_PER_EVENT:
            self._lines += 1
            return True
        self._unlogged[reason] += 1
        return False

    def summary(self, kind: str, sender: str, msg_id: str) -> Log | None:
        """The ``refused_more`` line of the refusals of this event that had no line, or ``None``."""
        if not self._unlogged:
            return None
        return Log(
            level="warning",
            event="refused_more",
            detail={
                "kind": kind,
                "sender": sender,
                "msg_id": msg_id,
                "count": sum(self._unlogged.values()),
                "reasons": dict(sorted(self._unlogged.items())),
            },
        )
