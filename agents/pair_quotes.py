"""Pair quotes remembered per (task, both robots' availabilities, objective).

A pair's price depends on nothing else (:func:`agents.pricing.quote_pair` is a function of the
task, the two availabilities and the world), and the same question comes back every auction round
while the task stays open and neither robot's committed work changes.  So the inviter keeps each
answer (the quote, or the reason there is none) until either availability changes, which makes a
new key: nothing is ever invalidated, old keys just stop being asked for.
"""

from __future__ import annotations

from agents.pricing import Availability, NoBid, Quote, quote_pair
from agents.routes import Geometry
from agents.schedule import Task
from protocol.messages import Objective

_Key = tuple[Task, Availability, Availability, Objective]


class PairQuotes:
    """Memoised :func:`~agents.pricing.quote_pair` over one robot's :class:`Geometry`.

    ``max_entries`` bounds the memory: past it, everything is forgotten (and recomputed on
    demand, to the same values).
    """

    def __init__(self, geometry: Geometry, max_entries: int = 20_000) -> None:
        self.geometry = geometry
        self.max_entries = max_entries
        self._known: dict[_Key, Quote | str] = {}
        self.hits = 0
        self.misses = 0

    def quote(self, task: Task, first: Availability, second: Availability, objective: Objective) -> Quote:
        """:func:`~agents.pricing.quote_pair` of ``first`` and ``second`` for ``task`` (raises
        :class:`~agents.pricing.NoBid` with the same reason as the first time it was asked)."""
        key = (task, first, second, objective)
        found = self._known.get(key)
        if found is None:
            self.misses += 1
            try:
                found = quote_pair(self.geometry, task, first, second, objective)
            except NoBid as exc:
                found = str(exc)
            if len(self._known) >= self.max_entries:
                self._known.clear()
            self._known[key] = found
        else:
            self.hits += 1
        if isinstance(found, str):
            raise NoBid(found)
        return found
