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
  Candidates are put in canonical order before the model is built and HiGHS is deterministic, so
  the same candidates always give the same awards, whatever order the bids arrived in.

References: Koenig, Keskinocak, Tovey, "Progress on agent coordination with cooperative auctions",
AAAI 2010 (SSI with MiniMax / MiniSum team objectives); de Vries & Vohra, "Combinatorial auctions:
a survey", INFORMS J. Computing 2003 (winner determination as set packing).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import csr_array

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
    pool = sorted(candidates, key=lambda c: (c.task_id, c.team, c.price))
    if not pool:
        return []
    packing = _packing_constraint(pool)
    n = len(pool)
    ones = np.ones(n)
    prices = np.array([c.price for c in pool], dtype=float)

    # (1) as many tasks as possible
    chosen = _solve(-ones, [packing], np.ones(n))
    count = int(chosen.sum())
    if count == 0:
        return []
    exactly_count = LinearConstraint(ones[np.newaxis, :], count, count)
    allowed = np.ones(n)
    if objective == "makespan":
        # (2) the smallest makespan: minimise z with z >= current and z >= price_b * x_b
        with_z = _solve_min_makespan(pool, prices, packing, count, current)
        makespan = objective_after(objective, current, prices[with_z])
        # (3) among packings of that size and makespan: the smallest sum of prices.  Using the
        # exact makespan of the stage-2 solution as a bound keeps solver tolerances out of it.
        allowed = (prices <= makespan).astype(float)
    chosen = _solve(prices, [packing, exactly_count], allowed)
    return [pool[i] for i in np.flatnonzero(chosen)]


def clear(
    candidates: Iterable[Candidate], objective: Objective, clearing: Clearing, current: float
) -> list[Candidate]:
    """Dispatch to :func:`clear_sequential` or :func:`clear_combinatorial`."""
    if clearing == "sequential":
        return clear_sequential(candidates, objective, current)
    return clear_combinatorial(candidates, objective, current)


# --------------------------------------------------------------------------- MILP helpers


def _packing_constraint(pool: Sequence[Candidate]) -> LinearConstraint:
    """Each task and each robot in at most one chosen candidate."""
    tasks = sorted({c.task_id for c in pool})
    robots = sorted({r for c in pool for r in c.robots})
    row_of = {("task", t): i for i, t in enumerate(tasks)}
    row_of.update({("robot", r): len(tasks) + i for i, r in enumerate(robots)})
    rows: list[int] = []
    cols: list[int] = []
    for j, c in enumerate(pool):
        for key in [("task", c.task_id), *(("robot", r) for r in set(c.robots))]:
            rows.append(row_of[key])
            cols.append(j)
    matrix = csr_array((np.ones(len(rows)), (np.array(rows), np.array(cols))), shape=(len(row_of), len(pool)))
    return LinearConstraint(matrix, -np.inf, 1.0)


def _solve(cost: _Floats, constraints: list[LinearConstraint], upper: _Floats) -> _Mask:
    """Binary x minimising ``cost @ x``; returns x as a boolean mask."""
    result = milp(
        cost,
        constraints=constraints,
        integrality=np.ones(len(cost)),
        bounds=Bounds(np.zeros(len(cost)), upper),
        options={"mip_rel_gap": 0.0},
    )
    if not result.success or result.x is None:
        raise ClearingError(f"winner determination failed: {result.message}")
    return np.asarray(result.x) > 0.5


def _solve_min_makespan(
    pool: Sequence[Candidate],
    prices: _Floats,
    packing: LinearConstraint,
    count: int,
    current: float,
) -> _Mask:
    """Stage 2 for ``makespan``: x (and z) minimising z; returns x as a boolean mask."""
    n = len(pool)
    # variables [x_0 .. x_{n-1}, z]
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    packing_z = LinearConstraint(_with_zero_column(packing.A), packing.lb, packing.ub)
    count_row = np.zeros((1, n + 1))
    count_row[0, :n] = 1.0
    # z - price_b * x_b >= 0
    dominance = np.zeros((n, n + 1))
    dominance[np.arange(n), np.arange(n)] = -prices
    dominance[:, n] = 1.0
    result = milp(
        cost,
        constraints=[
            packing_z,
            LinearConstraint(count_row, count, count),
            LinearConstraint(dominance, 0.0, np.inf),
        ],
        integrality=np.concatenate([np.ones(n), [0.0]]),
        bounds=Bounds(np.concatenate([np.zeros(n), [current]]), np.full(n + 1, np.inf)),
        options={"mip_rel_gap": 0.0},
    )
    if not result.success or result.x is None:
        raise ClearingError(f"winner determination failed: {result.message}")
    return np.asarray(result.x[:n]) > 0.5


def _with_zero_column(matrix: object) -> csr_array:
    base = csr_array(matrix)
    rows, cols = base.shape
    coo = base.tocoo()
    return csr_array((coo.data, (coo.row, coo.col)), shape=(rows, cols + 1))
