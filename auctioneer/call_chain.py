"""The chain of ordinary calls for bids: a call may carry only what changed since the last one
(``CallForBids.since``, ``dropped``) when every robot has that one's tasks: same term, nobody
joined or came back since, and fewer than ``FULL_CALL_EVERY`` such calls in a row; else it lists
every task.

A component of :class:`auctioneer.auctioneer.Auctioneer` holding the last ordinary call; the
auctioneer asks it what the next call lists and tells it when the chain must start again.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.call_tasks import FULL_CALL_EVERY, delta_of


@dataclass(frozen=True, slots=True)
class CallBase:
    """An ordinary call for bids, as the base of the next one (``CallForBids.since``):
    ``chain`` calls in a row before it carried only changes."""

    auction_id: str
    term: int
    task_ids: tuple[str, ...]
    chain: int


class CallChain:
    """The last ordinary call, which the next may carry only the changes since."""

    def __init__(self) -> None:
        self.base: CallBase | None = None
        """``None``: the next call lists every task."""

    def restart(self) -> None:
        """The next call lists every task (a robot joined or came back: it lacks the earlier calls)."""
        self.base = None

    def changes(
        self, auction_id: str, task_ids: tuple[str, ...], term: int
    ) -> tuple[str | None, tuple[str, ...], tuple[str, ...]]:
        """``(since, dropped, listed)`` of the call ``auction_id`` for ``task_ids`` in ``term``:
        only what changed since the last ordinary call when every robot has that one's tasks
        (same term, nobody joined since, fewer than ``FULL_CALL_EVERY`` such calls in a row) and
        the change is smaller than the list; else every task, ``(None, (), task_ids)``."""
        base = self.base
        changes = None
        if base is not None and base.term == term and base.chain + 1 < FULL_CALL_EVERY:
            changes = delta_of(base.task_ids, task_ids)
        if base is None or changes is None:
            self.base = CallBase(auction_id, term, task_ids, 0)
            return None, (), task_ids
        self.base = CallBase(auction_id, term, task_ids, base.chain + 1)
        dropped, added = changes
        return base.auction_id, dropped, added
