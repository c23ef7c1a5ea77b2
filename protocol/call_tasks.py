"""A call for bids that carries only what changed (``CallForBids.since``, protocol 11).

Most rounds of a market leave most open tasks open: a call that repeats every one of them costs
every robot a walk over all of them, robots x tasks x calls.  So a call may name an earlier
ordinary call (``since``) and list only the ids that left (``dropped``) and the tasks that came
(``tasks``): its tasks are the earlier call's, in that order, without those ids, then the new
ones.  :func:`delta_of` is the sender's side (``None``: send every task), :class:`CallTasks` a
receiver's memory of the task lists of the calls it has seen, which resolves such a call.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence

from protocol.messages import CallForBids, Task

FULL_CALL_EVERY = 16
"""At most this many calls in a row carry only what changed; the next lists every task, so a
receiver that lost a call (or its memory) resolves the calls again within that many."""

KEEP_CALLS = 64
"""Task lists of this many recent ordinary calls a :class:`CallTasks` keeps."""


def delta_of(base: Sequence[str], ids: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """``(dropped, added)``: the ids of ``base`` (an earlier call's task ids, in order) that are
    not in ``ids``, and the ids that follow them, such that ``ids`` is ``base`` without
    ``dropped``, then ``added``; ``None`` if ``ids`` is not of that form (a task that came back
    before another one stayed) or the change is not smaller than ``ids`` itself."""
    kept_set = set(ids)
    kept = [task_id for task_id in base if task_id in kept_set]
    if list(ids[: len(kept)]) != kept:
        return None
    dropped = tuple(task_id for task_id in base if task_id not in kept_set)
    added = tuple(ids[len(kept) :])
    if len(dropped) + len(added) >= len(ids):
        return None
    return dropped, added


def resolve(cfb: CallForBids, base: Sequence[Task]) -> tuple[Task, ...]:
    """The tasks of ``cfb`` (with ``since``) from ``base``, the tasks of call ``cfb.since``."""
    gone = {*cfb.dropped, *(task.id for task in cfb.tasks)}
    return (*(task for task in base if task.id not in gone), *cfb.tasks)


class CallTasks:
    """The task lists of the ordinary calls a receiver saw (the last :data:`KEEP_CALLS`), to
    resolve the calls that carry only what changed."""

    def __init__(self) -> None:
        self._calls: OrderedDict[str, tuple[Task, ...]] = OrderedDict()

    def tasks_of(self, cfb: CallForBids) -> tuple[Task, ...] | None:
        """Every task of ``cfb``, remembered for the calls that name it; ``None``: it names a
        call not seen (or long forgotten)."""
        if cfb.since is None:
            tasks = cfb.tasks
        else:
            base = self._calls.get(cfb.since)
            if base is None:
                return None
            tasks = resolve(cfb, base)
        if not cfb.held_by:
            self._calls[cfb.auction_id] = tasks
            self._calls.move_to_end(cfb.auction_id)
            while len(self._calls) > KEEP_CALLS:
                self._calls.popitem(last=False)
        return tasks
