"""Which trades to make: moving held, unstarted single-robot tasks between robots.

After the allocation, SSI's myopia leaves tasks with robots that are no longer the best place
for them.  In a trade round (TraderBots-style) every robot quotes its *value* (s) — its schedule
end under ``makespan``, the sum of its unfinished tasks' finish times under ``total-time`` — its
value without each task it may give up, and its value with each task it could take on
(``TradeQuote``).  A move gives task ``t`` from its holder ``S`` to another robot ``B``: ``S``'s
value becomes its release value for ``t``, ``B``'s its insert value.

The team objective of a set of robot values (and ``baseline``, the part that no trade changes:
the latest finish of finished work under ``makespan``, nothing under ``total-time``) is compared
lexicographically:

- ``makespan``: (max(baseline, values), sum of values) — a move that does not lower the makespan
  may still free a robot's time, which later moves of the critical robot's tasks need;
- ``total-time``: (sum of values, 0).

A move is made only if it improves that pair by more than ``threshold`` seconds in the first
component, or leaves the first unchanged-or-better and improves the second by more than
``threshold``.  So no trade ever makes the team objective worse, and trading stops: every trade
lowers a bounded-below pair by a fixed step.  :func:`choose_moves` picks moves greedily, the
best first, each robot in at most one move per round (quotes hold only for the schedule they
were made on), each move judged after the ones before it.

Team tasks (pushes, rendezvous) move by re-auction instead (:func:`choose_team_move`): every
robot quotes its value now, each holder its value without the task, and every robot or pair
that could take the task on bids with its members' values after it (the holders on their
schedules without it, so a pair with one member of the holding team re-pairs the task).  The
same objective, the same threshold.

Reference: Dias, "TraderBots: a new paradigm for robust and efficient multirobot coordination
in dynamic environments", PhD thesis, CMU 2004 (repeated single-task trades between robots).
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

from auctioneer.move_index import MoveIndex
from auctioneer.trade_columns import SingleColumns, SwapColumns
from protocol.messages import Objective, SwapPrice, TradePrice, TradeQuote


@dataclass(frozen=True, slots=True, kw_only=True)
class Move:
    """Give ``task_id`` from ``seller`` to ``buyer`` (whose insert quote is ``quote``)."""

    task_id: str
    seller: str
    buyer: str
    quote: TradePrice
    swap_with: str | None = None
    """The task that goes the other way when the move is half of a swap."""
    linked: tuple[str, ...] = ()
    """The other tasks of an ejection chain or cyclic exchange (:mod:`auctioneer.chains`) this
    move is part of: it is awarded only once every one of them was released."""

    @property
    def partners(self) -> tuple[str, ...]:
        """The tasks whose releases this move's award waits for (a swap's other half, a
        chain's other tasks)."""
        if self.linked:
            return self.linked
        return () if self.swap_with is None else (self.swap_with,)


def release_prices(
    quotes: Mapping[str, TradeQuote], holders: Mapping[str, str]
) -> dict[tuple[str, str], float]:
    """(robot, task) -> the robot's value (s) without a task it holds, from its standing quote;
    ``holders``: task -> the robot holding it."""
    return {
        (r, p.task_id): p.value
        for r, quote in quotes.items()
        for p in quote.release
        if holders.get(p.task_id) == r
    }


def insert_prices(
    quotes: Mapping[str, TradeQuote], holders: Mapping[str, str]
) -> dict[tuple[str, str], TradePrice]:
    """(robot, task) -> the robot's insert quote for a task another robot holds."""
    return {
        (r, p.task_id): p
        for r, quote in quotes.items()
        for p in quote.insert
        if p.task_id in holders and holders[p.task_id] != r
    }


def team_objective(values: Mapping[str, float], objective: Objective, baseline: float) -> tuple[float, float]:
    """The lexicographic team objective (s) of the robots' ``values`` (module docstring)."""
    if objective == "makespan":
        return (max([baseline, *values.values()]), sum(values.values()))
    return (baseline + sum(values.values()), 0.0)


def improves(new: tuple[float, float], old: tuple[float, float], threshold: float) -> bool:
    """Whether ``new`` beats ``old`` by more than ``threshold`` (s), first component first."""
    if new[0] < old[0] - threshold:
        return True
    return new[0] <= old[0] and new[1] < old[1] - threshold


class _MoveScreen:
    """Rules out, in a few float operations, a move that :func:`improves` would refuse, so
    :func:`choose_moves` does not build its trial (a copy of every robot's value and their sum:
    robots x tasks of them per step).  Only a verdict that holds whatever the rounding is used:

    - ``makespan``: the trial's first component is the maximum of the two new values and the
      others' (exact: a maximum does not round); above the current one, the move cannot improve;
    - the sum in the other component (both under ``total-time``) is estimated from the current
      sum, and the move is ruled out only when the estimate misses an improvement by more than
      a bound on the rounding of both sums (``1e-12 (n + 4)`` times their magnitude, thousands
      of times the worst case ``2 (n + 4) 2**-53``).
    Everything else is decided by building the trial, as before.  Below :attr:`min_robots` the
    trial costs no more than the screen, which is then off.
    """

    min_robots = 16
    """Robots from which the screen is on (a trial copies every robot's value; measured: about
    the screen's cost at 10 robots, a third of a trial's at 50)."""

    def __init__(
        self,
        current: Mapping[str, float],
        objective: Objective,
        baseline: float,
        threshold: float,
        before: tuple[float, float],
    ) -> None:
        self.current, self.objective, self.baseline = current, objective, baseline
        self.before = before
        self.first_bar, self.second_bar = before[0] - threshold, before[1] - threshold
        self.on = (
            len(current) >= self.min_robots
            and threshold >= 0.0
            and all(math.isfinite(v) for v in (*before, baseline))
        )
        self.scale = sum(abs(v) for v in current.values()) + abs(baseline) + 1.0
        self.slack = 1e-12 * (len(current) + 4)
        self.top = heapq.nlargest(3, current.items(), key=lambda item: item[1])

    def rules_out(self, seller: str, released: float, buyer: str, taken: float) -> bool:
        """Whether moving a task from ``seller`` (its value then ``released``) to ``buyer``
        (then ``taken``) certainly does not improve the team objective (s)."""
        if not (self.on and math.isfinite(released) and math.isfinite(taken)):
            return False
        current = self.current
        old_seller, old_buyer = current[seller], current[buyer]
        margin = self.slack * (self.scale + abs(released) + abs(taken))
        change = released + taken - old_seller - old_buyer
        if self.objective == "makespan":
            others = next((v for r, v in self.top if r != seller and r != buyer), self.baseline)
            first = max(self.baseline, others, released, taken)
            if first > self.before[0]:
                return True
            if first < self.first_bar:
                return False  # improves on the first component: the trial decides the rest
            return self.before[1] + change - margin >= self.second_bar
        return self.before[0] + change - margin >= self.first_bar


def choose_moves(
    values: Mapping[str, float],
    release: Mapping[tuple[str, str], float],
    insert: Mapping[tuple[str, str], TradePrice],
    holders: Mapping[str, str],
    objective: Objective,
    baseline: float,
    threshold: float,
    swap: Mapping[tuple[str, str, str], SwapPrice] | None = None,
    *,
    indexed: bool = True,
    singles: SingleColumns | None = None,
    swap_columns: SwapColumns | None = None,
) -> list[Move]:
    """The moves of one trade round.

    ``values``: robot -> value (s); ``release``: (robot, task) -> the robot's value without the
    task; ``insert``: (robot, task) -> its quote with the task; ``holders``: task -> robot;
    ``swap``: (robot, give, take) -> its quote for exchanging ``give`` for ``take`` (a swap of
    ``a`` held by S and ``b`` held by B needs both robots' quotes and gives two moves).
    Deterministic: ties go to the smaller task id, then buyer id.  ``indexed``: find each step's
    best move with :class:`auctioneer.move_index.MoveIndex` (the same moves; ``False``: judge
    every candidate in every step).  ``singles``: the single-move candidates as columns
    (:meth:`auctioneer.trade_columns.QuoteColumns.columns` of the same quotes), so the index
    does not build them from ``insert`` (which the plain scan still reads); ``swap_columns``
    likewise, the swap candidates from ``swap``.
    """
    swaps: Mapping[tuple[str, str, str], SwapPrice] = {} if swap is None else swap
    current = dict(values)
    busy: set[str] = set()
    moves: list[Move] = []
    index = _IndexedSearch(
        current, release, insert, holders, swaps, objective, baseline, threshold, singles, swap_columns
    )
    by_task: dict[str, list[tuple[str, TradePrice]]] = {}
    if not (indexed and index.usable):  # the plain scan: by task, then buyer
        for (robot, task_id), quote in sorted(insert.items()):
            by_task.setdefault(task_id, []).append((robot, quote))
    while True:
        before = team_objective(current, objective, baseline)
        if indexed and index.usable:
            found = index.best(current, before, busy)
            if found is None:
                return moves
            moves += found
            for move in found:
                current[move.buyer] = move.quote.value
                if move.swap_with is None:
                    current[move.seller] = release[(move.seller, move.task_id)]
            busy.update(r for move in found for r in (move.seller, move.buyer))
            continue
        screen = _MoveScreen(current, objective, baseline, threshold, before)
        best: tuple[tuple[float, float], str, str, TradePrice] | None = None
        for task_id, seller in sorted(holders.items()):
            if seller in busy or seller not in current or (seller, task_id) not in release:
                continue
            for buyer, quote in by_task.get(task_id, ()):
                if buyer == seller or buyer in busy or buyer not in current:
                    continue
                if screen.rules_out(seller, release[(seller, task_id)], buyer, quote.value):
                    continue
                trial = dict(current)
                trial[seller] = release[(seller, task_id)]
                trial[buyer] = quote.value
                after = team_objective(trial, objective, baseline)
                if not improves(after, before, threshold):
                    continue
                if best is None or (after, task_id, buyer) < (best[0], best[1], best[2]):
                    best = (after, task_id, buyer, quote)
        best_swap = _best_swap(current, swaps, holders, busy, objective, baseline, threshold, before)
        if best_swap is not None and (best is None or best_swap[0] < (best[0], best[1], best[2])):
            _, there, back = best_swap
            moves += [there, back]
            current[there.seller] = back.quote.value
            current[there.buyer] = there.quote.value
            busy.update((there.seller, there.buyer))
            continue
        if best is None:
            return moves
        _, task_id, buyer, quote = best
        seller = holders[task_id]
        moves.append(Move(task_id=task_id, seller=seller, buyer=buyer, quote=quote))
        current[seller] = release[(seller, task_id)]
        current[buyer] = quote.value
        busy.update((seller, buyer))


def _best_swap(
    current: Mapping[str, float],
    swaps: Mapping[tuple[str, str, str], SwapPrice],
    holders: Mapping[str, str],
    busy: set[str],
    objective: Objective,
    baseline: float,
    threshold: float,
    before: tuple[float, float],
) -> tuple[tuple[tuple[float, float], str, str], Move, Move] | None:
    """The best improving exchange of two tasks between two free robots, as two moves."""
    best: tuple[tuple[tuple[float, float], str, str], Move, Move] | None = None
    for (seller, give, take), mine in sorted(swaps.items()):
        buyer = holders.get(take)
        if holders.get(give) != seller or buyer is None or buyer == seller:
            continue
        if seller in busy or buyer in busy or seller not in current or buyer not in current:
            continue
        theirs = swaps.get((buyer, take, give))
        if theirs is None:
            continue
        trial = dict(current)
        trial[seller], trial[buyer] = mine.value, theirs.value
        after = team_objective(trial, objective, baseline)
        if not improves(after, before, threshold):
            continue
        key = (after, give, buyer)
        if best is not None and key >= best[0]:
            continue
        there = Move(task_id=give, seller=seller, buyer=buyer, quote=as_price(give, theirs), swap_with=take)
        back = Move(task_id=take, seller=buyer, buyer=seller, quote=as_price(take, mine), swap_with=give)
        best = (key, there, back)
    return best


def as_price(task_id: str, swap: SwapPrice) -> TradePrice:
    """A swap quote as the award of its ``take`` task needs it."""
    return TradePrice(
        task_id=task_id, value=swap.value, start_time=swap.start_time, finish_time=swap.finish_time
    )


class _IndexedSearch:
    """The steps of :func:`choose_moves` through two :class:`MoveIndex`: single moves and swaps,
    each candidate judged, when it must be, by the same trial as the plain scan."""

    def __init__(
        self,
        current: Mapping[str, float],
        release: Mapping[tuple[str, str], float],
        insert: Mapping[tuple[str, str], TradePrice],
        holders: Mapping[str, str],
        swaps: Mapping[tuple[str, str, str], SwapPrice],
        objective: Objective,
        baseline: float,
        threshold: float,
        columns: SingleColumns | None = None,
        swap_columns: SwapColumns | None = None,
    ) -> None:
        self.holders, self.objective, self.baseline, self.threshold = holders, objective, baseline, threshold
        self.singles: MoveIndex[TradePrice] = (
            self._singles(current, release, insert)
            if columns is None
            else MoveIndex(columns.numbers, columns.labels, current, objective, baseline, threshold)
        )
        self.swaps: MoveIndex[tuple[SwapPrice, SwapPrice]] = (
            self._swaps(current, swaps)
            if swap_columns is None
            else MoveIndex(swap_columns.numbers, swap_columns.labels, current, objective, baseline, threshold)
        )
        self.usable = self.singles.usable and self.swaps.usable

    def _swaps(
        self, current: Mapping[str, float], swaps: Mapping[tuple[str, str, str], SwapPrice]
    ) -> MoveIndex[tuple[SwapPrice, SwapPrice]]:
        """The swap index from the ``swaps`` quotes: each with the quote the other way."""
        holders = self.holders
        pairs: list[tuple[str, float, str, float, tuple[str, ...], tuple[SwapPrice, SwapPrice]]] = []
        for (seller, give, take), mine in swaps.items():
            buyer = holders.get(take)
            if holders.get(give) != seller or buyer is None or buyer == seller:
                continue
            theirs = swaps.get((buyer, take, give))
            if theirs is None or seller not in current or buyer not in current:
                continue
            pairs.append((seller, mine.value, buyer, theirs.value, (give, buyer, take), (mine, theirs)))
        return MoveIndex.of(pairs, current, self.objective, self.baseline, self.threshold)

    def _singles(
        self,
        current: Mapping[str, float],
        release: Mapping[tuple[str, str], float],
        insert: Mapping[tuple[str, str], TradePrice],
    ) -> MoveIndex[TradePrice]:
        """The single-move index from the ``insert`` quotes (in any order: the index's choice
        does not depend on it)."""
        rows = [
            (seller, release[(seller, task_id)], buyer, quote.value, (task_id, buyer), quote)
            for (buyer, task_id), quote in insert.items()
            if (seller := self.holders.get(task_id)) is not None
            and buyer != seller
            and buyer in current
            and seller in current
            and (seller, task_id) in release
        ]
        return MoveIndex.of(rows, current, self.objective, self.baseline, self.threshold)

    def best(
        self, current: Mapping[str, float], before: tuple[float, float], busy: set[str]
    ) -> list[Move] | None:
        """The step's moves (one, or the two of a swap); ``None`` when nothing improves."""

        def judge(a: str, value_a: float, b: str, value_b: float) -> tuple[float, float] | None:
            trial = dict(current)
            trial[a] = value_a
            trial[b] = value_b
            after = team_objective(trial, self.objective, self.baseline)
            return after if improves(after, before, self.threshold) else None

        single = self.singles.best(current, before, busy, judge)
        pair = self.swaps.best(current, before, busy, judge)
        if pair is not None and (single is None or (pair[0], *pair[1][:2]) < (single[0], *single[1])):
            (give, buyer, take), (mine, theirs) = pair[1], pair[2]
            seller = self.holders[give]
            there = Move(
                task_id=give, seller=seller, buyer=buyer, quote=as_price(give, theirs), swap_with=take
            )
            back = Move(task_id=take, seller=buyer, buyer=seller, quote=as_price(take, mine), swap_with=give)
            return [there, back]
        if single is None:
            return None
        task_id, buyer = single[1]
        return [Move(task_id=task_id, seller=self.holders[task_id], buyer=buyer, quote=single[2])]


@dataclass(frozen=True, slots=True, kw_only=True)
class TeamMove:
    """Give held team task ``task_id`` from ``holders`` to ``team`` (a re-auction's winner,
    whose members' values after it are ``values``, in ``team`` order)."""

    task_id: str
    holders: tuple[str, ...]
    team: tuple[str, ...]
    values: tuple[float, ...]
    after: tuple[float, float]
    """The team objective (s) once the move is made."""


def choose_team_move(
    values: Mapping[str, float],
    release: Mapping[tuple[str, str], float],
    bids: Mapping[tuple[str, tuple[str, ...]], tuple[float, ...]],
    holders: Mapping[str, tuple[str, ...]],
    objective: Objective,
    baseline: float,
    threshold: float,
) -> TeamMove | None:
    """The best move of one re-auction of held team tasks, or ``None`` if none improves.

    ``values``: robot -> value now (s); ``release``: (robot, task) -> a holder's value without the
    task; ``bids``: (task, team in plan order) -> each member's value after taking it on (a member
    of the holding team priced on its schedule without the task); ``holders``: task -> its team.
    A move sets each holder's value to its release value, then each new member's to its bid
    value; it is made only if the team objective improves by more than ``threshold`` (module
    docstring), so no move makes it worse.  A move needs every holder's release quote and every
    robot's value.  Deterministic: ties go to the smaller task id, then the sorted team.
    """
    before = team_objective(values, objective, baseline)
    best: tuple[tuple[tuple[float, float], str, tuple[str, ...]], TeamMove] | None = None
    for (task_id, team), after_values in sorted(bids.items()):
        held = holders.get(task_id)
        if held is None or len(after_values) != len(team):
            continue
        if any((r, task_id) not in release for r in held) or any(r not in values for r in team):
            continue
        trial = dict(values)
        for robot in held:
            trial[robot] = release[(robot, task_id)]
        for robot, value in zip(team, after_values, strict=True):
            trial[robot] = value
        after = team_objective(trial, objective, baseline)
        if not improves(after, before, threshold):
            continue
        key = (after, task_id, tuple(sorted(team)))
        if best is None or key < best[0]:
            move = TeamMove(task_id=task_id, holders=held, team=team, values=after_values, after=after)
            best = (key, move)
    return None if best is None else best[1]


def choose_joint_move(
    values: Mapping[str, float],
    release: Mapping[str, float],
    bids: Mapping[tuple[str, tuple[str, ...]], tuple[float, ...]],
    holders: Mapping[str, tuple[str, ...]],
    objective: Objective,
    baseline: float,
    threshold: float,
) -> tuple[TeamMove, ...]:
    """The best compound move of one joint re-auction (``CallForBids.held_jointly``), or ``()``.

    Every task of ``holders`` (task -> its team) is released at once and each goes to a team of
    its own: ``release`` maps each robot of those teams to its value without all the tasks it
    holds, ``bids`` (task, team in plan order) -> each member's value after taking the task on,
    priced on that schedule (so the bids of two tasks add up only for teams that share no
    robot).  A robot of no new team keeps its release value.  The move is made only if the team
    objective improves by more than ``threshold``, so no move makes it worse; one task moving
    alone is a plain re-auction's move, so every task must be in the move.  Deterministic: ties
    go to the sorted (task, team) choices.
    """
    tasks = sorted(holders)
    freed = {r for team in holders.values() for r in team}
    if not tasks or any(r not in release or r not in values for r in freed):
        return ()
    options: list[list[tuple[tuple[str, ...], tuple[float, ...]]]] = []
    for task_id in tasks:
        found = [
            (team, after)
            for (t, team), after in sorted(bids.items())
            if t == task_id and len(after) == len(team) and all(r in values for r in team)
        ]
        if not found:
            return ()
        options.append(found)
    before = team_objective(values, objective, baseline)
    base = dict(values)
    for robot in freed:
        base[robot] = release[robot]
    best: tuple[tuple[tuple[float, float], tuple[tuple[str, ...], ...]], tuple[TeamMove, ...]] | None = None
    for choice in itertools.product(*options):
        members = [r for team, _ in choice for r in team]
        if len(set(members)) != len(members):
            continue  # a robot in two new teams: its bids were priced on the same schedule
        trial = dict(base)
        for team, after_values in choice:
            trial.update(zip(team, after_values, strict=True))
        after = team_objective(trial, objective, baseline)
        if not improves(after, before, threshold):
            continue
        key = (after, tuple(tuple(sorted(team)) for team, _ in choice))
        if best is None or key < best[0]:
            moves = tuple(
                TeamMove(task_id=t, holders=holders[t], team=team, values=after_values, after=after)
                for t, (team, after_values) in zip(tasks, choice, strict=True)
            )
            best = (key, moves)
    return () if best is None else best[1]
