"""Recreating held tasks through the market: ruin and recreate, with rollouts on the first award.

A trade moves one task (or two, a swap; or one team task, a re-auction), and each move must
improve the team objective by itself.  Some plans need several moves of which the first alone
improves nothing: two boxes pushed by two pairs that share a robot, where the optimum pushes
one box with one robot so that the other pair meets earlier.  The fixed meetings of pair legs
make every single move of such a plan useless.

A recreation releases every held, unstarted task at once — hypothetically — and re-auctions
them through the market step by step (``CallForBids.held_jointly`` with ``placed``): in each step
every robot prices the tasks not yet placed on its schedule without all of them and with the
placed ones committed as their awards would commit them, and the market places one more task
(the bid that leaves the lowest team objective, SSI's MiniMax; or, under the market's own
order, a team task first and a meeting last, as ``team_first`` and ``meetings_last`` clear a
round).  The first step is a rollout (Zheng, Koenig and Tovey): each of its ``width`` best
first awards (the best bid of each task and team size) starts two recreations of its own, one
under each order, and the best finished recreation is made for real (release, then the awards
in the order placed) only if it improves the team objective by more than the threshold.
Nothing is committed until then, so a recreation that finds nothing better leaves the plan as
it was.  Bids stand from step to step: only the robots of the last placement price again.

This module is the auctioneer's bookkeeping, pure: which task to place next and which
recreation won.  The auctioneer sends the calls and makes the move.

Reference: Schrimpf, Schneider, Stamm-Wilbrandt and Dueck, "Record breaking optimization results
using the ruin and recreate principle", J. Comput. Phys. 159 (2000); Zheng, Koenig and Tovey,
"Improving sequential single-item auctions", IROS 2006 (rollouts).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from auctioneer.bid_book import BookedBid
from auctioneer.trading import improves, team_objective
from protocol.messages import Objective


@dataclass(frozen=True, slots=True)
class Placement:
    """Task ``task_id`` placed with ``team`` (plan order) by ``bid``, whose ``values`` (s) are
    each member's value after it."""

    task_id: str
    team: tuple[str, ...]
    values: tuple[float, ...]
    bid: BookedBid


@dataclass(slots=True)
class Recreation:
    """One recreation of ``tasks`` (held by ``held``: task -> team), step by step.

    :meth:`start` takes the first step's quotes; :meth:`step` each step's bids and says which
    placed tasks to price next (``None``: every rollout is finished); :meth:`result` is the
    best recreation if it improves on the plan by more than ``threshold`` (s), else ``()``.
    """

    tasks: tuple[str, ...]
    held: dict[str, tuple[str, ...]]
    objective: Objective
    baseline: float
    threshold: float
    width: int
    team_tasks: frozenset[str] = frozenset()
    """Tasks a team may do that are not only meetings: the market's order places them first."""
    meetings: frozenset[str] = frozenset()
    """Tasks that are only meetings: the market's order places them last."""
    before: tuple[float, float] = (0.0, 0.0)
    base: dict[str, float] = field(default_factory=dict)
    """Robot -> its value (s) with every task of the recreation released."""
    prefix: tuple[Placement, ...] = ()
    """The placements the step under way was priced after."""
    order: str = "ssi"
    """How the recreation under way places its next task: ``ssi`` or ``market``."""
    todo: list[tuple[str, tuple[Placement, ...]]] = field(default_factory=list)
    best: tuple[tuple[float, float], tuple[Placement, ...]] | None = None
    _parent: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    """The bids of the step the one under way extends (standing, see :meth:`step`)."""
    _book: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    _root: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)

    def start(self, values: Mapping[str, float], release: Mapping[str, float]) -> bool:
        """The plan's values (robot -> s) and each holder's value without every task it holds;
        ``False`` if a holder gave none (its leg may not move: nothing can be recreated)."""
        holders = {r for team in self.held.values() for r in team}
        if any(r not in release or r not in values for r in holders):
            return False
        self.before = team_objective(values, self.objective, self.baseline)
        self.base = {r: release.get(r, v) for r, v in values.items()}
        return True

    def values_after(self, placements: tuple[Placement, ...]) -> dict[str, float]:
        """Every robot's value (s) once ``placements`` are made, in order."""
        values = dict(self.base)
        for place in placements:
            values.update(zip(place.team, place.values, strict=True))
        return values

    def step(self, bids: Mapping[tuple[str, tuple[str, ...]], BookedBid]) -> tuple[Placement, ...] | None:
        """Take the bids (task, sorted team) priced in the step after :attr:`prefix`; return the
        placements to price the next step after, or ``None`` once every rollout is done.

        Bids stand from one step to the next: a robot's schedule changes only when a task is
        placed with it, so only the team of the last placement prices again (:meth:`repricing`);
        the others' bids, and the pairs of two others, stay as priced for the parent step."""
        book = {
            key: bid
            for key, bid in self._parent.items()
            if key[0] not in {p.task_id for p in self.prefix}
            and not (self.prefix and set(key[1]) & set(self.prefix[-1].team))
        }
        book.update(bids)
        if not self.prefix:
            self._root = book
        self._book = book
        placed = {p.task_id for p in self.prefix}
        current = self.values_after(self.prefix)
        found: list[tuple[tuple[float, float], str, tuple[str, ...], Placement]] = []
        for (task_id, _), bid in sorted(book.items()):
            team = bid.plan.robots
            if task_id in placed or task_id not in self.held or len(bid.values) != len(team):
                continue
            if any(r not in current for r in team):
                continue
            trial = dict(current)
            trial.update(zip(team, bid.values, strict=True))
            after = team_objective(trial, self.objective, self.baseline)
            found.append((after, task_id, tuple(sorted(team)), Placement(task_id, team, bid.values, bid)))
        found.sort(key=lambda f: f[:3])
        if not self.prefix:
            # the first award of each rollout: the best bid of each task and team size, so a
            # task done alone competes with the same task done by a pair
            firsts: dict[tuple[str, int], Placement] = {}
            for f in found:
                firsts.setdefault((f[1], len(f[2])), f[3])
            ranked = list(firsts.values())[: self.width]
            self.todo = [(order, (first,)) for first in ranked for order in ("ssi", "market")]
        elif found:
            if self.order == "market":
                found = [f for f in found if f[1] not in self.meetings] or found
                found = [f for f in found if f[1] in self.team_tasks] or found
            self.todo.insert(0, (self.order, (*self.prefix, found[0][3])))
        # (a recreation in which some task found no bid is dropped)
        while self.todo:
            order, nxt = self.todo.pop(0)
            if len(nxt) < len(self.tasks):
                self._parent = self._book if len(nxt) > 1 else self._root
                self.prefix, self.order = nxt, order
                return nxt
            final = team_objective(self.values_after(nxt), self.objective, self.baseline)
            if self.best is None or final < self.best[0]:
                self.best = (final, nxt)
        return None

    def repricing(self) -> tuple[str, ...]:
        """The robots that price the next step: the team of the last placement (every robot at
        the first step)."""
        return tuple(sorted(self.prefix[-1].team)) if self.prefix else ()

    def result(self) -> tuple[Placement, ...]:
        """The best finished recreation, if it beats the plan by more than the threshold."""
        if self.best is None or not improves(self.best[0], self.before, self.threshold):
            return ()
        return self.best[1]
