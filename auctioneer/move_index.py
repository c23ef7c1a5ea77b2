"""The best trade of a step without judging every candidate: the index behind ``choose_moves``.

A *candidate* sets two robots' values: robot ``a``'s to ``va`` and ``b``'s to ``vb`` (s) — a
move gives the seller its release value and the buyer its insert value, a swap gives both their
swap values.  Each step of :func:`auctioneer.trading.choose_moves` makes the improving candidate
that ranks first by (team objective after it, tie key), and the plain way finds it by judging
every candidate whose robots are free: tasks x robots trials per step, a step per move.

Three facts give the same answer from a few candidates per step:

1. Within one call a robot's value changes only in a move it takes part in, and it is busy for
   the rest of the call.  So a free candidate's ``change = va + vb - value[a] - value[b]`` is
   fixed: the candidates are sorted by it once per call.
2. Under ``makespan`` (first component: the largest value ``M``, or the baseline) a candidate
   that does not involve ``top``, the robot with the largest value, leaves the first component
   at ``max(M, va, vb)``: those with ``va, vb <= M`` tie on ``M`` and rank by the sum, which is
   the current sum plus ``change`` up to rounding.  Those with ``va`` or ``vb > M`` can never
   improve again in the call (each step improves, so ``M`` never rises): they are dropped.
   Under ``total-time`` the first component is the sum itself, for every candidate.
3. The sum a trial computes differs from ``sum + change`` by less than a rounding margin,
   ``1e-12 (n + 4)`` times the magnitude of the values (the bound of
   :class:`auctioneer.trading._MoveScreen`, thousands of times the worst case).

Each step therefore bounds the candidates of ``top`` (its own tasks to every buyer, its own
insertions: few) one by one, and walks the others in the order of ``change`` from the front,
stopping once the lower bound (estimate minus margin) is past the best candidate found or past
the improvement bar; every candidate that may still rank first is judged by the caller's own
trial.  So the choice is the plain scan's, ties and rounding included.  Candidates whose robots
became busy, or that can no longer improve, leave the walk's list for good.

Only for finite values and a threshold ``>= 0`` (:attr:`MoveIndex.usable`); otherwise the
caller scans as before.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Collection, Mapping, Sequence
from typing import Generic, Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from protocol.messages import Objective

P = TypeVar("P")
P_co = TypeVar("P_co", covariant=True)
After = tuple[float, float]
TieKey = tuple[str, ...]
Ints = npt.NDArray[np.int64]
Floats = npt.NDArray[np.float64]
Numbers = tuple[Ints, Floats, Ints, Floats]
"""Candidates as numbers: ``a`` (robot numbers, the order of ``values``), ``va``, ``b``, ``vb``."""


class Labels(Protocol[P_co]):
    """Candidate ``i``'s ``(tie_key, payload)`` (a list, or computed on demand)."""

    def __getitem__(self, i: int, /) -> tuple[TieKey, P_co]: ...


Judge = Callable[[str, float, str, float], "After | None"]
"""The caller's trial: the team objective after setting ``a`` to ``va`` and ``b`` to ``vb``, or
``None`` when that does not improve on the current one."""


class MoveIndex(Generic[P]):
    """The candidates of one ``choose_moves`` call, for the best one of each step.

    The candidates come as columns, candidate ``i`` being robot number ``a[i]`` to ``va[i]``
    and number ``b[i]`` to ``vb[i]`` (s), with ``a[i] != b[i]``, robots numbered in the order of
    ``values`` (robot -> value, s, at the start of the call); ``labels[i]``: its
    ``(tie_key, payload)``, the tie key ordering candidates of equal team objective (smallest
    first), unique per candidate.  :meth:`of` takes them as rows of robot ids.
    """

    rounding = 1e-12
    """The margin's factor: times ``n + 4`` and the values' magnitude (see the module docstring)."""

    def __init__(
        self,
        numbers: Numbers,
        labels: Labels[P],
        values: Mapping[str, float],
        objective: Objective,
        baseline: float,
        threshold: float,
    ) -> None:
        self._ai, va, self._bi, vb = numbers
        self._labels = labels
        self._objective = objective
        self._baseline = baseline
        self._threshold = threshold
        robots = np.array([*values.values(), baseline, threshold], dtype=float)
        self.usable = threshold >= 0.0 and bool(np.isfinite(va).all() and np.isfinite(vb).all())
        self.usable = self.usable and bool(np.isfinite(robots).all())
        """Whether :meth:`best` may be used (else the caller scans every candidate)."""
        if not self.usable:
            return
        self._number = {robot: k for k, robot in enumerate(values)}
        names = np.array(list(values), dtype=object)
        self._a: list[str] = names[self._ai].tolist()
        self._b: list[str] = names[self._bi].tolist()
        self._va: list[float] = va.tolist()
        self._vb: list[float] = vb.tolist()
        # the screen's estimate, ``va + vb - value[a] - value[b]``: elementwise, each operation
        # rounded once in the same order, so the same floats as the scalar expression
        start = np.array(list(values.values()), dtype=float)
        change = va + vb - start[self._ai] - start[self._bi]
        self._change: list[float] = change.tolist()
        self._order: list[int] = np.argsort(change, kind="stable").tolist()
        self._of_robot: dict[str, list[int]] = {}
        self._largest = float(max(np.abs(va).max(initial=0.0), np.abs(vb).max(initial=0.0)))

    @classmethod
    def of(
        cls,
        rows: Sequence[tuple[str, float, str, float, TieKey, P]],
        values: Mapping[str, float],
        objective: Objective,
        baseline: float,
        threshold: float,
    ) -> MoveIndex[P]:
        """The index of candidates given as rows ``(a, va, b, vb, tie_key, payload)``."""
        number = {robot: k for k, robot in enumerate(values)}
        numbers = (
            np.array([number[row[0]] for row in rows], dtype=np.int64),
            np.array([row[1] for row in rows], dtype=float),
            np.array([number[row[2]] for row in rows], dtype=np.int64),
            np.array([row[3] for row in rows], dtype=float),
        )
        labels = [(row[4], row[5]) for row in rows]
        return cls(numbers, labels, values, objective, baseline, threshold)

    def _candidates_of(self, robot: str) -> list[int]:
        """The candidates that involve ``robot`` (found once per robot and call)."""
        found = self._of_robot.get(robot)
        if found is None:
            k = self._number[robot]
            found = self._of_robot[robot] = np.flatnonzero((self._ai == k) | (self._bi == k)).tolist()
        return found

    def best(
        self, current: Mapping[str, float], before: After, busy: Collection[str], judge: Judge
    ) -> tuple[After, TieKey, P] | None:
        """The improving candidate of free robots that ranks first by (team objective after it,
        tie key), with its team objective; ``None`` when none improves.  ``current``: every
        robot's value now (those of free robots unchanged since the index was built); ``before``:
        its team objective."""
        if not current:
            return None  # no robot, no move
        scale = sum(abs(v) for v in current.values()) + abs(self._baseline) + 1.0
        margin = self.rounding * (len(current) + 4) * (scale + 2.0 * self._largest)
        if self._objective != "makespan":
            return self._walk(before[0], before, margin, busy, judge, None, None)
        top = heapq.nlargest(3, current.items(), key=lambda item: item[1])
        found = self._best_of_top(top, before, margin, busy, judge)
        if found is not None and found[0][0] < before[0]:
            return found  # it lowers the makespan: no candidate without ``top`` can
        return self._walk(before[1], before, margin, busy, judge, top[0][0], found)

    def _best_of_top(
        self,
        top: list[tuple[str, float]],
        before: After,
        margin: float,
        busy: Collection[str],
        judge: Judge,
    ) -> tuple[After, TieKey, P] | None:
        """Makespan: the best candidate involving ``top[0]``, each bounded by its exact first
        component and the estimate of its sum."""
        largest, total = before
        first_bar, bar = largest - self._threshold, total - self._threshold
        bounded: list[tuple[float, float, int]] = []
        for i in self._candidates_of(top[0][0]):
            a, b, va, vb = self._a[i], self._b[i], self._va[i], self._vb[i]
            if a in busy or b in busy or va > largest or vb > largest:
                continue
            others = next((v for r, v in top if r != a and r != b), self._baseline)
            first = max(self._baseline, others, va, vb)
            low = total + self._change[i] - margin
            if first > largest or (first >= first_bar and low >= bar):
                continue  # certainly no improvement (as the screen rules out)
            bounded.append((first, low, i))
        bounded.sort()
        best: tuple[After, TieKey, P] | None = None
        for first, low, i in bounded:
            if best is not None and (first, low) > best[0]:
                break  # this and every later one rank after the best
            after = judge(self._a[i], self._va[i], self._b[i], self._vb[i])
            if after is not None and (best is None or (after, self._labels[i][0]) < (best[0], best[1])):
                best = (after, *self._labels[i])
        return best

    def _walk(
        self,
        estimated: float,
        before: After,
        margin: float,
        busy: Collection[str],
        judge: Judge,
        skip: str | None,
        best: tuple[After, TieKey, P] | None,
    ) -> tuple[After, TieKey, P] | None:
        """The best of ``best`` and the candidates without ``skip``, walked in the order of
        ``change``; ``estimated``: the component the change adds to (the sum under makespan, the
        first under total-time)."""
        makespan = self._objective == "makespan"
        largest = before[0]
        bar = estimated - self._threshold
        order = self._order
        kept: list[int] = []
        walked = 0
        for i in order:
            walked += 1
            a, b = self._a[i], self._b[i]
            if a in busy or b in busy or (makespan and (self._va[i] > largest or self._vb[i] > largest)):
                continue  # never again in this call
            kept.append(i)
            if a == skip or b == skip:
                continue  # judged with ``top``'s candidates
            low = estimated + self._change[i] - margin
            if low >= bar:
                break  # neither this nor any later one improves
            if best is not None and ((largest, low) if makespan else (low, 0.0)) > best[0]:
                break
            after = judge(a, self._va[i], b, self._vb[i])
            if after is not None and (best is None or (after, self._labels[i][0]) < (best[0], best[1])):
                best = (after, *self._labels[i])
        order[:walked] = kept
        return best
