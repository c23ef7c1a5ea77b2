"""What more awards per round would cost: ``python -m launch_scripts.bench.ssi_steps``.

Offline and in one process, on the instance of :mod:`launch_scripts.bench.burst` (``--robots``
robots, ``--tasks`` visits released at once in the bench warehouse, makespan, insertion prices
at market time 0 as on the held clock): one-at-a-time SSI as the market runs it (standing bids;
the walk of :func:`auctioneer.bid_book.standing_awards`: award in price order, stop at the first
bid of a robot awarded in the round), against two ways of needing fewer rounds or less pricing,
each checked to give the very same allocation:

- **conditional bids, depth d**: a robot that prices also prices as if it had won its own best
  task, ``d`` levels deep; the walk goes on past a winner when what it won is what its next
  level assumed (its bids there are then known without a round trip);
- **floors, k**: a robot that prices goes through the open tasks in the order of a lower bound
  (its last price of each: a price only rises as its schedule grows), stops once it has ``k``
  prices below the next bound and says "every other bid of mine is at least that bound"; the
  walk stops at a floor as at a stale bid, and that robot prices again, with ``2k``.

The table gives rounds, awards per round, quotes priced (the robots' pricing work) and bids sent
(frames without batching), and whether the allocation is SSI's.  Nothing here asserts.
"""

from __future__ import annotations

import argparse
import heapq
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from agents.pricing import NoBid, quote_single
from agents.routes import Geometry
from agents.schedule import Schedule, Task
from agents.trading import trial_copy

Prices = dict[str, float]
"""task id -> price (s)."""


@dataclass
class Outcome:
    rounds: int = 0
    quotes: int = 0
    bids: int = 0
    allocation: list[tuple[str, str]] = field(default_factory=list)
    """(task, robot) in award order."""


class Market:
    """Robots' schedules and the pricing they would do (counted in ``quotes``)."""

    def __init__(self, tasks: dict[str, Task], schedules: dict[str, Schedule]) -> None:
        self.tasks = tasks
        self.schedules = {r: trial_copy(s) for r, s in schedules.items()}
        self.outcome = Outcome()

    def price(self, schedule: Schedule, robot: str, task_id: str) -> float | None:
        self.outcome.quotes += 1
        try:
            quote = quote_single(
                schedule, self.tasks[task_id], robot, "makespan", now=0.0, earliest_start=0.0
            )
        except NoBid:
            return None
        return quote.price

    def prices(self, schedule: Schedule, robot: str, open_ids: Sequence[str]) -> Prices:
        found = {t: self.price(schedule, robot, t) for t in open_ids}
        return {t: p for t, p in found.items() if p is not None}

    def award(self, task_id: str, robot: str) -> None:
        commit(self.schedules[robot], self.tasks[task_id], robot)
        self.outcome.allocation.append((task_id, robot))


def commit(schedule: Schedule, task: Task, robot: str) -> None:
    """Insert ``task`` where ``robot`` bid it (its best insertion, as an award does)."""
    insertion = quote_single(schedule, task, robot, "makespan", now=0.0, earliest_start=0.0).insertion
    assert insertion is not None  # a single-robot quote always says where
    schedule.commit(insertion)


def conditional(market: Market, depth: int) -> Outcome:
    """SSI with conditional bids ``depth`` levels deep (0: the market as it is)."""
    open_ids = set(market.tasks)

    def levels(robot: str) -> list[tuple[tuple[str, ...], Prices]]:
        schedule, left = market.schedules[robot], sorted(open_ids)
        assumed: list[str] = []
        out: list[tuple[tuple[str, ...], Prices]] = []
        for level in range(depth + 1):
            prices = market.prices(schedule, robot, left)
            market.outcome.bids += len(prices)
            out.append((tuple(assumed), prices))
            if not prices or level == depth:
                break
            best = min(prices, key=lambda t: (prices[t], t))
            schedule = trial_copy(schedule)
            commit(schedule, market.tasks[best], robot)
            assumed.append(best)
            left = [t for t in left if t != best]
        return out

    chains = {robot: levels(robot) for robot in market.schedules}
    while open_ids:
        market.outcome.rounds += 1
        heap = [(p, t, r, 0) for r, chain in chains.items() for t, p in chain[0][1].items() if t in open_ids]
        heapq.heapify(heap)
        wins: dict[str, list[str]] = {r: [] for r in chains}
        awarded: set[str] = set()
        while heap:
            _, task, robot, level = heapq.heappop(heap)
            if task in awarded or task not in open_ids:
                continue
            known = len(chains[robot]) > len(wins[robot]) and chains[robot][len(wins[robot])][0] == tuple(
                wins[robot]
            )
            if level < len(wins[robot]):
                if known:
                    continue  # superseded by the level its wins so far assumed
                break  # a stale bid whose fresh price is not known: SSI would re-price first
            awarded.add(task)
            wins[robot].append(task)
            market.award(task, robot)
            nxt = len(wins[robot])
            if len(chains[robot]) > nxt and chains[robot][nxt][0] == tuple(wins[robot]):
                for t, p in chains[robot][nxt][1].items():
                    heapq.heappush(heap, (p, t, robot, nxt))
        open_ids -= awarded
        for robot in [r for r, w in wins.items() if w]:
            chains[robot] = levels(robot)
    return market.outcome


def floors(market: Market, k: int) -> Outcome:
    """SSI where a robot prices only its ``k`` cheapest tasks by a lower bound (see the module
    docstring), and the walk stops at its floor."""
    open_ids = set(market.tasks)
    bound: dict[str, Prices] = {r: {} for r in market.schedules}
    want: dict[str, int | None] = dict.fromkeys(market.schedules, k)

    def priced(robot: str) -> tuple[Prices, float]:
        lower = bound[robot]
        order = sorted(open_ids, key=lambda t: (lower.get(t, 0.0), t))
        got: Prices = {}
        for task in order:
            limit = want[robot]
            if limit is not None and sum(p < lower.get(task, 0.0) for p in got.values()) >= limit:
                return got, lower.get(task, 0.0)
            price = market.price(market.schedules[robot], robot, task)
            if price is not None:
                got[task] = lower[task] = price
        return got, float("inf")

    book = {r: priced(r) for r in market.schedules}
    market.outcome.bids += sum(len(b) for b, _ in book.values())
    while open_ids:
        market.outcome.rounds += 1
        heap = [(p, t, r) for r, (bids, _) in book.items() for t, p in bids.items() if t in open_ids]
        heap += [(floor, "", r) for r, (_, floor) in book.items() if floor < float("inf")]
        heapq.heapify(heap)
        busy: set[str] = set()
        refill: set[str] = set()
        while heap:
            _, task, robot = heapq.heappop(heap)
            if task == "":
                if robot not in busy:
                    refill.add(robot)  # its unpriced bids could come next
                    break
                continue
            if task not in open_ids:
                continue
            if robot in busy:
                break
            busy.add(robot)
            open_ids.discard(task)
            market.award(task, robot)
        for robot in busy:
            want[robot] = k
        for robot in refill:
            limit = want[robot]
            want[robot] = None if limit is None or 2 * limit >= len(open_ids) else 2 * limit
        for robot in busy | refill:
            book[robot] = priced(robot)
            market.outcome.bids += len(book[robot][0])
    return market.outcome


def instance(robots: int, tasks: int, seed: int) -> tuple[dict[str, Task], dict[str, Schedule]]:
    from launch_scripts.bench.live import bench_scenario
    from launch_scripts.scenario.schema import load_scenario

    with tempfile.TemporaryDirectory(prefix="mmsteps-") as tmp:
        scenario = load_scenario(bench_scenario(robots, tasks, 0.2, seed, Path(tmp)))
    geometry = Geometry(scenario.world)
    wire = {t.id: t.to_task() for t in scenario.tasks}
    schedules = {
        r.id: Schedule(geometry=geometry, speed=r.speed, origin_position=(r.position[0], r.position[1]))
        for r in scenario.robots
    }
    return wire, schedules


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m launch_scripts.bench.ssi_steps", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--tasks", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--depths", type=int, nargs="+", default=[1, 2, 4], help="conditional bid depths")
    parser.add_argument("--floors", type=int, nargs="+", default=[4, 8, 16], help="floor sizes k")
    args = parser.parse_args(argv)
    if args.robots < 1 or args.tasks < 1 or min(args.depths + args.floors, default=1) < 1:
        parser.error("--robots, --tasks, --depths and --floors must be >= 1")
    print(f"{args.robots} robots, {args.tasks} visits at once ...", file=sys.stderr, flush=True)
    tasks, schedules = instance(args.robots, args.tasks, args.seed)
    reference = conditional(Market(tasks, schedules), 0)
    rows = [("SSI as the market runs it", reference)]
    rows += [(f"conditional bids, depth {d}", conditional(Market(tasks, schedules), d)) for d in args.depths]
    rows += [(f"floors, k = {k}", floors(Market(tasks, schedules), k)) for k in args.floors]
    print("| way | rounds | awards / round | quotes priced | ratio | bids sent | same allocation |")
    print("|---|---:|---:|---:|---:|---:|---|")
    for name, out in rows:
        same = sorted(out.allocation) == sorted(reference.allocation)
        print(
            f"| {name} | {out.rounds} | {len(out.allocation) / max(1, out.rounds):.2f} | {out.quotes} | "
            f"{out.quotes / max(1, reference.quotes):.2f} | {out.bids} | {'yes' if same else 'NO'} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
