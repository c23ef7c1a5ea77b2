"""The tasks a capped trade call left out, read in the order of their bounds, bounded exactly
only where that order is read.

A robot's screen of a capped call (:meth:`agents.insertion_bound.MakespanBound.screen_tasks`)
gives, for each task it leaves out, its bound, or an estimate that is larger than the least
bound (numpy's arithmetic: within a few units in the last place of the bound).  The floor of a
quote is the least bound of what it leaves out, and a swap round's ranking
(:meth:`agents.robot.RobotAgent._price_swap_ranking`) reads the left-out tasks least bound
first: both need bounds to the bit, but only of the few tasks at the front.  So the bound of a
task is computed when an estimate near the front could be the least: every entry within twice
:attr:`LeftOut.slack` of the least estimate, since an entry further on has a bound above the
front entry's.
"""

from __future__ import annotations

from collections.abc import Callable, Container

from agents.schedule import Task

_SLACK = 4e-9
"""Relative (and absolute, s) distance between an estimate and its bound at most: many times
the few units in the last place they differ by (the screen itself decides with a quarter of
it)."""


class LeftOut:
    """``entries``: (bound or a larger estimate of it, task id, task) per task left out, as the
    screen gave them; ``bound_of``: the exact bound (s) of a task; ``cap``: the call's cap (s),
    to scale the slack."""

    def __init__(
        self,
        entries: list[tuple[float, str, Task]],
        bound_of: Callable[[Task], float],
        cap: float | None,
    ) -> None:
        self._entries = sorted(entries, key=lambda e: (e[0], e[1]))
        self._bound_of = bound_of
        self._bounds: dict[str, float] = {}
        self._gone: set[str] = set()
        scale = max((abs(e[0]) for e in entries), default=0.0) + abs(cap or 0.0) + 1.0
        self.slack = _SLACK * scale
        """How far (s) an estimate may be from its bound, at most."""

    def least(self, among: Container[str] | None = None) -> tuple[float, str] | None:
        """The least (bound, task id), exactly, of the tasks still left out (``among``: of those
        only); ``None`` if there is none."""
        front: float | None = None
        best: tuple[float, str] | None = None
        for value, task_id, task in self._entries:
            if task_id in self._gone or (among is not None and task_id not in among):
                continue
            if front is None:
                front = value
            elif value > front + 2.0 * self.slack:
                break  # its bound is above the front entry's
            bound = self._bounds.get(task_id)
            if bound is None:
                bound = self._bounds[task_id] = self._bound_of(task)
            if best is None or (bound, task_id) < best:
                best = (bound, task_id)
        return best

    def least_all(self) -> float | None:
        """The least bound (s) of every task still left out: the quote's floor."""
        found = self.least()
        return None if found is None else found[0]

    def pop(self, task_id: str) -> Task:
        """Take ``task_id`` out of what is left out (it is priced after all)."""
        self._gone.add(task_id)
        return next(task for _, t, task in self._entries if t == task_id)
