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
it was.  Bids stand from step to step: only the robots of the last placement price again; a
step that leaves every schedule as one already priced is not priced again, and a rollout that
cannot beat the best recreation found (a lower bound from its placements and bids) is dropped.

Once every rollout is done, detours (limited discrepancy search, Harvey and Ginsberg): at each of
the best recreation's last steps, another placement that step's bids offer starts a rollout of
its own, and again around each better recreation found.  SSI's MiniMax step is myopic: with
two pairs' chains, the cheapest next push often goes to the pair that must then also take the
one after, where giving it to the other pair (or re-forming the pairs for it) ends both chains
earlier; such a plan is one placement away from the best rollout, a few steps deep.

Then exchanges (:mod:`auctioneer.exchanges`): the best recreation replayed with one change made
and every other placement kept.  A replay needs one bid per step, so its calls name the bids
(:meth:`Recreation.wanted`, ``CallForBids.wanted``): the next step's, and every later step's whose
team no step in between shares a robot with; a step whose bid stands takes no call.  The robots
remember only their last calls' bids: a best plan found longer ago is priced again, as a replay
of its own from the first step, before it is made.

Once the exchanges converge, kicks: the best plan with its tail handed to other robots (a
relabelling, :func:`auctioneer.exchanges.relabellings`), replayed, and the exchanges going on from
it though it is worse than the best (:meth:`Recreation._kick`): the local optima that a descent
from the best plan cannot leave.

This module is the auctioneer's bookkeeping, pure: which task to place next and which
recreation won.  The auctioneer sends the calls and makes the move.

Reference: Schrimpf, Schneider, Stamm-Wilbrandt and Dueck, "Record breaking optimization results
using the ruin and recreate principle", J. Comput. Phys. 159 (2000); Zheng, Koenig and Tovey,
"Improving sequential single-item auctions", IROS 2006 (rollouts); Harvey and Ginsberg,
"Limited discrepancy search", IJCAI 1995 (detours).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

from auctioneer.bid_book import BookedBid
from auctioneer.exchanges import Script, neighbours, relabellings, routes
from auctioneer.trading import improves, team_objective
from protocol.messages import REMEMBERED_CALLS, Objective

FRESH_STEPS = REMEMBERED_CALLS - 16
"""How many steps (calls) back the bids of the recreation made may be: a robot remembers the
bids and consents of its last :data:`protocol.messages.REMEMBERED_CALLS` calls, and an award of
an older bid is refused (the task then goes back on the market); a few calls to spare.  A
recreation that found its best plan longer ago prices it again before it is made
(:meth:`Recreation.result`)."""

MAX_STEPS = 1500
"""Steps a recreation searches at most (then at most one step per task to price its best
plan again, :data:`FRESH_STEPS`): what one recreation may cost.  Most recreations converge in
far fewer; a push-heavy one with kicks (:meth:`Recreation._kick`) needs about 1100-1350.  A
replayed step costs each robot it asks one frame (protocol 14), so the steps fit the gate's
burst of frames per sender (:class:`protocol.authority.Limits`) even where the simulator
delivers a whole recreation at one instant (:data:`FRAMES_PER_ROBOT`)."""

FRAMES_PER_ROBOT = 1200
"""Frames a recreation's calls may draw from one robot before its search stops (then its best
plan is priced again if need be, a frame per task at most): well within the gate's burst of
2000 frames per sender, the rest left for the market around it, since the simulator delivers
a whole recreation at one instant and the gate's bucket does not refill meanwhile (live, the
steps take time and it does).  A replayed step costs each robot it asks one frame; a step
that re-prices every task a few."""

CONFIRM = "confirm"
"""The order of the replay that prices the best plan again with fresh bids."""

_Key = tuple[str, tuple[str, ...]]
"""A bid's place in a step's book: (task id, sorted team)."""

_Signature = frozenset[tuple[str, tuple[BookedBid, ...]]]
"""For each robot, the bids placed with it in order (:func:`_signature`)."""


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
    detours: int = 0
    """Once every rollout is done, how many other placements per step of the best recreation
    start a rollout of their own (:meth:`_detour`); 0: none."""
    detour_depth: int = 3
    """At how many of the best recreation's last steps detours start."""
    exchanges: int = 0
    """Once rollouts and detours are done, how many exchanges of the best recreation are
    replayed, and as many again around each better plan they find (:mod:`auctioneer.exchanges`;
    the search's steps, :attr:`max_steps`, bound them all); 0: none."""
    kicks: int = 0
    """Once the exchanges around the best recreation converged, how many relabellings of its
    tail (:func:`auctioneer.exchanges.relabellings`) are replayed as kicks, the exchanges then
    going on from the best of them though it is worse than the best plan (:meth:`_kick`); 0:
    none."""
    seeds: tuple[Script, ...] = ()
    """Plans replayed from the first step besides the rollouts (a line shift's,
    :mod:`auctioneer.line_shifts`): each places every task as its script says, cut as a
    rollout is once it cannot beat the plan; the exchanges go on from the best plan found, as
    from a rollout's."""
    before: tuple[float, float] = (0.0, 0.0)
    base: dict[str, float] = field(default_factory=dict)
    """Robot -> its value (s) with every task of the recreation released."""
    prefix: tuple[Placement, ...] = ()
    """The placements the step under way was priced after."""
    order: str = "ssi"
    """How the recreation under way places its next task: ``ssi`` or ``market``."""
    todo: list[tuple[str, tuple[Placement, ...], tuple[float, float]]] = field(default_factory=list)
    """Rollouts to extend: (order, placements, the team objective after them)."""
    best: tuple[tuple[float, float], tuple[Placement, ...]] | None = None
    best_order: str = "ssi"
    """The order of the rollout that found :attr:`best`."""
    cut: int = 0
    """Rollouts dropped by the bound (:meth:`step`)."""
    steps: int = 0
    """Steps priced so far (calls answered, :meth:`step`)."""
    _detoured: tuple[float, float] | None = None
    """The team objective of the last best recreation detoured from (:meth:`_detour`)."""
    _exchanged: tuple[float, float] | None = None
    """The team objective of the last best recreation exchanged around (:meth:`_exchange`)."""
    _widened: tuple[float, float] | None = None
    """The team objective of the last best recreation the wide neighbourhood was tried around."""
    _centre: tuple[tuple[float, float], tuple[Placement, ...]] | None = None
    """The plan the exchanges go on from after a kick (the best replay since it, perhaps worse
    than :attr:`best`); ``None``: the best plan (:meth:`_around`)."""
    _kicked: tuple[float, float] | None = None
    """The team objective of the last best recreation kicked from (:meth:`_kick`)."""
    _kick_plans: list[frozenset[tuple[str, tuple[str, ...]]]] = field(default_factory=list)
    """The routes of the relabellings of the last kick, in order; each is descended from once."""
    _finished: dict[
        frozenset[tuple[str, tuple[str, ...]]], tuple[tuple[float, float], tuple[Placement, ...]]
    ] = field(default_factory=dict)
    """Routes -> the team objective and placements of every replay that finished."""
    _scripts: dict[str, Script] = field(default_factory=dict)
    """Replay order -> the (task, sorted team) it places at each step (:meth:`_exchange`)."""
    _parent: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    """The bids of the step the one under way extends (standing, see :meth:`step`)."""
    _book: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    _root: Mapping[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    _priced: dict[_Signature, Mapping[tuple[str, tuple[str, ...]], BookedBid]] = field(default_factory=dict)
    """The book of every step priced so far, by what it was priced after (:func:`_signature`)."""
    _partial: dict[_Signature, dict[_Key, BookedBid]] = field(default_factory=dict)
    """The bids known of steps only replays priced (:meth:`wanted`): some of each book, every
    one of them as the full book would have it."""
    _wanted: tuple[_Key, ...] = ()
    """The bids the step under way asks for (empty: every bid of the team that reprices)."""
    _ages: dict[str, int] = field(default_factory=dict)
    """Call (auction id) -> the step it was (:attr:`steps` then)."""
    _fresh: dict[_Signature, dict[_Key, BookedBid]] = field(default_factory=dict)
    """The books of the replay that prices the best plan again (:data:`CONFIRM`): its own bids
    only, none of the search's."""
    _confirmed: bool = False
    max_steps: int = MAX_STEPS
    """Steps the search prices at most (:data:`MAX_STEPS`)."""
    frames: Counter[str] = field(default_factory=Counter)
    """Robot -> the frames it sent answering this recreation's calls (the auctioneer counts)."""
    max_frames: int = FRAMES_PER_ROBOT
    """Frames one robot may send before the search stops (:data:`FRAMES_PER_ROBOT`)."""
    fresh_steps: int = FRESH_STEPS
    """How many steps back the made recreation's bids may be (:data:`FRESH_STEPS`)."""
    _replayed: set[frozenset[tuple[str, tuple[str, ...]]]] = field(default_factory=set)
    """The routes (:func:`auctioneer.exchanges.routes`) of every plan replayed or exchanged around."""
    _seen: set[tuple[str, _Signature]] = field(default_factory=set)
    """(order, signature) of every step a rollout reached: a rollout reaching one again would
    go on as the first did, to the same end."""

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
        the others' bids, and the pairs of two others, stay as priced for the parent step.

        Two cuts make a recreation cheaper without changing which one wins:

        - a step that leaves every schedule as a step already priced did (the same bids placed
          with each robot in the same order, :func:`_signature`: the two orders of one first
          award until they part, two tasks of disjoint teams placed one way round and the
          other) is not priced again, its book is remembered; a rollout that reaches it again
          under the same order is dropped, since it would go on as the first did;
        - a robot's value never falls when a task is placed with it, so the team objective after
          the placements so far, under ``makespan`` raised to what the bids of the tasks still
          to place allow (:meth:`_floor`), bounds from below every recreation that extends
          them: a rollout whose bound is already no better than the best finished recreation,
          or than the plan by the threshold, is dropped.  The rollouts run depth first, so the
          first one finished bounds the others early."""
        self.steps += 1
        for bid in bids.values():
            self._ages.setdefault(bid.auction_id, self.steps)
        merged = _standing(self._parent, self.prefix)
        full = not self._wanted
        if not full:
            merged.update(self._partials().get(_signature(self.prefix), {}))
        merged.update(bids)
        book: Mapping[tuple[str, tuple[str, ...]], BookedBid] = merged
        while True:
            if full:
                self._priced[_signature(self.prefix)] = book
                if not self.prefix:
                    self._root = book
            else:
                self._partials()[_signature(self.prefix)] = dict(book)
            self._book = book
            self._extend(book)
            nxt = self._next()
            if nxt is None:
                return None
            if self.order in self._scripts:
                # a replay needs one bid per step: none is asked while the book has it
                book, full, self._wanted = self._replay_book(nxt, self._scripts[self.order])
                if self._wanted:
                    return nxt
                continue
            self._wanted = ()
            known = self._priced.get(_signature(nxt))
            if known is None:
                return nxt
            book, full = known, True

    def _book_of(self, prefix: tuple[Placement, ...]) -> Mapping[_Key, BookedBid]:
        """The bids known of the step after ``prefix``: its whole book if a step priced it, else
        the ones replays asked for."""
        sig = _signature(prefix)
        known = None if self.order == CONFIRM else self._priced.get(sig)
        return known if known is not None else self._partials().get(sig, {})

    def _partials(self) -> dict[_Signature, dict[_Key, BookedBid]]:
        """Where the books of replays are kept: the search's, or the confirming replay's own."""
        return self._fresh if self.order == CONFIRM else self._partial

    def _replay_book(
        self, prefix: tuple[Placement, ...], script: Script
    ) -> tuple[Mapping[_Key, BookedBid], bool, tuple[_Key, ...]]:
        """The bids known after ``prefix`` (of a replay of ``script``), whether that is the
        whole book, and the bids to ask for (:meth:`wanted`; none if the book has the next
        step's).  Asked: the next step's and every later step's whose team no step before it
        (from the next on) shares a robot with, so priced now as it will be placed; a chain of
        two pairs takes about half as many calls as steps."""
        known = None if self.order == CONFIRM else self._priced.get(_signature(prefix))
        if known is not None:
            book: Mapping[_Key, BookedBid] = known
        else:
            book = _standing(self._parent, prefix) if prefix else {}
            book.update(self._partials().get(_signature(prefix), {}))
        rest = script[len(prefix) :]
        if not rest or rest[0] in book:
            return book, known is not None, ()
        used: set[str] = set()
        asked: list[_Key] = []
        for key in rest:
            if not used & set(key[1]) and key not in book:
                asked.append(key)
            used.update(key[1])
        return book, known is not None, tuple(asked)

    def wanted(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        """The bids (task, sorted team) the next step asks for (``CallForBids.wanted``); empty:
        the team of :meth:`repricing` prices every task still to place, with every partner."""
        return self._wanted

    def _extend(self, book: Mapping[tuple[str, tuple[str, ...]], BookedBid]) -> None:
        """Queue the rollouts that extend :attr:`prefix` by one placement from ``book``."""
        found = self._candidates(self.prefix, book)
        if self.order in self._scripts:
            # a replay places what its script says, or ends (no bid for it: dropped)
            script = self._scripts[self.order]
            want = script[len(self.prefix)]
            hit = next((f for f in found if (f[1], f[2]) == want), None)
            if hit is not None:
                nxt = (*self.prefix, hit[3])
                bound = self._replay_bound(nxt, book, script)
                self.todo.insert(0, (self.order, nxt, bound))
            return
        floor = self._floor(found)
        if not self.prefix:
            # the first award of each rollout: the best bid of each task and team size, so a
            # task done alone competes with the same task done by a pair
            firsts: dict[tuple[str, int], tuple[tuple[float, float], Placement]] = {}
            for f in found:
                firsts.setdefault((f[1], len(f[2])), (f[0], f[3]))
            ranked = list(firsts.values())[: self.width]
            self.todo = [
                (order, (first,), (max(floor, after[0]), after[1]))
                for after, first in ranked
                for order in ("ssi", "market")
            ]
            for number, seed in enumerate(self.seeds):
                hit = next((f for f in found if (f[1], f[2]) == seed[0]), None)
                if hit is None or len(seed) != len(self.tasks):
                    continue  # nobody bid for its first placement, or it is not a plan of the tasks
                name = f"seed{number}"
                self._scripts[name] = seed
                self._replayed.add(routes(seed))
                start = (hit[3],)
                self.todo.append(
                    (name, start, (max(floor, self._replay_bound(start, book, seed)[0]), hit[0][1]))
                )
        elif found:
            if self.order == "market":
                found = [f for f in found if f[1] not in self.meetings] or found
                found = [f for f in found if f[1] in self.team_tasks] or found
            after = found[0][0]
            self.todo.insert(0, (self.order, (*self.prefix, found[0][3]), (max(floor, after[0]), after[1])))
        # (a recreation in which some task found no bid is dropped)

    def _candidates(
        self, prefix: tuple[Placement, ...], book: Mapping[tuple[str, tuple[str, ...]], BookedBid]
    ) -> list[tuple[tuple[float, float], str, tuple[str, ...], Placement]]:
        """Every placement ``book`` (priced after ``prefix``) offers, best first: (the team
        objective after it, task, sorted team, the placement)."""
        placed = {p.task_id for p in prefix}
        current = self.values_after(prefix)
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
        return found

    def _detour(self) -> bool:
        """Queue rollouts around the best recreation (limited discrepancy search): at each of
        its last :attr:`detour_depth` steps, the :attr:`detours` best other placements that
        step's book offers (another team for a task, or another task), each continued under the
        best one's order; the books are the ones the rollouts priced, so a detour at the last
        step costs no call, one at the step before it one.  A move
        the rollouts from the first award do not make — a push taken from one pair's chain and
        put in another's, two pairs re-formed — is one placement away from the best plan.  Run
        again around each recreation found that beats the last one detoured from by more than
        the threshold; ``False`` if nothing was queued."""
        if not self.detours or self.best is None:
            return False
        if self._detoured is not None and not improves(self.best[0], self._detoured, self.threshold):
            return False
        best = self.best[1]
        self._detoured = self.best[0]
        # the last steps first: a detour there costs fewest steps (none at the last one)
        for depth in range(len(best) - 1, max(-1, len(best) - 1 - self.detour_depth), -1):
            prefix = best[:depth]
            book = self._priced.get(_signature(prefix))
            if book is None:
                continue
            found = self._candidates(prefix, book)
            floor = self._floor(found)
            taken = 0
            for after, task_id, team, place in found:
                if taken >= self.detours:
                    break
                if (task_id, team) == (best[depth].task_id, tuple(sorted(best[depth].team))):
                    continue
                nxt = (*prefix, place)
                if (self.best_order, _signature(nxt)) in self._seen:
                    continue
                taken += 1
                self.todo.append((self.best_order, nxt, (max(floor, after[0]), after[1])))
        return bool(self.todo)

    def _exchange(self) -> bool:
        """Queue replays of the best recreation with one exchange made (a local search over its
        placements, :func:`auctioneer.exchanges.neighbours`): two tasks' teams swapped, two
        pairs re-formed, a task given to another team, a task placed earlier; every other
        placement kept, in its order.  A rollout or a detour re-decides everything after its
        discrepancy by SSI, which puts back the myopic choice the exchange undid; a replay keeps
        the rest of the plan.  Of the neighbours, the cheapest (the latest first change: the steps
        before it are priced already) that can still win (their bound, :meth:`_promising`: one
        that cannot would be dropped as soon as it came up), at most :attr:`exchanges` of them,
        then the least bound first; none once the search priced :attr:`max_steps` steps.  Run
        again around each better recreation found, after its detours, with :attr:`exchanges`
        replays more each time: the search goes on from the better plan (an iterated local
        search) until no neighbour beats it or the steps run out.  ``False`` if nothing was
        queued."""
        centre = self._around()
        if centre is None or not self.exchanges:
            return False
        wide = False
        if self._exchanged is not None and not improves(centre[0], self._exchanged, self.threshold):
            if self._centre is not None or self._widened == self._exchanged:
                return False
            # no neighbour beat it: once, around the same plan, the wide neighbourhood (it comes
            # only after the first four kinds converged, so it never displaces one of theirs)
            wide, self._widened = True, self._exchanged
        best = centre[1]
        if not wide:
            self._exchanged = centre[0]
        plan = tuple((p.task_id, tuple(sorted(p.team))) for p in best)
        self._replayed.add(routes(plan))
        teams: dict[str, list[tuple[str, ...]]] = {}
        for _, task_id, team, _ in sorted(self._candidates((), self._root), key=lambda f: f[1:3]):
            teams.setdefault(task_id, []).append(team)
        queued: list[
            tuple[tuple[float, float], int, int, tuple[Script, tuple[Placement, ...], tuple[float, float]]]
        ] = []
        for first, script in neighbours(plan, teams, wide=wide):
            if len(queued) >= self.exchanges:
                break
            if routes(script) in self._replayed:
                continue  # the same plan as one replayed already
            prefix = best[:first]
            book = self._priced.get(_signature(prefix))
            if book is not None:
                found = self._candidates(prefix, book)
                hit = next((f for f in found if (f[1], f[2]) == script[first]), None)
                if hit is None:
                    continue  # nobody bid for the exchanged placement
                start = (*prefix, hit[3])
                bound = max(self._floor(found), self._replay_bound(start, book, script)[0]), hit[0][1]
            elif first and _signature(prefix) in self._partial:
                # a replay's plan: its steps are known only in part, the exchanged bid is asked
                start = prefix
                bound = self._replay_bound(prefix, self._partial[_signature(prefix)], script)
            else:
                continue
            if not self._promising(bound, "replay"):
                continue  # it would be dropped as soon as it came up: room for another
            queued.append((bound, -first, len(queued), (script, start, bound)))
        # the most promising first (the least bound, then the cheapest): the steps run out
        # before the neighbours do
        queued.sort(key=lambda q: q[:3])
        for _, _, _, (exchanged, start, bound) in queued:
            name = f"replay{len(self._scripts)}"
            self._scripts[name] = exchanged
            self._replayed.add(routes(exchanged))
            self.todo.append((name, start, bound))
        return bool(self.todo)

    def _floor(self, found: list[tuple[tuple[float, float], str, tuple[str, ...], Placement]]) -> float:
        """Under ``makespan``, a lower bound (s) of the latest finish of every recreation that
        extends the step's placements: each task still to place ends up with some team, whose
        values then are no lower than its bid's now, so the latest finish is at least, for every
        such task, the least its bids leave it at.  (0 under ``total-time``: a robot's cost of
        one more task may fall as its route fills.)"""
        if self.objective != "makespan":
            return 0.0
        least: dict[str, float] = {}
        for after, task_id, _, _ in found:
            least[task_id] = min(least.get(task_id, after[0]), after[0])
        return max(least.values(), default=0.0)

    def _replay_bound(
        self, placed: tuple[Placement, ...], book: Mapping[_Key, BookedBid], script: Script
    ) -> tuple[float, float]:
        """A lower bound of where a replay of ``script`` ends once ``placed`` (its first steps)
        are made: the team objective after them, under ``makespan`` raised to every value of
        the bids ``book`` (priced after ``placed`` or before its last placement) has for the
        script's later steps (a robot's value never falls when a task is placed with it, and
        the script says who does each)."""
        after = team_objective(self.values_after(placed), self.objective, self.baseline)
        if self.objective != "makespan":
            return after
        least = after[0]
        for key in script[len(placed) :]:
            bid = book.get(key)
            if bid is not None and bid.values:
                least = max(least, *bid.values)
        return (least, after[1])

    def _next(self) -> tuple[Placement, ...] | None:
        """Make the next queued rollout the one under way and return its placements (``None``:
        every rollout is done); finished ones are scored, hopeless ones dropped."""
        while self.todo or self._detour() or self._exchange() or self._kick() or self._confirm():
            order, nxt, bound = self.todo.pop(0)
            if order != CONFIRM and not self._promising(bound, order):
                self.cut += 1
                continue
            reached = (order, _signature(nxt))
            if reached in self._seen:
                continue
            self._seen.add(reached)
            if len(nxt) < len(self.tasks):
                if order != CONFIRM and (self.steps >= self.max_steps or self._out_of_frames()):
                    continue  # out of steps
                # the book nxt's last placement came from (the one just priced, but for a detour)
                self.order = order  # (the confirming replay keeps books of its own)
                self._parent = self._book_of(nxt[:-1])
                self.prefix = nxt
                return nxt
            final = team_objective(self.values_after(nxt), self.objective, self.baseline)
            if order == CONFIRM:
                # the best plan priced again: made if it still beats the plan (result)
                self.best, self._confirmed = (final, nxt), True
                return None
            if self.best is None or final < self.best[0]:
                # detours around a replay's plan go on under SSI (a script ends with its plan)
                self.best, self.best_order = (final, nxt), ("ssi" if order in self._scripts else order)
            if order in self._scripts:
                self._finished.setdefault(routes(self._scripts[order]), (final, nxt))
                if self._centre is not None and final < self._centre[0]:
                    self._centre = (final, nxt)  # the search goes on from here
        return None

    def _out_of_frames(self) -> bool:
        """Whether a robot sent so many frames to this recreation that the search must stop."""
        return max(self.frames.values(), default=0) >= self.max_frames

    def _stale(self) -> bool:
        """Whether a bid of the best plan was made so many calls ago that a robot may have
        forgotten it by the time the plan is awarded (:attr:`fresh_steps`)."""
        if self.best is None:
            return False
        oldest = min(self._ages.get(p.bid.auction_id, 0) for p in self.best[1])
        return self.steps + len(self.tasks) - oldest >= self.fresh_steps

    def _confirm(self) -> bool:
        """Once the search is done, queue the replay that prices the best plan again from the
        first step, asking each team for its bid of the plan (:meth:`wanted`), if its bids are
        stale (:meth:`_stale`) and it beats the plan; ``False`` if nothing was queued."""
        if self._confirmed or CONFIRM in self._scripts or not self.result() or not self._stale():
            return False
        assert self.best is not None
        self._scripts[CONFIRM] = tuple((p.task_id, tuple(sorted(p.team))) for p in self.best[1])
        self.todo.append((CONFIRM, (), self.best[0]))
        return True

    def _around(self) -> tuple[tuple[float, float], tuple[Placement, ...]] | None:
        """The plan the exchanges go on from: the best one since the last kick, else the best."""
        return self._centre if self._centre is not None else self.best

    def _kick(self) -> bool:
        """Once the exchanges around the best recreation converged, its wide neighbourhood too,
        kick (an iterated local
        search's kick, Lourenço, Martin and Stützle): replay the best plan with its tail, from
        its middle step on, relabelled (:func:`auctioneer.exchanges.relabellings`, at most
        :attr:`kicks` of them: every pair of the tail re-formed, each chain handed to other
        robots), then descend from each of them in turn, the shortest first: the exchanges go
        on from it (:meth:`_around`) though it is worse than the best plan, their replays cut
        against it rather than against the best, until none beats it.  A local search from a
        worse plan reaches local optima the best one's neighbourhood does not; any plan on the
        way that beats the best is the best.  Kicks start only once everything else converged,
        so within the same steps they never make the recreation worse than without them.  Once
        per best plan (descents from the kicks are plain: no wide round); ``False`` once every
        kick of it was descended from and nothing else is queued."""
        if not self.kicks or not self.exchanges or self.best is None:
            return False
        if self._kicked is None or improves(self.best[0], self._kicked, self.threshold):
            self._kicked, self._centre = self.best[0], None
            best = self.best[1]
            plan = tuple((p.task_id, tuple(sorted(p.team))) for p in best)
            start = len(best) // 2
            self._kick_plans = []
            for script in relabellings(plan, start, self.kicks):
                key = routes(script)
                self._kick_plans.append(key)
                if key in self._finished:
                    continue  # replayed already (an exchange of an earlier plan): known
                name = f"kick{len(self._scripts)}"
                self._scripts[name] = script
                self._replayed.add(key)
                self.todo.append((name, best[:start], (0.0, 0.0)))
            if self.todo:
                return True
        # the kicks are priced: descend from the shortest one not descended from yet
        while self._kick_plans:
            known = [(self._finished[k], n, k) for n, k in enumerate(self._kick_plans) if k in self._finished]
            if not known:
                self._kick_plans = []
                break
            (start_plan, _, key) = min(known, key=lambda f: (f[0][0], f[1]))
            self._kick_plans.remove(key)
            self._centre, self._exchanged = start_plan, None
            if self._exchange():
                return True
        # every kick descended from: the exchanges go on around the best plan (its wide
        # neighbourhood, if not tried yet)
        self._centre, self._exchanged = None, self.best[0]
        return self._exchange()

    def _promising(self, bound: tuple[float, float], order: str = "ssi") -> bool:
        """Whether a rollout whose placements so far leave the team objective at ``bound`` (a
        lower bound of its end) can still beat the best finished recreation and the plan; a
        kick (:meth:`_kick`) always may, and after one a replay is measured against the plan
        the search goes on from (:meth:`_around`)."""
        if order.startswith("kick"):
            return True
        if self._centre is not None and (order == "replay" or order in self._scripts):
            return bound < self._centre[0]
        if self.best is not None and not bound < self.best[0]:
            return False
        return improves(bound, self.before, self.threshold)

    def repricing(self) -> tuple[str, ...]:
        """The robots that price the next step: the team of the last placement (every robot at
        the first step), or of each bid it asks for (:meth:`wanted`) the robot that makes it: the
        robot alone, or the pair's smaller id, which invites the other (whose answer is all
        the other sends: it prices nothing, so it is not asked)."""
        if self._wanted:
            return tuple(sorted({team[0] for _, team in self._wanted}))
        return tuple(sorted(self.prefix[-1].team)) if self.prefix else ()

    def result(self) -> tuple[Placement, ...]:
        """The best finished recreation, if it beats the plan by more than the threshold and its
        bids are fresh (priced again if need be: :meth:`_confirm`; if that replay found no bid
        for a step, nothing is made)."""
        if self.best is None or not improves(self.best[0], self.before, self.threshold):
            return ()
        if CONFIRM in self._scripts and not self._confirmed:
            return ()
        return self.best[1]


def _standing(book: Mapping[_Key, BookedBid], prefix: tuple[Placement, ...]) -> dict[_Key, BookedBid]:
    """The bids of ``book`` (priced after ``prefix`` but its last placement) that still stand
    after ``prefix``: a robot's schedule changes only when a task is placed with it, so only the
    bids of the last placement's team, and for the placed tasks, fall."""
    if not prefix:
        return dict(book)
    placed = {p.task_id for p in prefix}
    team = set(prefix[-1].team)
    return {key: bid for key, bid in book.items() if key[0] not in placed and not set(key[1]) & team}


def _signature(placements: tuple[Placement, ...]) -> frozenset[tuple[str, tuple[BookedBid, ...]]]:
    """What a step is priced after: for each robot, the bids placed with it, in order.  Two
    rollouts that place the same bids with each robot in the same order (two tasks of disjoint
    teams, placed one way round and the other) leave every schedule the same: a robot commits a
    placed task from its bid's plan, on its schedule as the earlier placements left it."""
    mine: dict[str, list[BookedBid]] = {}
    for place in placements:
        for robot in place.team:
            mine.setdefault(robot, []).append(place.bid)
    return frozenset((robot, tuple(bids)) for robot, bids in mine.items())
