"""Ejection chains and cyclic exchanges of a trade round, from the quotes robots already give.

Where every single move and swap of a trade round leaves the team objective as it is
(:func:`auctioneer.trading.choose_moves` finds nothing), a better plan may still shift one task
from each robot to the next along a line of robots, all at once: robot ``R1`` takes a task of
``R0``, ``R2`` one of ``R1``, ..., ``Rk`` the last one (an *ejection chain*), or ``R0`` takes the
last one back (a *cyclic exchange*).  None of the single steps improves alone: ``R0`` alone
giving its task to ``R1`` makes ``R1`` the makespan robot, which is what the next step undoes.

Every changed schedule is one the robots have already priced in a trade round with swaps
(``TradeQuote``): the chain's first robot gives up a task (its release quote), each inner robot
gives up one and takes the one before (its swap quote, priced on its schedule without the task
it gives), and the last robot takes one (its insert quote; in a cycle the first robot's swap
quote instead).  So a chain is made only when the robots' own prices for every changed
schedule say the team objective improves by more than the round's threshold, and it runs as a
swap does: every seller releases first, then every buyer is awarded; if one release fails, the
tasks already released go back on the market (:class:`auctioneer.trading.Move.linked`).

Only under ``makespan``: a chain is searched for to lower the makespan, which needs every robot
within the threshold of it (the *plateau*) to give up work at once.  Depth first from each
plateau robot's releasable tasks, each next robot among those whose insert or swap quote for
the task passed on is below the improvement bar (no robot of a chain may end at or above it),
cheapest quote first; at most :data:`MAX_ROBOTS` robots in a chain (none with a plateau of that
many) and :data:`MAX_STEPS` quotes tried per round, so a round's CPU stays bounded whatever the
size.  Every quote at or above the bar is dropped before the search, so a capped round
(``trade_caps``), which leaves only such quotes out, finds the same chain.  Of the chains that
improve the team objective, the one made ranks first by (makespan after it, every robot's value
after it from the highest down, sum after it, its (task, buyer) list): among chains that lower
the makespan equally, the one that leaves the fewest robots near the new makespan, so the next
round's chains are not blocked by a plateau the last one made.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from auctioneer.trading import Move, as_price, improves, team_objective
from protocol.messages import Objective, SwapPrice, TradePrice

MAX_ROBOTS = 5
"""Robots in one chain at most (four tasks moving at once)."""

MAX_STEPS = 20_000
"""Quotes tried in one round's search at most (each a few dictionary look-ups)."""

_Key = tuple[float, tuple[float, ...], float, tuple[tuple[str, str], ...]]
"""A chain's rank: the makespan after it, every robot's value after it from the highest down,
the sum after it (s), its (task, buyer) list."""


@dataclass(slots=True)
class _Search:
    """One round's chain search: the quotes indexed by the task taken, the best chain so far."""

    values: Mapping[str, float]
    release: Mapping[tuple[str, str], float]
    objective: Objective
    baseline: float
    threshold: float
    before: tuple[float, float]
    bar: float
    takers: dict[str, list[tuple[float, str, TradePrice | None]]]
    """Task -> (insert value, robot, price) of the robots that may take it, cheapest first
    (``inf``, ``None``: a robot that quoted only swaps for it, so takes it only inside a chain)."""
    swapping: dict[tuple[str, str], list[tuple[float, str, SwapPrice]]]
    """(robot, task taken) -> (swap value, task given, price), cheapest first."""
    holders: Mapping[str, str]
    steps: int = 0
    best: tuple[_Key, list[Move]] | None = None
    robots: list[str] = field(default_factory=list)
    tasks: list[str] = field(default_factory=list)
    prices: list[TradePrice] = field(default_factory=list)
    chain_values: list[float] = field(default_factory=list)

    def run(self, first: str) -> None:
        """Every chain whose first robot is ``first``."""
        for (robot, task_id), value in sorted(self.release.items(), key=lambda kv: (kv[1], kv[0])):
            if robot != first or self.holders.get(task_id) != robot or value >= self.bar:
                continue
            self.robots[:] = [first]
            self.tasks[:] = [task_id]
            self.prices[:] = []
            self.chain_values[:] = [value]
            self._extend()

    def _extend(self) -> None:
        """Every way the last task of the chain so far may be taken on."""
        passed = self.tasks[-1]
        first = self.robots[0]
        if len(self.robots) >= 2:  # close the cycle: the first robot takes the last task back
            for value, give, exchange in self.swapping.get((first, passed), ()):
                if self._spent() or value >= self.bar:
                    break
                if give == self.tasks[0]:
                    self._consider(first, value, as_price(passed, exchange))
        for value, robot, price in self.takers.get(passed, ()):
            if self._spent():
                return
            if robot in self.robots:
                continue
            if price is not None and value < self.bar:
                self._consider(robot, value, price)  # the chain ends with ``robot``
            if len(self.robots) + 1 >= MAX_ROBOTS:
                continue
            for swapped, give, exchange in self.swapping.get((robot, passed), ()):
                if self._spent() or swapped >= self.bar:
                    break
                if self.holders.get(give) != robot:
                    continue
                # ``robot`` takes ``passed`` for ``give``, which the next robot takes on
                self.robots.append(robot)
                self.tasks.append(give)
                self.prices.append(as_price(passed, exchange))
                self.chain_values.append(swapped)
                self._extend()
                self.robots.pop()
                self.tasks.pop()
                self.prices.pop()
                self.chain_values.pop()

    def _spent(self) -> bool:
        self.steps += 1
        return self.steps > MAX_STEPS

    def _consider(self, last: str, value: float, price: TradePrice) -> None:
        """The chain so far, its last task taken by ``last`` at ``value`` (s) with ``price``."""
        trial = dict(self.values)
        trial.update(zip(self.robots, self.chain_values, strict=True))
        trial[last] = value
        after = team_objective(trial, self.objective, self.baseline)
        if not improves(after, self.before, self.threshold):
            return
        buyers = [*self.robots[1:], last]
        levels = tuple(sorted(trial.values(), reverse=True))
        key: _Key = (after[0], levels, after[1], tuple(zip(self.tasks, buyers, strict=True)))
        if self.best is not None and key >= self.best[0]:
            return
        linked = tuple(self.tasks)
        moves = [
            Move(
                task_id=task_id,
                seller=seller,
                buyer=buyer,
                quote=quote,
                linked=tuple(t for t in linked if t != task_id),
            )
            for task_id, seller, buyer, quote in zip(
                self.tasks, self.robots, buyers, [*self.prices, price], strict=True
            )
        ]
        self.best = (key, moves)


def choose_chain(
    values: Mapping[str, float],
    release: Mapping[tuple[str, str], float],
    insert: Mapping[tuple[str, str], TradePrice],
    holders: Mapping[str, str],
    objective: Objective,
    baseline: float,
    threshold: float,
    swap: Mapping[tuple[str, str, str], SwapPrice],
) -> list[Move]:
    """The moves of the best ejection chain or cyclic exchange of a round (module docstring),
    or ``[]``; the arguments as :func:`auctioneer.trading.choose_moves` takes them.  Every move
    of a chain lists the others' tasks in :attr:`Move.linked`."""
    if objective != "makespan" or not values or not swap:
        return []
    before = team_objective(values, objective, baseline)
    bar = before[0] - threshold
    if baseline >= bar:
        return []  # finished work sets the makespan: no trade lowers it
    # only quotes below the bar can be in a chain: every other one is left out here, so the
    # search is the same whether or not a capped round left those out already (trade_caps)
    takers: dict[str, list[tuple[float, str, TradePrice | None]]] = {}
    for (robot, task_id), price in insert.items():
        if price.value < bar and robot in values and holders.get(task_id) not in (None, robot):
            takers.setdefault(task_id, []).append((price.value, robot, price))
    swapping: dict[tuple[str, str], list[tuple[float, str, SwapPrice]]] = {}
    for (robot, give, take), exchange in swap.items():
        if exchange.value >= bar or robot not in values:
            continue
        if holders.get(give) == robot and holders.get(take) not in (None, robot):
            swapping.setdefault((robot, take), []).append((exchange.value, give, exchange))
    quoted = {(robot, task_id) for task_id, found in takers.items() for _, robot, _ in found}
    for robot, take in swapping:
        # a robot that quoted a swap for the task but no insert still takes it inside a chain
        if (robot, take) not in quoted:
            takers.setdefault(take, []).append((math.inf, robot, None))
            quoted.add((robot, take))
    for found in takers.values():
        found.sort(key=lambda row: (row[0], row[1]))
    for rows in swapping.values():
        rows.sort(key=lambda row: (row[0], row[1]))
    search = _Search(values, release, objective, baseline, threshold, before, bar, takers, swapping, holders)
    plateau = sorted((r for r, v in values.items() if v >= bar), key=lambda r: (-values[r], r))
    if len(plateau) < MAX_ROBOTS:  # more robots at the makespan than a chain can lower at once
        for first in plateau:
            search.run(first)
    return [] if search.best is None else search.best[1]
