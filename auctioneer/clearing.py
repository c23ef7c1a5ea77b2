"""Winner determination: which of a round's bids become awards.

A candidate is one valid bid: a task, the robots that would do it, and its price (seconds; see
docs/CONTRACTS.md): under ``makespan`` the bidders' latest schedule end after insertion (an
absolute time), under ``total-time`` the increase of the sum of their tasks' finish times.

The team objective after awarding a set of candidates, given the objective ``current`` before:

- ``makespan``: ``max(current, prices...)`` — the team makespan estimate;
- ``total-time``: ``current + sum(prices)``.

Two rules:

- :func:`clear_sequential` (sequential single-item auction, SSI): one award per round, the
  candidate that raises the team objective least; ties by price, task id, then robot ids.
- :func:`clear_combinatorial`: a set of candidates in which every task and every robot appears at
  most once (set packing), chosen exactly with :func:`scipy.optimize.milp` in lexicographic
  stages: (1) as many tasks as possible; then (2) ``makespan``: the smallest team makespan, and
  (3) the smallest sum of prices among those; ``total-time``: (2) the smallest sum of prices.
  The makespan of a packing is ``current`` or one of its prices, so stage (2) bisects over the
  prices, each step asking stage (1)'s question of the candidates at or below the threshold;
  there are no float tolerances in it.  Stage (1) is a bipartite matching (tasks to robots) when
  it can be: when only single-robot candidates are involved, or when a matching of the singles
  already reaches the bound of one award per task or per robot.  Pair candidates beaten by a
  single of one of their robots for the same task are dropped first (they can never do better).
  Candidates are put in canonical order before the model is built and HiGHS is deterministic, so
  the same candidates always give the same awards, whatever order the bids arrived in.

With ``team_first`` (:func:`teams_first`; ``makespan``, sequential and regret clearing) a round
considers only the bids for tasks a team may do while any of them has one, so team tasks are
placed before the single-robot work that would otherwise fill the robots' schedules first (the
single tasks then go around them, in the waiting time before a meeting, see
``MarketConfig.insert_before_meetings``).  With ``team_order = "largest"`` the team task whose
best bid is the largest goes first, the Max-Min rule of list scheduling (Ibarra & Kim,
"Heuristic algorithms for scheduling independent tasks on nonidentical processors", J. ACM
1977): long team tasks first, short work around them.

References: Koenig, Keskinocak, Tovey, "Progress on agent coordination with cooperative auctions",
AAAI 2010 (SSI with MiniMax / MiniSum team objectives); de Vries & Vohra, "Combinatorial auctions:
a survey", INFORMS J. Computing 2003 (winner determination as set packing).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from scipy.optimize import LinearConstraint

from auctioneer.config import Clearing
from protocol.messages import Objective

_Floats = npt.NDArray[np.float64]
_Mask = npt.NDArray[np.bool_]


@dataclass(frozen=True, slots=True, kw_only=True)
class Candidate:
    """A valid bid as clearing sees it.  ``robots`` in plan order; ``price`` in seconds."""

    task_id: str
    robots: tuple[str, ...]
    price: float

    @property
    def team(self) -> tuple[str, ...]:
        """The robots in sorted order: the candidate's identity together with ``task_id``."""
        return tuple(sorted(self.robots))


class ClearingError(RuntimeError):
    """The MILP solver did not return an optimum (never expected: ``x = 0`` is feasible)."""


def teams_first(
    candidates: Sequence[Candidate], team_task: Callable[[str], bool], *, largest: bool = False
) -> list[Candidate]:
    """The candidates of team tasks (``team_task(task_id)``) if there are any, else all.

    ``largest``: only the candidates of the team task whose best bid is the largest (Max-Min:
    the task that would finish latest even at its best goes first; ties by task id)."""
    teams = [c for c in candidates if team_task(c.task_id)]
    if not teams:
        return list(candidates)
    if not largest:
        return teams
    best: dict[str, float] = {}
    for c in teams:
        best[c.task_id] = min(best.get(c.task_id, c.price), c.price)
    pick = max(best, key=lambda task_id: (best[task_id], task_id))
    return [c for c in teams if c.task_id == pick]


def meetings_last(candidates: Sequence[Candidate], meeting_task: Callable[[str], bool]) -> list[Candidate]:
    """The candidates of tasks that are not only meetings (``meeting_task(task_id)``: a
    gathering, a rendezvous) if there are any, else all.

    Why: under ``makespan`` a meeting awarded early is cheap (the robots are still near each
    other) and so wins SSI's round, but it pulls its whole team to one place, and every later
    task of every member starts from there.  Awarded after the other work it is appended where
    the members end up and delays nothing else."""
    others = [c for c in candidates if not meeting_task(c.task_id)]
    return others or list(candidates)


def objective_after(objective: Objective, current: float, prices: Iterable[float]) -> float:
    """The team objective after awarding candidates with ``prices`` (seconds)."""
    values = list(prices)
    if objective == "makespan":
        return max([current, *values])
    return current + sum(values)


def ranking_key(
    candidate: Candidate, objective: Objective, current: float
) -> tuple[float, float, str, tuple[str, ...]]:
    """SSI's order: objective after award, price, task id, robot ids (smallest first)."""
    after = objective_after(objective, current, [candidate.price])
    return (after, candidate.price, candidate.task_id, candidate.team)


def clear_sequential(
    candidates: Iterable[Candidate], objective: Objective, current: float
) -> list[Candidate]:
    """SSI: the one candidate that raises the team objective least (``[]`` when none)."""
    pool = list(candidates)
    if not pool:
        return []
    return [min(pool, key=lambda c: ranking_key(c, objective, current))]


def clear_combinatorial(
    candidates: Iterable[Candidate], objective: Objective, current: float
) -> list[Candidate]:
    """The optimal set packing of ``candidates`` (sorted by task id); see the module docstring."""
    pool = _undominated(sorted(candidates, key=lambda c: (c.task_id, c.team, c.price)))
    if not pool:
        return []
    packing = _Packing(pool)
    everything = np.ones(len(pool), dtype=bool)
    # (1) as many tasks as possible
    count = packing.max_count(everything)
    if count == 0:
        return []
    allowed = everything
    if objective == "makespan":
        # (2) the smallest makespan, then (3) below: the smallest sum among those packings
        allowed = packing.prices <= packing.min_bottleneck(count, current)
    chosen = packing.min_price_sum(count, allowed)
    return [pool[i] for i in np.flatnonzero(chosen)]


def clear_regret(candidates: Iterable[Candidate], objective: Objective, current: float) -> list[Candidate]:
    """Regret clearing: award the task that would lose most by waiting — the largest gap (s)
    between the team objective after its best and after its second-best bid (infinite with one
    bid) — to its best bid; ties by the best bid's SSI order.  ``[]`` when there is no candidate.

    The gap is what the team risks if another task is awarded first and takes this task's best
    robot (Zheng, Koenig, Tovey, "Improving sequential single-item auctions", IROS 2006)."""
    by_task: dict[str, list[tuple[tuple[float, float, str, tuple[str, ...]], Candidate]]] = {}
    for c in candidates:
        by_task.setdefault(c.task_id, []).append((ranking_key(c, objective, current), c))
    best: tuple[float, tuple[float, float, str, tuple[str, ...]], Candidate] | None = None
    for ranked in by_task.values():
        ranked.sort(key=lambda item: item[0])
        first_key, first = ranked[0]
        regret = ranked[1][0][0] - first_key[0] if len(ranked) > 1 else float("inf")
        # the largest regret first; among equal regrets SSI's order
        if best is None or (-regret, first_key) < (-best[0], best[1]):
            best = (regret, first_key, first)
    return [] if best is None else [best[2]]


def clear(
    candidates: Iterable[Candidate], objective: Objective, clearing: Clearing, current: float
) -> list[Candidate]:
    """Dispatch to :func:`clear_sequential`, :func:`clear_combinatorial` or :func:`clear_regret`."""
    if clearing == "sequential":
        return clear_sequential(candidates, objective, current)
    if clearing == "regret":
        return clear_regret(candidates, objective, current)
    return clear_combinatorial(candidates, objective, current)


# --------------------------------------------------------------------------- helpers


def _undominated(pool: list[Candidate]) -> list[Candidate]:
    """Drop pair candidates beaten by a single of one of their robots for the same task: swapping
    the pair for the single keeps any packing feasible and no worse, so the optimum is unchanged."""
    best_single: dict[tuple[str, str], float] = {}
    for c in pool:
        if len(c.robots) == 1:
            key = (c.task_id, c.robots[0])
            best_single[key] = min(c.price, best_single.get(key, np.inf))
    return [
        c
        for c in pool
        if len(c.robots) == 1 or not any(best_single.get((c.task_id, r), np.inf) <= c.price for r in c.robots)
    ]


class _Packing:
    """The set-packing model of one round: candidates x (tasks, robots).

    scipy (sparse matrices, the MILP) is imported here, on first use: sequential and regret
    clearing never need it, and the import is most of a second of a fresh process's start.
    """

    def __init__(self, pool: Sequence[Candidate]) -> None:
        from scipy.sparse import csr_array

        self.n = len(pool)
        self.prices: _Floats = np.array([c.price for c in pool], dtype=float)
        tasks = sorted({c.task_id for c in pool})
        robots = sorted({r for c in pool for r in c.robots})
        task_row = {t: i for i, t in enumerate(tasks)}
        robot_row = {r: len(tasks) + i for i, r in enumerate(robots)}
        rows: list[int] = []
        cols: list[int] = []
        for j, c in enumerate(pool):
            for row in [task_row[c.task_id], *sorted({robot_row[r] for r in c.robots})]:
                rows.append(row)
                cols.append(j)
        self.matrix = csr_array(
            (np.ones(len(rows)), (np.array(rows), np.array(cols))),
            shape=(len(tasks) + len(robots), self.n),
        )
        self.single = np.array([len(c.robots) == 1 for c in pool], dtype=bool)
        self._robots_of = [c.robots for c in pool]
        # for singles the packing is a bipartite matching of tasks to robots
        self._task_of = np.array([task_row[c.task_id] for c in pool])
        self._robot_of = np.array([robot_row[c.robots[0]] - len(tasks) for c in pool])
        self._shape = (len(tasks), len(robots))
        self._task_rows = len(tasks)

    def max_count(self, allowed: _Mask) -> int:
        """The most candidates among ``allowed`` that can be awarded together."""
        if not allowed.any():
            return 0
        singles = allowed & self.single
        matched = self._matching_size(singles) if singles.any() else 0
        # no packing beats one award per task (or per robot): a matching of singles that reaches
        # that bound is optimal without a MILP (for singles only, the matching is the answer)
        tasks = len(np.unique(self._task_of[allowed]))
        robots = len({r for j in np.flatnonzero(allowed) for r in self._robots_of[j]})
        if matched >= min(tasks, robots) or not (allowed & ~self.single).any():
            return matched
        from scipy.optimize import LinearConstraint

        columns = np.flatnonzero(allowed)
        sub = LinearConstraint(self.matrix[:, columns], -np.inf, 1.0)
        return int(_solve(-np.ones(len(columns)), [sub]).sum())

    def _matching_size(self, singles: _Mask) -> int:
        from scipy.sparse import csr_array
        from scipy.sparse.csgraph import maximum_bipartite_matching

        graph = csr_array(
            (np.ones(int(singles.sum())), (self._task_of[singles], self._robot_of[singles])),
            shape=self._shape,
        )
        return int((maximum_bipartite_matching(graph, perm_type="column") >= 0).sum())

    def min_bottleneck(self, count: int, current: float) -> float:
        """The smallest team makespan of a packing of ``count`` candidates: ``max(current, the
        largest price)``, found by bisection over the candidates' prices (each step a count)."""
        thresholds = np.unique(self.prices[self.prices > current])
        # lower bound: ``count`` awards need ``count`` distinct tasks, each at its cheapest price
        cheapest = np.full(self._task_rows, np.inf)
        np.minimum.at(cheapest, self._task_of, self.prices)
        bound = max(current, float(np.sort(cheapest)[count - 1]))
        if bound <= current and self.max_count(self.prices <= current) >= count:
            return current
        lo = int(np.searchsorted(thresholds, bound))
        hi = len(thresholds) - 1  # every candidate allowed: ``count`` is reachable by definition
        while lo < hi:
            mid = (lo + hi) // 2
            if self.max_count(self.prices <= thresholds[mid]) >= count:
                hi = mid
            else:
                lo = mid + 1
        return max(current, float(thresholds[lo]))

    def min_price_sum(self, count: int, allowed: _Mask) -> _Mask:
        """Among packings of ``count`` allowed candidates, the one with the smallest price sum."""
        from scipy.optimize import LinearConstraint

        columns = np.flatnonzero(allowed)
        packing = LinearConstraint(self.matrix[:, columns], -np.inf, 1.0)
        exactly = LinearConstraint(np.ones((1, len(columns))), count, count)
        chosen = np.zeros(self.n, dtype=bool)
        chosen[columns] = _solve(self.prices[columns], [packing, exactly])
        return chosen


def _solve(cost: _Floats, constraints: list[LinearConstraint]) -> _Mask:
    """Binary x minimising ``cost @ x`` (exactly: no MIP gap); returns x as a boolean mask."""
    from scipy.optimize import Bounds, milp

    result = milp(
        cost,
        constraints=constraints,
        integrality=np.ones(len(cost)),
        bounds=Bounds(0.0, 1.0),
        options={"mip_rel_gap": 0.0},
    )
    if not result.success or result.x is None:
        raise ClearingError(f"winner determination failed: {result.message}")
    return np.asarray(result.x) > 0.5
