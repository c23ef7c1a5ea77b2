"""The robot agent: a sans-I/O state machine, ``handle(event, now) -> list[Action]``.

It prices tasks (:mod:`agents.pricing`) against its committed work (:mod:`agents.schedule`),
bids, forms pairs, commits awards and reports progress on timers.  No zenoh, no clock, no
randomness: the simulator and the zenoh runtime drive the same object (``docs/CONTRACTS.md``).

Pair flow (one pair bid per pair and task):

1. On ``CallForBids`` a robot invites, for each push and rendezvous task, up to ``max_partners``
   peers whose id is **larger** than its own (so the two robots of a pair never both invite; the
   inviter tries both orders of a push itself).  Peers come from ``CallForBids.robots``,
   ``RobotState`` broadcasts, ``PeerJoined`` and invitations; the most promising by a
   straight-line estimate are invited first.
   All the tasks one call invites a partner to go in one ``TeamInvite`` (a task that teams of
   three or more may do in one of its own, so its coalition bids see the answers in the order
   of the invitations).
2. The invited robot answers ``TeamReply`` to the inviter **and** to the auctioneer, one answer
   per task of the invitation, with consent and its availability after its committed work
   (never earlier than the auction's award time).
3. The inviter prices the pair with the meet-point solver and bids for it (a ``Bid`` whose
   ``plan.robots`` lists the pusher first, in the ``Bids`` frame of that reply).  A refusal, or
   a team no faster than pushing alone, yields no pair bid.
4. On ``Award`` each robot re-builds its own leg from the plan's meeting point and time and its
   current committed work, and refuses (``AwardAck(accepted=False)``, with the reason) if it can
   no longer make the meeting: a robot is never double-booked.

Teams of three or more (``agents.coalition``): the inviter invites at least ``k - 1`` peers;
each consent adds a partner, and once ``k - 1`` have consented every new consent may make a better
team, which the inviter bids for too (a new team, so a new bid); the auctioneer takes a team's
bid only with every member's consent.  A member that cannot make the meeting refuses its award,
and the loss of any member re-auctions the task and releases the others.

Bids travel in frames: everything one event prices goes out in one ``Bids`` frame per auction
(the call itself: every single-robot bid; a partner's reply: the team bids it made possible),
and the frame after which no invitation is outstanding says so (``more=False``, with the count
of the auction's bids).  A robot without team tasks answers a call with exactly one frame.

Timing: a bid assumes work starts no earlier than ``deadline + start_margin`` (the award cannot
arrive sooner).  Live drivers, whose awards arrive some milliseconds after the deadline, set
``start_margin`` to cover that delay.

The class keeps the dispatch, pricing, invitations, awards and trade quotes; it composes its
progress reports on timers (:mod:`agents.progress`) and the calls that wait for their base call
or for an award (:mod:`agents.call_order`) as components holding their own state, and the
records of remembered calls, offers and one event's outbox (:mod:`agents.auctions`,
:mod:`agents.offers`, :mod:`agents.outbox`).
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections import OrderedDict
from collections.abc import Collection, Iterator, Mapping, Sequence
from typing import Any

from agents.auctions import KEEP_AUCTIONS, Auction
from agents.call_order import CallOrder
from agents.coalition import best_team, coalition_sizes
from agents.envelope import Envelopes
from agents.floors import FloorBidding
from agents.insertion_bound import MakespanBound
from agents.kinds import KindPricing, pricing_for
from agents.left_out import LeftOut
from agents.offers import BoundedPair, Offer, offer_key
from agents.outbox import Outbox
from agents.pair_insertion import Slot, best_team_insertion, least_tail, slots, team_price, with_tail
from agents.pair_quotes import PairQuotes
from agents.price_book import Page, PriceBook
from agents.pricing import (
    Availability,
    NoBid,
    Quote,
    is_pair_task,
    pair_role,
    quote_single,
    rank_partners,
)
from agents.progress import ProgressReports
from agents.progress import timer_name as timer_name  # where it was named before
from agents.route_improvement import improve_route
from agents.routes import TIME_TOLERANCE, Geometry, Point
from agents.schedule import Job, MissedMeeting, Schedule, Task, can_do_alone, single_job, solo_not_before
from agents.swap_screen import screen_swaps
from agents.trade_memo import TradeMemo
from agents.trading import (
    releasable,
    schedule_value,
    schedule_without,
    team_releasable,
    trial_copy,
    value_with,
    value_without,
)
from meetpoint import GeometryError, World
from protocol.actions import (
    BROADCAST,
    Action,
    Event,
    PeerJoined,
    PeerLost,
    Rejected,
    Resumed,
    Send,
    TimerFired,
)
from protocol.messages import (
    AUCTIONEER_ID,
    MAX_REASON_CHARS,
    Award,
    AwardAck,
    Bid,
    Bids,
    CallForBids,
    CancelTask,
    Objective,
    PairFloor,
    PlanSummary,
    Release,
    ReleaseAck,
    Resync,
    RobotState,
    SwapPrice,
    TeamAnswer,
    TeamInvite,
    TeamReply,
    TeamSlot,
    TradeCall,
    TradePrice,
    TradeQuote,
)
from protocol.tasks.visit import VisitTask

_Auction = Auction
"""The name :class:`agents.auctions.Auction` had here (tests build one)."""


class RobotAgent:
    """One robot of swarm ``swarm``: at ``position`` (m), moving at ``speed`` (m/s) in ``world``.

    ``max_partners``: how many peers it invites per pair task and auction.  ``start_margin`` (s):
    added to an auction's deadline to get the earliest start of awarded work.  ``share_state``:
    also broadcast its ``RobotState`` to peers (they use it to pick partners).  ``geometry``: the
    memoised paths to use (default: new ones for ``world``), e.g. ones planned before it starts.
    ``pair_slots``: places a new team leg may take in its schedule, the end of its work included
    (1: team tasks only ever go after all committed work; see :mod:`agents.pair_insertion`).
    ``before_meetings``: a new task may go before a committed pair leg whose meeting the robot
    still makes (:meth:`agents.schedule.Schedule.insertion_anchor`).  ``swap_candidates``: in a
    trade round that asks for swaps, the tasks of other robots it quotes exchanges for, at most:
    the ones it would insert most cheaply (``None``: every one).
    """

    def __init__(
        self,
        robot_id: str,
        swarm: str,
        world: World,
        position: Point,
        speed: float,
        *,
        max_partners: int = 3,
        start_margin: float = 0.0,
        share_state: bool = True,
        geometry: Geometry | None = None,
        pair_slots: int = 1,
        before_meetings: bool = False,
        swap_candidates: int | None = None,
    ) -> None:
        if robot_id in (AUCTIONEER_ID, BROADCAST) or not robot_id:
            raise ValueError(f"robot_id {robot_id!r} is reserved or empty")
        if not (math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"robot {robot_id!r}: speed must be finite and > 0 m/s, got {speed!r}")
        if pair_slots < 1:
            raise ValueError(f"robot {robot_id!r}: pair_slots must be >= 1, got {pair_slots}")
        if swap_candidates is not None and swap_candidates < 0:
            raise ValueError(f"robot {robot_id!r}: swap_candidates must be >= 0, got {swap_candidates}")
        if max_partners < 0:
            raise ValueError(f"robot {robot_id!r}: max_partners must be >= 0, got {max_partners}")
        if not (math.isfinite(start_margin) and start_margin >= 0.0):
            raise ValueError(f"robot {robot_id!r}: start_margin must be >= 0 s, got {start_margin}")
        pos = (float(position[0]), float(position[1]))
        if not world.is_free(pos):
            raise ValueError(f"robot {robot_id!r}: position {pos} is inside an obstacle or outside the world")
        self.robot_id = robot_id
        self.swarm = swarm
        self.speed = float(speed)
        self.max_partners = max_partners
        self.start_margin = float(start_margin)
        self.share_state = share_state
        self.pair_slots = pair_slots
        self.swap_candidates = swap_candidates
        self.geometry = geometry if geometry is not None else Geometry(world)
        self.schedule = Schedule(
            geometry=self.geometry, speed=self.speed, origin_position=pos, before_meetings=before_meetings
        )
        self.pair_quotes = PairQuotes(self.geometry)
        self.floor_bidding = FloorBidding()
        self._trade_memo: TradeMemo[TradePrice | None] = TradeMemo()
        self._price_book = PriceBook()
        self._task_traits: dict[str, tuple[Task, bool, bool]] = {}
        self._peers: dict[str, Availability | None] = {}
        self._auctions: OrderedDict[str, Auction] = OrderedDict()
        self._tasks: dict[str, Task] = {}
        self._offers: dict[tuple[str, str, tuple[str, ...]], Offer] = {}
        self._invited: set[tuple[str, str, str]] = set()
        self._pricing: dict[str, int] = {}
        """Auctions I price in and have not yet sent my last ``Bids`` frame for -> bids sent in them."""
        self._consented: dict[tuple[str, str], dict[str, Availability]] = {}  # (auction, task) -> partners
        self._bounded: dict[tuple[str, str], BoundedPair] = {}  # (task, partner) -> a pair floor's answer
        self._early_invites: list[TeamInvite] = []
        self.call_order = CallOrder(robot_id, self._auctions)
        """Calls that wait for their base call or for my award (:mod:`agents.call_order`)."""
        self._reported_state: tuple[Point, float] | None = None
        self._envelopes = Envelopes(swarm, robot_id)
        """The ids of my messages (its own object: my parts hold it with no cycle back to me)."""
        self._running = False
        self.progress = ProgressReports(self.schedule, self._envelopes)
        """Timers and reports of my committed legs (:mod:`agents.progress`)."""

    # ------------------------------------------------------------------ public API

    @property
    def peers(self) -> tuple[str, ...]:
        """Robot ids this robot knows of (candidate partners), sorted."""
        return tuple(sorted(self._peers))

    def start(self, now: float) -> list[Action]:
        """Begin at market time ``now`` (s): announce availability to the auctioneer."""
        self._running = True
        self.schedule.origin_time = float(now)
        out = Outbox()
        self._report_state(out, force=True)
        return out.actions

    def handle(self, event: Event, now: float) -> list[Action]:
        """React to one decoded message or local event at market time ``now`` (s)."""
        if not self._running:
            raise RuntimeError(f"robot {self.robot_id!r}: call start(now) before handle()")
        out = Outbox()
        self.progress.catch_up(out, now)
        if isinstance(event, TimerFired):
            self.progress.on_timer(out, event, now)
        elif isinstance(event, PeerJoined):
            if event.robot not in (self.robot_id, AUCTIONEER_ID):
                self._peers.setdefault(event.robot, None)
        elif isinstance(event, PeerLost) and event.robot == self.robot_id:
            self._on_lost_myself(out, now)
        elif isinstance(event, PeerLost):
            self._peers.pop(event.robot, None)
            self._invited = {k for k in self._invited if k[2] != event.robot}
            for auction_id in sorted(self._pricing):
                self._maybe_done(out, auction_id)
        elif isinstance(event, Resumed):
            out.log("warning", "ignored", kind="resumed")  # a driver's event for auctioneers
        elif isinstance(event, Rejected):
            out.log(
                "warning",
                "refused",
                reason=event.code,
                sender=event.sender_hint,
                detail=event.reason,
                count=event.count,
            )
        elif event.swarm != self.swarm:
            out.log("warning", "foreign_swarm", swarm=event.swarm, sender=event.sender)
        elif event.sender == self.robot_id:
            pass  # our own broadcast coming back
        elif (
            isinstance(event, CallForBids | Award | CancelTask | TradeCall | Release | Resync)
            and event.sender != AUCTIONEER_ID
        ):
            out.log("warning", "not_from_auctioneer", kind=event.kind, sender=event.sender)
        elif isinstance(event, CallForBids):
            self.call_order.on_call(out, event, lambda cfb: self._on_call_for_bids(out, cfb, now))
        elif isinstance(event, TeamInvite):
            self._on_invite(out, event, now)
        elif isinstance(event, TeamReply):
            self._on_reply(out, event, now)
            self._maybe_done(out, event.auction_id)
        elif isinstance(event, Award):
            self._on_award(out, event, now)
            self.call_order.after_award(out, event, lambda cfb: self._on_call_for_bids(out, cfb, now))
        elif isinstance(event, CancelTask):
            self._on_cancel(out, event, now)
        elif isinstance(event, TradeCall):
            self._on_trade_call(out, event, now)
        elif isinstance(event, Release):
            self._on_release(out, event, now)
        elif isinstance(event, Resync):
            self._on_resync(out, event)
        elif isinstance(event, RobotState):
            self._on_peer_state(event)
        else:
            out.log("debug", "ignored", kind=event.kind, sender=event.sender)
        self._send_invites(out)
        self._send_bids(out)
        self.progress.sync_timers(out)
        self._report_state(out)
        return out.actions

    # ------------------------------------------------------------------ auctions and bids

    def _on_call_for_bids(self, out: Outbox, cfb: CallForBids, now: float) -> None:
        earliest = max(now, cfb.deadline + self.start_margin)
        # A full call repeats the open tasks and the swarm's ids: keep one copy of each (the
        # remembered auctions would otherwise hold KEEP_AUCTIONS copies, megabytes per robot).
        # A call of changes only (protocol 11) takes the earlier call's copies: no walk.
        base = self.call_order.base_of(cfb)
        if cfb.since is not None and base is None:  # forgotten while it waited for its award
            out.log("warning", "call_base_missing", auction=cfb.auction_id, since=cfb.since)
            return
        fresh = [self._known(task) for task in cfb.tasks]
        listed = {t.id: t for t in fresh} if base is None else self._listed_since(base, cfb, fresh)
        tasks = fresh if base is None else list(listed.values())
        robots = frozenset(cfb.robots)
        last = next(reversed(self._auctions.values()), None)
        if last is not None and last.robots == robots:
            robots = last.robots
        auction = Auction(
            auction_id=cfb.auction_id,
            tasks=listed,
            deadline=cfb.deadline,
            objective=cfb.objective,
            earliest_start=earliest,
            robots=robots,
            pair_floors=cfb.pair_floors and not cfb.held_by,
        )
        if cfb.held_by and len(cfb.held_by) == len(tasks):
            auction.recreate = cfb.held_jointly
            self._open_reauction(out, auction, cfb, now)
        elif cfb.held_by:
            out.log("warning", "held_by_mismatch", auction=cfb.auction_id, tasks=len(tasks))
        self._remember(auction)
        for robot in cfb.robots:
            if robot != self.robot_id:
                self._peers.setdefault(robot, None)
        self._expect_sites(fresh)
        for task in fresh:
            self._tasks[task.id] = task
        early = [i for i in self._early_invites if i.auction_id == cfb.auction_id]
        self._early_invites = [i for i in self._early_invites if i.auction_id != cfb.auction_id]
        for invite in early:
            self._on_invite(out, invite, now)  # answered (refused, if bidding has closed)
        if now > cfb.deadline:
            out.log("warning", "call_for_bids_expired", auction=cfb.auction_id, deadline=cfb.deadline)
            return
        repricing = frozenset(cfb.repricing)
        if repricing and self.robot_id not in repricing:
            return  # my bids stand; I only answer invitations in this auction
        self._pricing[cfb.auction_id] = 0
        asked = [a for a in cfb.price_pairs if a.robots[0] == self.robot_id]
        if asked and repricing:  # my schedule did not change: I price the pairs asked, only
            for ask in asked:
                self._price_bounded(out, auction, ask.task_id, ask.robots[1])
            self._maybe_done(out, cfb.auction_id)
            return
        floors = self._floors_in(cfb, auction)
        deepen = floors > 0 and self.robot_id in cfb.deepen
        # an inviter asked for its pairs kept its schedule: it does not count as one that changed
        changed = repricing - {a.robots[0] for a in cfb.price_pairs}
        if not auction.held and not deepen:  # a re-auction leaves the standing bids alone
            # every bid I made before this call is superseded (the auctioneer dropped them)
            self._supersede_offers(cfb.auction_id)
        placed = {p.task_id for p in cfb.placed}
        # a recreate step that names its bids (``CallForBids.wanted``): task -> my teams asked
        wanted: dict[str, set[tuple[str, ...]]] = {}
        for want in cfb.wanted:
            if self.robot_id in want.team:
                wanted.setdefault(want.task_id, set()).add(want.team)
        singles: list[Task] = []
        mine = self.schedule
        held = {leg.task_id for leg in mine.legs}  # what mine.leg(task id) finds, asked once
        for task in tasks:
            if task.id in placed:
                continue  # a recreate step: placed, not priced
            if cfb.wanted and task.id not in wanted:
                continue  # not asked of any team of mine
            schedule = self._schedule_for(auction, task.id)
            if schedule is None:
                out.log("info", "leg_not_releasable", auction=cfb.auction_id, task=task.id)
                continue
            if task.id in held if schedule is mine else schedule.leg(task.id) is not None:
                out.log("info", "already_committed", auction=cfb.auction_id, task=task.id)
                continue
            if cfb.wanted:
                self._bid_wanted(out, auction, task, wanted[task.id])
                continue
            alone, pair = self._traits(task)
            if alone:
                if floors:
                    singles.append(task)
                else:
                    self._bid_single(out, auction, task)
            if cfb.team_bids and pair:
                self._invite(out, auction, task, changed)
        if floors:
            self._bid_with_floors(out, auction, singles, floors, deepen)
        self._maybe_done(out, cfb.auction_id)

    @staticmethod
    def _listed_since(base: Auction, cfb: CallForBids, fresh: list[Task]) -> dict[str, Task]:
        """The tasks of ``cfb`` by id, in its order: those of ``base`` (call ``cfb.since``)
        without ``cfb.dropped`` and the ones listed again, then ``fresh`` (``cfb.tasks``)."""
        listed = dict(base.tasks)
        for task_id in cfb.dropped:
            listed.pop(task_id, None)
        for task in fresh:
            listed.pop(task.id, None)
            listed[task.id] = task
        return listed

    def _floors_in(self, cfb: CallForBids, auction: Auction) -> int:
        """``CallForBids.floors`` where I may bid with floors (0: price every task): an ordinary
        call whose tasks are all single-robot ones (:mod:`agents.floors`)."""
        if cfb.floors <= 0 or auction.held or any(self._traits(t)[1] for t in auction.tasks.values()):
            return 0
        return cfb.floors

    def _traits(self, task: Task) -> tuple[bool, bool]:
        """Whether one robot can do ``task`` (:func:`~agents.schedule.can_do_alone`) and whether
        a team can bid for it (:func:`~agents.pricing.is_pair_task`): of the task alone, asked of
        every listed task in every call, so found once per task."""
        known = self._task_traits.get(task.id)
        if known is None or known[0] is not task:
            known = self._task_traits[task.id] = (task, can_do_alone(task), is_pair_task(task))
        return known[1], known[2]

    def _bid_with_floors(
        self, out: Outbox, auction: Auction, tasks: list[Task], k: int, deepen: bool
    ) -> None:
        """Bid for the ``tasks`` my bounds rank cheapest, and state a floor for the rest."""
        quotes: dict[str, Quote] = {}

        def price(task_id: str) -> float | None:
            quote = self._quote_single(out, auction, auction.tasks[task_id])
            if quote is None:
                return None
            quotes[task_id] = quote
            return quote.price

        priced = self.floor_bidding.price(
            tasks,
            price,
            k=k,
            deepen=deepen,
            schedule=self.schedule,
            finished=self.progress.finished,
            earliest=auction.earliest_start,
            objective=auction.objective,
        )
        for task in tasks:  # the call's order, whatever order they were priced in
            quote = quotes.get(task.id)
            if quote is not None:
                self._send_bid(out, auction, quote, availability=None)
        if priced.floor is not None:
            out.floors[auction.auction_id] = priced.floor

    def _open_reauction(self, out: Outbox, auction: Auction, cfb: CallForBids, now: float) -> None:
        """A re-auction of held team tasks: keep a copy of my schedule without each task my team
        holds (to price on), and quote my value now and without each of them (``TradeQuote``)."""
        when = _trade_time(now)
        release: list[TradePrice] = []
        for task, team in zip(cfb.tasks, cfb.held_by, strict=True):
            auction.held[task.id] = team
            if self.robot_id not in team or cfb.held_jointly:
                continue
            leg = self.schedule.leg(task.id)
            if leg is None or not team_releasable(self.schedule, task.id, when):
                auction.trials[task.id] = None
                continue
            trial = schedule_without(self.schedule, task.id, when)
            auction.trials[task.id] = trial
            release.append(
                TradePrice(
                    task_id=task.id,
                    value=max(0.0, schedule_value(trial, cfb.objective)),
                    start_time=leg.start_time,
                    finish_time=leg.finish_time,
                )
            )
        if cfb.held_jointly:
            release = self._open_joint_reauction(auction, cfb, now)
        if now > cfb.deadline or (cfb.repricing and self.robot_id not in cfb.repricing):
            return  # my quote from an earlier re-auction stands
        if not cfb.quoted:
            return  # a recreation's later step: the market has my values from its first
        quote = TradeQuote(
            **self._envelope(),
            trade_id=cfb.auction_id,
            value=max(0.0, schedule_value(self.schedule, cfb.objective)),
            release=tuple(release),
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=quote))

    def _open_joint_reauction(self, auction: Auction, cfb: CallForBids, now: float) -> list[TradePrice]:
        """A joint re-auction: one copy of my schedule without every listed task my team holds
        (removed in the call's order, as the releases will come), then with the call's placed
        tasks committed in order as their awards would commit them; on it I price every task of
        the call not placed, and my release quote gives its value once per task I hold.  If my
        leg of one of them may not move (or a placed task does not fit), I price nothing and
        quote no release: the market then moves none of them."""
        when = _trade_time(now)
        mine = [task.id for task, team in zip(cfb.tasks, cfb.held_by, strict=True) if self.robot_id in team]
        placed = {p.task_id for p in cfb.placed}
        legs = [self.schedule.leg(task_id) for task_id in mine]
        movable = all(
            leg is not None
            and (team_releasable(self.schedule, t, when) or releasable(self.schedule, t, when))
            for t, leg in zip(mine, legs, strict=True)
        )
        trial: Schedule | None = self.schedule
        if mine and movable:
            trial = trial_copy(self.schedule)
            for task_id in mine:
                trial.remove(task_id, when)
        elif mine:
            trial = None
        for place in cfb.placed:
            task = auction.tasks.get(place.task_id)
            if trial is None or task is None or self.robot_id not in place.plan.robots:
                continue
            if trial is self.schedule:
                trial = trial_copy(self.schedule)
            commit = self._commit_single if len(place.plan.robots) == 1 else self._commit_pair
            if commit(trial, place.plan, task, place.bid_auction, now):
                trial = None  # the placed task does not fit: this recreation is not mine to price
        auction.trials = {t: None if t in placed else trial for t in auction.tasks}
        if trial is None or not mine:
            return []
        value = max(0.0, schedule_value(trial, cfb.objective))
        return [
            TradePrice(task_id=t, value=value, start_time=leg.start_time, finish_time=leg.finish_time)
            for t, leg in zip(mine, legs, strict=True)
            if leg is not None
        ]

    def _supersede_offers(self, auction_id: str) -> None:
        """Drop my offers of earlier auctions and trade rounds: the auctioneer dropped those bids
        and quotes.  A re-auction's offers stay: its bids stand until my schedule changes (then
        the auctioneer drops them, and an award, cancel or release here drops the task's)."""
        self._offers = {
            k: v
            for k, v in self._offers.items()
            if k[0] == auction_id or ((a := self._auctions.get(k[0])) is not None and bool(a.held))
        }
        self._bounded = {k: v for k, v in self._bounded.items() if v.auction_id == auction_id}

    def _schedule_for(self, auction: Auction, task_id: str) -> Schedule | None:
        """The schedule I price ``task_id`` on: mine, or in a re-auction of a task my team holds,
        mine without it (``None`` when my leg of it may not move)."""
        if task_id in auction.trials:
            return auction.trials[task_id]
        return self.schedule

    def _value_after(self, auction: Auction, quote: Quote, schedule: Schedule) -> tuple[float, ...]:
        """In a re-auction, my objective value (s) after a single-robot ``quote``; else ()."""
        if not auction.held or quote.insertion is None:
            return ()
        return (max(0.0, value_with(schedule, quote.insertion, auction.objective)),)

    def _maybe_done(self, out: Outbox, auction_id: str) -> None:
        """My bidding in ``auction_id`` is over once every partner I invited answered: the frame
        of this event says so."""
        if auction_id not in self._pricing or any(k[0] == auction_id for k in self._invited):
            return
        out.done[auction_id] = self._pricing.pop(auction_id)

    def _send_bids(self, out: Outbox) -> None:
        """One ``Bids`` frame per auction the event priced in or finished my bidding in."""
        for auction_id in dict.fromkeys([*out.bids, *out.pair_floors, *out.done]):
            total = out.done.get(auction_id)
            frame = Bids(
                **self._envelope(),
                auction_id=auction_id,
                bids=tuple(out.bids.get(auction_id, ())),
                more=total is None,
                total=total or 0,
                floor=out.floors.get(auction_id) if total is not None else None,
                pair_floors=tuple(out.pair_floors.get(auction_id, ())),
            )
            out.actions.append(Send(to=AUCTIONEER_ID, message=frame))

    def _expect_sites(self, tasks: list[Task]) -> None:
        """Tell my geometry the places of the visits I hear of for the first time (and where my
        schedule starts): pricing asks their distances again and again, and they are cheaper to
        compute together."""
        fresh = [t.location for t in tasks if isinstance(t, VisitTask) and t.id not in self._tasks]
        if fresh:
            self.geometry.expect([self.schedule.origin_position, *fresh])

    def _known(self, task: Task) -> Task:
        """The copy of ``task`` already on record if it is the same task, else ``task``."""
        known = self._tasks.get(task.id)
        return known if known is not None and (known is task or known == task) else task

    def _bid_single(self, out: Outbox, auction: Auction, task: Task) -> None:
        schedule = self._schedule_for(auction, task.id)
        assert schedule is not None  # the caller skips a task whose leg may not move
        quote = self._quote_single(out, auction, task)
        if quote is not None:
            self._send_bid(
                out, auction, quote, availability=None, values=self._value_after(auction, quote, schedule)
            )

    def _quote_single(self, out: Outbox, auction: Auction, task: Task) -> Quote | None:
        """My single-robot quote for ``task`` in ``auction`` (``None``, logged, if I cannot)."""
        schedule = self._schedule_for(auction, task.id)
        assert schedule is not None  # the caller skips a task whose leg may not move
        try:
            quote = quote_single(
                schedule,
                task,
                self.robot_id,
                auction.objective,
                now=auction.earliest_start,  # legs leaving before the award are under way by then
                earliest_start=auction.earliest_start,
            )
        except NoBid as exc:
            out.log("info", "no_bid", auction=auction.auction_id, task=task.id, reason=str(exc))
            return None
        return quote

    def _send_bid(
        self,
        out: Outbox,
        auction: Auction,
        quote: Quote,
        availability: Availability | None,
        partner_speed: float | None = None,
        values: tuple[float, ...] = (),
        frame: str | None = None,
    ) -> None:
        """Send ``quote`` as my bid in ``auction`` (in the ``Bids`` frame of auction ``frame``:
        a pair floor's bid answers the call that asked for it, priced as in ``auction``)."""
        key = (auction.auction_id, quote.task_id, offer_key(*quote.plan.robots))
        self._offers[key] = Offer(auction.earliest_start, auction.objective, availability, partner_speed)
        frame = frame or auction.auction_id
        if frame in self._pricing:
            self._pricing[frame] += 1
        bid = Bid(task_id=quote.task_id, price=quote.price, plan=quote.plan, values=values)
        out.bids.setdefault(frame, []).append(bid)
        out.log(
            "debug",
            "bid",
            auction=frame,
            task=quote.task_id,
            team=list(quote.plan.robots),
            price=quote.price,
        )

    def _my_availability(self, auction: Auction, schedule: Schedule | None = None) -> Availability:
        position, ready = (schedule or self.schedule).availability(auction.earliest_start)
        return Availability(robot=self.robot_id, position=position, speed=self.speed, ready_at=ready)

    def _bid_wanted(self, out: Outbox, auction: Auction, task: Task, teams: set[tuple[str, ...]]) -> None:
        """The bids a recreate step asks of my ``teams`` for ``task`` (``CallForBids.wanted``):
        alone, and with each partner of a pair whose smaller id I am (the other answers)."""
        if (self.robot_id,) in teams and can_do_alone(task):
            self._bid_single(out, auction, task)
        partners = sorted(r for team in teams if len(team) == 2 for r in team if r > self.robot_id)
        if not partners or not is_pair_task(task):
            return
        for partner in partners:
            self._invited.add((auction.auction_id, task.id, partner))
            out.invite(auction.auction_id, partner, task.id, alone=False)
            out.log("debug", "invite", auction=auction.auction_id, task=task.id, partner=partner)

    def _invite(self, out: Outbox, auction: Auction, task: Task, repricing: frozenset[str]) -> None:
        # A pair is priced once: by its smaller id, unless only the larger one is repricing.
        candidates = {
            r: a
            for r, a in self._peers.items()
            if (r > self.robot_id or (repricing and r not in repricing))
            and (not auction.robots or r in auction.robots)
        }
        if not candidates or self.max_partners == 0:
            return
        me = self._my_availability(auction, self._schedule_for(auction, task.id))
        limit = max(self.max_partners, max(task.team_sizes()) - 1)  # enough for the largest team
        # A task for teams of three or more is invited to alone: its coalition bids follow its
        # partners' answers in the order they come, which must be the order I invited them in.
        alone = bool(coalition_sizes(task))
        for partner in rank_partners(task, me, candidates, limit):
            self._invited.add((auction.auction_id, task.id, partner))
            out.invite(auction.auction_id, partner, task.id, alone=alone)
            out.log("debug", "invite", auction=auction.auction_id, task=task.id, partner=partner)

    def _send_invites(self, out: Outbox) -> None:
        """One ``TeamInvite`` frame per partner and auction the event invited to (a coalition
        task in one of its own), in the order of their first task."""
        for auction_id, partner, tasks in out.invites:
            invite = TeamInvite(
                **self._envelope(),
                auction_id=auction_id,
                tasks=tuple(tasks),
                partner=partner,
                speed=self.speed,
            )
            out.actions.append(Send(to=partner, message=invite))

    def _on_invite(self, out: Outbox, invite: TeamInvite, now: float) -> None:
        if invite.partner != self.robot_id:
            out.log("warning", "invite_not_for_me", partner=invite.partner, sender=invite.sender)
            return
        self._peers.setdefault(invite.sender, None)
        auction = self._auctions.get(invite.auction_id)
        if auction is None and len(self._early_invites) < KEEP_AUCTIONS:
            # Live transports do not order messages from different senders: the invitation can
            # overtake the call for bids it refers to.  Answer it when the call arrives.
            self._early_invites.append(invite)
            return
        answers = tuple(self._answer(out, invite, task_id, auction, now) for task_id in invite.tasks)
        reply = TeamReply(
            **self._envelope(),
            auction_id=invite.auction_id,
            inviter=invite.sender,
            speed=self.speed,
            answers=answers,
        )
        out.actions.append(Send(to=invite.sender, message=reply))
        out.actions.append(Send(to=AUCTIONEER_ID, message=reply))

    def _answer(
        self, out: Outbox, invite: TeamInvite, task_id: str, auction: Auction | None, now: float
    ) -> TeamAnswer:
        """My answer to ``invite`` for ``task_id`` (consent records my offer for the team)."""
        task = auction.tasks.get(task_id) if auction is not None else None
        schedule = self._schedule_for(auction, task.id) if auction is not None and task is not None else None
        refusal = ""
        if auction is None or task is None:
            refusal = "unknown auction or task"
        elif now > auction.deadline:
            refusal = "the auction's bidding has closed"
        elif not is_pair_task(task):
            refusal = f"a {task.kind} task is done by one robot"
        elif schedule is None:
            refusal = "my leg of this task may not move any more"
        elif schedule.leg(task.id) is not None:
            refusal = "already committed to this task"
        else:
            refusal = pricing_for(task.kind).invite_refusal(self.geometry, task, schedule.end_position)
        offered: tuple[TeamSlot, ...] = ()
        value: float | None = None
        if auction is not None:
            me = self._my_availability(auction, schedule)
            if not refusal and task is not None and self.pair_slots > 1:
                offered = self._partner_slots(auction, task)
            if auction.held and schedule is not None:
                value = max(0.0, schedule_value(schedule, auction.objective))
        else:
            position, ready = self.schedule.availability(now)
            me = Availability(robot=self.robot_id, position=position, speed=self.speed, ready_at=ready)
        answer = TeamAnswer(
            task_id=task_id,
            consent=not refusal,
            position=me.position,
            ready_at=me.ready_at,
            slots=offered,
            value=value,
        )
        if refusal:
            out.log("info", "invite_refused", task=task_id, inviter=invite.sender, reason=refusal)
            return answer
        assert auction is not None
        team_key = (invite.auction_id, task_id, offer_key(self.robot_id, invite.sender))
        self._offers[team_key] = Offer(auction.earliest_start, auction.objective, me, invite.speed)
        return answer

    def _on_reply(self, out: Outbox, reply: TeamReply, now: float) -> None:
        for answer in reply.answers:  # in the invitation's order, as if each came on its own
            self._on_answer(out, reply, answer, now)

    def _on_answer(self, out: Outbox, reply: TeamReply, answer: TeamAnswer, now: float) -> None:
        key = (reply.auction_id, answer.task_id, reply.sender)
        if reply.inviter != self.robot_id or key not in self._invited:
            out.log("warning", "unexpected_team_reply", task=answer.task_id, sender=reply.sender)
            return
        self._invited.discard(key)
        partner = Availability(
            robot=reply.sender, position=answer.position, speed=reply.speed, ready_at=answer.ready_at
        )
        self._peers[reply.sender] = partner
        if not answer.consent:
            out.log("info", "partner_declined", task=answer.task_id, partner=reply.sender)
            return
        auction = self._auctions.get(reply.auction_id)
        task = auction.tasks.get(answer.task_id) if auction is not None else None
        if auction is None or task is None:
            out.log("warning", "reply_for_forgotten_auction", auction=reply.auction_id)
            return
        if now > auction.deadline:
            out.log("info", "team_reply_too_late", task=answer.task_id, partner=reply.sender)
            return
        schedule = self._schedule_for(auction, task.id)
        if schedule is None or schedule.leg(task.id) is not None:
            return
        me = self._my_availability(auction, schedule)
        if 2 in task.team_sizes() and auction.pair_floors and not auction.held and not coalition_sizes(task):
            bound = self._pair_floor(auction, task, partner, answer.slots)
            if bound is not None:  # stated instead of priced: the market asks for it if it matters
                floor, start = bound
                self._bounded[(task.id, partner.robot)] = BoundedPair(
                    auction.auction_id, partner, answer.slots
                )
                pair_floor = PairFloor(task_id=task.id, partner=partner.robot, floor=floor, start_time=start)
                out.pair_floors.setdefault(auction.auction_id, []).append(pair_floor)
                out.log(
                    "debug", "pair_floor", auction=auction.auction_id, task=task.id, partner=partner.robot
                )
                return
        if 2 in task.team_sizes():
            try:
                quote, values = self._best_pair_quote(auction, task, partner, answer.slots, answer.value)
            except NoBid as exc:
                out.log("info", "no_pair_bid", task=task.id, partner=reply.sender, reason=str(exc))
            else:
                self._send_bid(
                    out, auction, quote, availability=me, partner_speed=partner.speed, values=values
                )
        if coalition_sizes(task) and not auction.held:  # a re-auction moves a task to a pair at most
            self._bid_coalitions(out, auction, task, me, partner)

    def _partner_slots(self, auction: Auction, task: Task) -> tuple[TeamSlot, ...]:
        """The earlier places I offer a partner for ``task`` (the end of my work is the reply's
        availability itself)."""
        at = auction.earliest_start
        schedule = self._schedule_for(auction, task.id) or self.schedule
        found = slots(schedule, task, not_before=at, now=at, limit=self.pair_slots, known_end=True)
        return tuple(
            TeamSlot(
                position=slot.position,
                ready_at=slot.ready_at,
                tail=slot.tail,
                tail_legs=slot.tail_legs,
                tail_offset=slot.tail_offset,
            )
            for slot in found
            if slot.tail_legs
        )

    def _best_pair_quote(
        self,
        auction: Auction,
        task: Task,
        partner: Availability,
        offered: tuple[TeamSlot, ...],
        partner_value: float | None = None,
    ) -> tuple[Quote, tuple[float, ...]]:
        """The cheapest pair bid over my slots and the partner's (the ends of both robots' work
        first), with (in a re-auction) both robots' objective values after it in the plan's
        order; raises :class:`NoBid` with the reason of the plain pair when nothing prices."""
        schedule, mine, theirs = self._pair_slot_lists(auction, task, partner, offered)
        best: tuple[tuple[float, float, int], Quote, Slot, Slot] | None = None
        first_error: NoBid | None = None
        hook = pricing_for(task.kind)
        for order, (my_slot, their_slot, me, other) in enumerate(self._slot_pairs(mine, theirs, partner)):
            if best is not None and self._pair_loses(
                schedule, task, hook, me, other, (my_slot, their_slot), best[0][0], auction.objective
            ):
                continue  # its price cannot beat the best so far: the answer is the same unpriced
            try:
                quote = self.pair_quotes.quote(task, me, other, auction.objective)
                mine_priced = with_tail(schedule, my_slot, quote.leg_of(self.robot_id).end_position)
            except (NoBid, GeometryError) as exc:
                if first_error is None:
                    first_error = exc if isinstance(exc, NoBid) else NoBid(str(exc))
                continue
            price = team_price(quote.finish_time, [mine_priced, their_slot], auction.objective)
            key = (price, quote.finish_time, order)
            if best is None or key < best[0]:
                best = (key, dataclasses.replace(quote, price=max(0.0, price)), mine_priced, their_slot)
        if best is None:
            raise first_error or NoBid(f"task {task.id!r}: no pair plan")
        _, quote, my_slot, their_slot = best
        if not auction.held:
            return quote, ()
        after = {
            self.robot_id: _member_value(
                schedule_value(schedule, auction.objective), my_slot, quote, self.robot_id, auction.objective
            ),
            partner.robot: _member_value(partner_value, their_slot, quote, partner.robot, auction.objective),
        }
        if any(v is None for v in after.values()):
            return quote, ()
        return quote, tuple(max(0.0, after[r] or 0.0) for r in quote.plan.robots)

    def _pair_slot_lists(
        self, auction: Auction, task: Task, partner: Availability, offered: tuple[TeamSlot, ...]
    ) -> tuple[Schedule, list[Slot], list[Slot]]:
        """The schedule a pair quote for ``task`` prices on, my slots (the end of my work first)
        and the partner's (the end of its work, then ``offered``)."""
        at = auction.earliest_start
        schedule = self._schedule_for(auction, task.id) or self.schedule
        mine = slots(schedule, task, not_before=at, now=at, limit=self.pair_slots, known_end=False)
        mine.sort(key=lambda slot: -slot.index)  # the end of my work first
        theirs = [Slot(index=-1, position=partner.position, ready_at=partner.ready_at)]
        theirs += [
            Slot(
                index=j,
                position=s.position,
                ready_at=s.ready_at,
                tail=s.tail,
                tail_legs=s.tail_legs,
                tail_offset=s.tail_offset,
            )
            for j, s in enumerate(offered)
        ]
        return schedule, mine, theirs

    def _slot_pairs(
        self, mine: list[Slot], theirs: list[Slot], partner: Availability
    ) -> Iterator[tuple[Slot, Slot, Availability, Availability]]:
        """Every (my slot, partner's slot) in pricing order, with both robots' availabilities
        there: what a pair quote and a pair floor are computed over alike."""
        for my_slot in mine:
            for their_slot in theirs:
                me = Availability(
                    robot=self.robot_id,
                    position=my_slot.position,
                    speed=self.speed,
                    ready_at=my_slot.ready_at,
                )
                other = Availability(
                    robot=partner.robot,
                    position=their_slot.position,
                    speed=partner.speed,
                    ready_at=their_slot.ready_at,
                )
                yield my_slot, their_slot, me, other

    def _pair_floor(
        self, auction: Auction, task: Task, partner: Availability, offered: tuple[TeamSlot, ...]
    ) -> tuple[float, float] | None:
        """(floor, start) of a :class:`PairFloor` for my pair with ``partner`` (s): no price of
        :meth:`_best_pair_quote` is below ``floor``, and its plan starts at ``start`` (every pair
        of slots starts there); ``None`` when I have no such bound (then I price the pair)."""
        schedule, mine, theirs = self._pair_slot_lists(auction, task, partner, offered)
        starts = {min(a.ready_at, b.ready_at) for a in mine for b in theirs}
        if len(starts) != 1:
            return None  # the plan's start (which a stale check reads) depends on the slots
        hook = pricing_for(task.kind)
        floors: list[float] = []
        for my_slot, their_slot, me, other in self._slot_pairs(mine, theirs, partner):
            floor = self._pair_price_floor(
                schedule, task, hook, me, other, (my_slot, their_slot), auction.objective
            )
            if floor is None:
                return None
            floors.append(floor)
        least = min(floors)
        least -= 2e-9 + 1e-9 * abs(least)  # a computed price sits a few rounding steps off its bound
        return max(0.0, least), starts.pop()

    def _price_bounded(self, out: Outbox, call: Auction, task_id: str, partner_id: str) -> None:
        """Price the pair with ``partner_id`` for ``task_id`` I stated a floor for, as in the call
        I stated it in, and bid it in ``call`` (``CallForBids.price_pairs``)."""
        bounded = self._bounded.pop((task_id, partner_id), None)
        auction = self._auctions.get(bounded.auction_id) if bounded is not None else None
        task = auction.tasks.get(task_id) if auction is not None else None
        schedule = self._schedule_for(auction, task_id) if auction is not None else None
        if bounded is None or auction is None or task is None or schedule is None:
            out.log(
                "warning", "pair_floor_unknown", auction=call.auction_id, task=task_id, partner=partner_id
            )
            return
        try:
            quote, _ = self._best_pair_quote(auction, task, bounded.partner, bounded.slots)
        except NoBid as exc:
            out.log("info", "no_pair_bid", task=task_id, partner=partner_id, reason=str(exc))
            return
        me = self._my_availability(auction, schedule)
        self._send_bid(
            out, auction, quote, availability=me, partner_speed=bounded.partner.speed, frame=call.auction_id
        )

    def _pair_price_floor(
        self,
        schedule: Schedule,
        task: Task,
        hook: KindPricing,
        me: Availability,
        other: Availability,
        pair: tuple[Slot, Slot],
        objective: Objective,
    ) -> float | None:
        """A lower bound (s) of the price of the pair quote of ``me`` and ``other`` in ``pair``
        (my slot, theirs), up to rounding: its price at the finish's lower bound, less rounding
        room, with my tail at its least (a price grows with the finish); ``None``: no bound."""
        try:
            floor = hook.pair_finish_floor(self.geometry, task, me, other)
            mine = least_tail(schedule, pair[0], hook.team_end(task))
        except GeometryError:
            return None
        if floor == -math.inf:
            return None
        floor -= 2e-9 + 1e-9 * abs(floor)  # a computed finish sits a few rounding steps off its bound
        return team_price(floor, [mine, pair[1]], objective)

    def _pair_loses(
        self,
        schedule: Schedule,
        task: Task,
        hook: KindPricing,
        me: Availability,
        other: Availability,
        pair: tuple[Slot, Slot],
        best: float,
        objective: Objective,
    ) -> bool:
        """Whether the pair quote of ``me`` and ``other`` in ``pair`` (my slot, theirs) is priced
        above ``best`` (s) whatever it is: its price at the finish's lower bound, less rounding
        room, with my tail at its least, already is by more than rounding room (a price grows
        with the finish)."""
        floor = self._pair_price_floor(schedule, task, hook, me, other, pair, objective)
        return floor is not None and floor > best + 2e-9 + 1e-9 * abs(best)

    def _bid_coalitions(
        self, out: Outbox, auction: Auction, task: Task, me: Availability, partner: Availability
    ) -> None:
        """Bid the best team of each size of three or more from the partners consenting so far."""
        partners = self._consented.setdefault((auction.auction_id, task.id), {})
        partners[partner.robot] = partner
        for size in coalition_sizes(task):
            if len(partners) < size - 1:
                continue
            try:
                quote = best_team(self.geometry, task, me, partners, size)
            except NoBid as exc:
                out.log("info", "no_team_bid", task=task.id, size=size, reason=str(exc))
                continue
            if (auction.auction_id, task.id, offer_key(*quote.plan.robots)) in self._offers:
                continue  # this team's bid is already in
            self._send_bid(out, auction, quote, availability=me)

    # ------------------------------------------------------------------ awards

    def _on_award(self, out: Outbox, award: Award, now: float) -> None:
        team = award.plan.robots
        if self.robot_id not in team:
            out.log("warning", "award_not_for_me", task=award.task_id, team=list(team))
            return
        existing = self.schedule.leg(award.task_id)
        if existing is not None:
            if existing.job.team == team:
                self._ack(out, award, accepted=True)  # a repeated award: same answer
            else:
                self._ack(out, award, accepted=False, reason="already doing this task in another team")
            return
        auction = self._auctions.get(award.auction_id)
        task = auction.tasks.get(award.task_id) if auction is not None else None
        if task is None:
            task = self._tasks.get(award.task_id)
        if task is None:
            self._ack(out, award, accepted=False, reason=f"unknown task {award.task_id!r}")
            return
        if now > award.ack_deadline + TIME_TOLERANCE:
            self._ack(out, award, accepted=False, reason="award arrived after its ack deadline")
            return
        if len(team) == 1:
            reason = self._commit_single(self.schedule, award.plan, task, _bid_auction(award), now)
        else:
            reason = self._commit_pair(self.schedule, award.plan, task, _bid_auction(award), now)
        self._ack(out, award, accepted=not reason, reason=reason)
        self._forget_offers(award.task_id)
        if not reason:
            self.progress.awarded_in[award.task_id] = award.auction_id
            out.log("info", "committed", task=award.task_id, team=list(team))

    def _commit_single(
        self, schedule: Schedule, plan: PlanSummary, task: Task, bid_auction: str, now: float
    ) -> str:
        """Insert an awarded single task (``plan``, won by a bid in ``bid_auction``) into
        ``schedule``; returns a refusal reason, or "" when committed."""
        offer = self._offers.get((bid_auction, task.id, offer_key(*plan.robots)))
        if offer is None:
            return "no bid on record for this award"
        job = single_job(task, self.robot_id, max(now, offer.earliest_start))
        # A standing bid may win after its auction's award time: the work shifts by the delay.
        slip = max(0.0, now - offer.earliest_start)
        if job is None:
            return f"task {task.id!r} needs two robots"
        try:
            when = _trade_time(now) if offer.traded else now
            insertion = schedule.best_insertion(job, offer.objective, when)
        except GeometryError as exc:
            return f"task is unreachable: {exc}"
        finish = insertion.finish_time
        if finish > plan.finish_time + slip + TIME_TOLERANCE:
            return (
                f"schedule changed since the bid: would finish at {finish:.3f} s, "
                f"promised {plan.finish_time:.3f} s"
            )
        schedule.commit(insertion)
        return ""

    def _commit_pair(
        self, schedule: Schedule, plan: PlanSummary, task: Task, bid_auction: str, now: float
    ) -> str:
        """Put an awarded team task (a pair or more; ``plan``, won by a bid in ``bid_auction``)
        into ``schedule``; returns a refusal reason, or "" when committed."""
        # The bidder keeps its offer under the whole team; a partner under (itself, inviter).
        keys = [offer_key(*plan.robots)] + [
            offer_key(self.robot_id, r) for r in plan.robots if r != self.robot_id
        ]
        offer = next((o for k in keys if (o := self._offers.get((bid_auction, task.id, k)))), None)
        if offer is None:
            others = [r for r in plan.robots if r != self.robot_id]
            return f"no consent or bid on record for a team with {others!r}"
        if not is_pair_task(task):
            return f"a {task.kind} task is done by one robot"
        if plan.meet_point is None or plan.meet_time is None:
            return "a pair plan must give meet_point and meet_time"
        hook = pricing_for(task.kind)
        if len(plan.robots) >= 3:  # a member knows the inviter's speed only: the plan says it
            try:
                team_speed = hook.awarded_team_speed(self.geometry, task, plan)
            except (ValueError, GeometryError) as exc:
                return f"the team plan is not one this task allows: {exc}"
        elif offer.partner_speed is None:
            others = [r for r in plan.robots if r != self.robot_id]
            return f"the top speed of partner {others[0]!r} is unknown"
        else:
            team_speed = hook.team_speed(task, (self.speed, offer.partner_speed))
        job = Job(
            task=task,
            role=pair_role(task, plan.robots, self.robot_id),
            team=plan.robots,
            not_before=max(now, offer.earliest_start),
            meet_point=(plan.meet_point[0], plan.meet_point[1]),
            meet_time=plan.meet_time,
            team_speed=team_speed,
        )
        try:
            insertion = best_team_insertion(
                schedule,
                job,
                now=now,
                objective=offer.objective,
                limit=self.pair_slots,
                finish_by=plan.finish_time,
            )
        except MissedMeeting as exc:
            return f"the plan no longer fits my schedule: {exc}"
        schedule.commit(insertion)
        return ""

    def _ack(self, out: Outbox, award: Award, *, accepted: bool, reason: str = "") -> None:
        ack = AwardAck(
            **self._envelope(),
            auction_id=award.auction_id,
            task_id=award.task_id,
            accepted=accepted,
            reason=reason[:MAX_REASON_CHARS],
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=ack))
        if not accepted:
            out.log("warning", "award_refused", task=award.task_id, reason=reason)

    def _forget_offers(self, task_id: str, keep: str = "", reauctions: bool = False) -> None:
        """Drop every offer and invitation for ``task_id`` (but the offers of auction ``keep``,
        and with ``reauctions`` those of every re-auction I remember)."""
        self._offers = {
            k: v
            for k, v in self._offers.items()
            if k[1] != task_id
            or k[0] == keep
            or (reauctions and (a := self._auctions.get(k[0])) is not None and bool(a.held))
        }
        self._invited = {k for k in self._invited if k[1] != task_id}
        self._consented = {k: v for k, v in self._consented.items() if k[1] != task_id}

    # ------------------------------------------------------------------ trading

    def _on_trade_call(self, out: Outbox, call: TradeCall, now: float) -> None:
        """Quote every tradable task: my value without each task I may give up, with each task I
        could take on (see :mod:`agents.trading`); with ``insert_cap`` only the tasks whose
        straight-line bound (:mod:`agents.insertion_bound`) is at most the cap, and those the
        ranking of swap candidates needs, the least bound of the others in ``TradeQuote.floor``
        (:mod:`auctioneer.trade_caps`)."""
        # the copies already on record, so what was computed for a task (schedule memos) is found
        tasks = [self._known(task) for task in call.tasks]
        for task in tasks:
            self._tasks[task.id] = task
        if now > call.deadline:
            out.log("warning", "trade_call_expired", trade=call.trade_id, deadline=call.deadline)
            return
        if call.repricing and self.robot_id not in call.repricing:
            return  # my quote from an earlier trade round stands
        now = _trade_time(now)
        memo = self._trade_memo
        if call.improve_routes and not memo.settled(self.schedule, call.objective, now):
            if improve_route(self.schedule, call.objective, now):
                out.log("info", "route_improved", trade=call.trade_id, end=self.schedule.end_time)
            else:
                memo.note_settled(self.schedule, call.objective, now)
        # every quote I made before is superseded
        self._supersede_offers(call.trade_id)
        page = self._price_book.page(self.schedule, now)
        objective = call.objective
        release: list[TradePrice] = []
        priced: dict[str, TradePrice] = {}
        # a cap: tasks whose schedule end with them is certainly above it are bounded, not priced
        cap = call.insert_cap if objective == "makespan" else None
        bound = None if cap is None else MakespanBound(self.schedule, now)
        above: list[tuple[float, str, Task]] = []  # (bound, task id, task) of the tasks left out
        screened: dict[str, float | None] = {}
        held = {leg.task_id for leg in self.schedule.legs}  # what schedule.leg(task id) finds
        jobs = {task.id: memo.job(task, self.robot_id, now) for task in tasks if task.id not in held}
        gives: list[str] = []  # the tasks I may give up, in the call's order
        if bound is not None and cap is not None:
            takes = [task for task in tasks if jobs.get(task.id) is not None]
            floors = [solo_not_before(task, now) for task in takes]
            # estimates, exact where they decide or may be the least: what a swap round's
            # ranking reads beyond that, :meth:`_price_swap_ranking` bounds exactly itself
            screened = dict(zip((t.id for t in takes), bound.screen_tasks(takes, floors, cap), strict=True))
        for task in tasks:
            if task.id not in jobs:
                leg = self.schedule.leg(task.id)
                assert leg is not None
                if releasable(self.schedule, task.id, now):
                    gives.append(task.id)
                    value = value_without(self.schedule, task.id, objective)
                    release.append(
                        TradePrice(
                            task_id=task.id,
                            value=max(0.0, value),
                            start_time=leg.start_time,
                            finish_time=leg.finish_time,
                        )
                    )
                continue
            if (least := screened.get(task.id)) is not None:
                above.append((least, task.id, task))
                continue
            job = jobs[task.id]
            if job is None:
                continue
            self._price_insert(call.trade_id, job, objective, now, priced, page)
        floor = min((least for least, _, _ in above), default=None)
        # the tasks another robot holds that I could take for one of mine, in the call's order
        swappable = [
            (task.id, job)
            for task, holder in zip(tasks, call.holders, strict=False)
            if holder != self.robot_id and (job := jobs.get(task.id)) is not None
        ]
        if call.swaps and above and bound is not None:
            candidates = {t for t, _ in swappable}
            floor = self._price_swap_ranking(call, now, priced, above, bound, candidates, page)
        insert = [priced[t.id] for t in tasks if t.id in priced]  # in the call's order
        swap: list[SwapPrice] = []
        if call.swaps:
            inserted = {p.task_id: p.value for p in insert}
            swap, swap_floor = self._swap_prices(call, now, gives, swappable, inserted, cap)
            floor = floor if swap_floor is None else _least(floor, swap_floor)
        quote = TradeQuote(
            **self._envelope(),
            trade_id=call.trade_id,
            value=max(0.0, schedule_value(self.schedule, objective)),
            release=tuple(release),
            insert=tuple(insert),
            swap=tuple(swap),
            floor=None if floor is None else max(0.0, floor),
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=quote))

    def _price_insert(
        self,
        trade_id: str,
        job: Job,
        objective: Objective,
        now: float,
        priced: dict[str, TradePrice],
        page: Page,
    ) -> TradePrice | None:
        """Price taking on ``job`` (made by the trade memo at ``now``) in trade ``trade_id`` into
        ``priced`` (``None``: unreachable); what the memo has for my schedule as it is, if any,
        else what ``page`` (my price book's for my schedule) has."""
        known, price = self._trade_memo.price(self.schedule, job, objective)
        if not known:
            found = page.price(self.schedule, job, objective, now)
            price = (
                None
                if found is None
                else TradePrice(
                    task_id=job.task_id, value=max(0.0, found[0]), start_time=found[1], finish_time=found[2]
                )
            )
            self._trade_memo.store(job, price)
        if price is None:
            return None
        self._offers[(trade_id, job.task_id, (self.robot_id,))] = Offer(now, objective, traded=True)
        priced[job.task_id] = price
        return price

    def _price_swap_ranking(
        self,
        call: TradeCall,
        now: float,
        priced: dict[str, TradePrice],
        above: list[tuple[float, str, Task]],
        bound: MakespanBound,
        takes: Collection[str],
        page: Page,
    ) -> float | None:
        """Price, least bound first, the tasks left out above the cap that the ranking of the
        tasks to swap for (:meth:`_swap_prices`, the ``swap_candidates`` least insert values)
        needs: until that many of the values found lie below the next bound, since no task left
        out can then rank among them.  ``above``: (bound or a larger estimate, task id, task)
        of each task left out by ``bound``'s screen (:class:`~agents.left_out.LeftOut`); ``takes``:
        the tasks another robot holds that one robot can do and I do not hold, the candidates;
        ``page``: my price book's for my schedule.
        Returns the least bound (s) of the tasks still left out, to the bit."""
        mine = self.robot_id
        now_floor = {t.id: solo_not_before(t, now) for _, _, t in above}
        left = LeftOut(above, lambda task: bound.of_task(task, now_floor[task.id]), call.insert_cap)
        limit = self.swap_candidates
        if limit is None or len(takes) <= limit:
            return left.least_all()  # every task is a swap candidate: no ranking
        found = sorted(p.value for t, p in priced.items() if t in takes)
        while (least := left.least(takes)) is not None and bisect.bisect_left(found, least[0]) < limit:
            task = left.pop(least[1])
            job = self._trade_memo.job(task, mine, now)
            assert job is not None  # it was bounded: one robot can do it
            price = self._price_insert(call.trade_id, job, call.objective, now, priced, page)
            if price is not None:
                bisect.insort(found, price.value)
        return left.least_all()

    def _swap_prices(
        self,
        call: TradeCall,
        now: float,
        mine: Sequence[str],
        candidates: Sequence[tuple[str, Job]],
        inserted: Mapping[str, float],
        cap: float | None,
    ) -> tuple[list[SwapPrice], float | None]:
        """My value after exchanging each task I may give up for each task another robot holds,
        and the least bound (s) of the exchanges left out because they are certainly above
        ``cap`` (``None``: none left out; :mod:`agents.insertion_bound`).

        ``mine``: the tasks I may give up (:func:`~agents.trading.releasable`); ``candidates``:
        (task id, my job of it) of each task another robot holds that I could take on, both in
        the call's order; ``inserted``: my value (s) with each, from my insert quotes.  With
        ``swap_candidates`` only that many tasks to take: the ones with the least value (ties by
        id), since a far task is rarely worth an exchange and every candidate costs an insertion
        per task I give.  One copy of my schedule without each task I may give up, shared by
        every task I could take for it (the same values as :func:`value_with_swap` per pair);
        listed per task taken, then per task given, in the call's order."""
        takes = list(candidates)
        limit = self.swap_candidates
        if limit is not None and len(takes) > limit:
            ranked = sorted(takes, key=lambda tj: (inserted.get(tj[0], math.inf), tj[0]))
            keep = {task_id for task_id, _ in ranked[:limit]}
            takes = [tj for tj in takes if tj[0] in keep]
        found: dict[tuple[str, str], SwapPrice] = {}
        floor: float | None = None
        withouts = [schedule_without(self.schedule, give, now) for give in mine]
        screens: list[list[float | None]] = (
            [[None] * len(takes) for _ in mine]
            if cap is None
            else screen_swaps([MakespanBound(w, now) for w in withouts], [j for _, j in takes], cap)
        )
        for give, without, screened in zip(mine, withouts, screens, strict=True):
            page = self._price_book.page(without, now)
            for (take, job), least in zip(takes, screened, strict=True):
                if least is not None:
                    floor = _least(floor, least)
                    continue
                price = page.price(without, job, call.objective, now)
                if price is None:
                    continue  # unreachable
                found[(take, give)] = SwapPrice(
                    give=give, take=take, value=max(0.0, price[0]), start_time=price[1], finish_time=price[2]
                )
        prices: list[SwapPrice] = []
        for take, _ in takes:
            quoted = [found[(take, give)] for give in mine if (take, give) in found]
            if quoted:
                self._offers[(call.trade_id, take, (self.robot_id,))] = Offer(
                    now, call.objective, traded=True
                )
            prices += quoted
        return prices, floor

    def _on_release(self, out: Outbox, release: Release, now: float) -> None:
        """Give up a traded task, unless it has started (then it stays mine)."""
        refusal = ""
        when = _trade_time(now)
        if self.schedule.leg(release.task_id) is None:
            refusal = "not in my schedule"
        elif not (
            releasable(self.schedule, release.task_id, when)
            or team_releasable(self.schedule, release.task_id, when)
        ):
            refusal = "already started"
        if not refusal:
            removal = self.schedule.remove(release.task_id, now)
            assert removal is not None and not removal.was_started
            # a re-auction's own bids stay: one of them (mine, or my new team's) may win the task
            # (a recreation's bids are those of its steps, every one a re-auction)
            recreating = (a := self._auctions.get(release.trade_id)) is not None and a.recreate
            self._forget_offers(release.task_id, keep=release.trade_id, reauctions=recreating)
            self.progress.awarded_in.pop(release.task_id, None)
            out.log("info", "task_traded_away", task=release.task_id, to=release.buyer)
            for leg, reason in removal.missed:  # never expected: removal only makes legs earlier
                self.progress.report(out, leg, "failed", now, reason=reason, with_route=False)
        ack = ReleaseAck(
            **self._envelope(),
            trade_id=release.trade_id,
            task_id=release.task_id,
            accepted=not refusal,
            reason=refusal,
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=ack))
        if refusal:
            out.log("info", "release_refused", task=release.task_id, reason=refusal)

    # ------------------------------------------------------------------ cancellation

    def _on_cancel(self, out: Outbox, cancel: CancelTask, now: float) -> None:
        self._forget_offers(cancel.task_id)
        removal = self.schedule.remove(cancel.task_id, now)
        if removal is None:
            out.log("debug", "cancel_not_in_schedule", task=cancel.task_id)
            return
        why = f"cancelled: {cancel.reason}" if cancel.reason else "cancelled"
        if removal.was_started:
            self.progress.report(out, removal.removed, "failed", now, reason=why)
        else:
            out.log("info", "task_dropped", task=cancel.task_id, reason=why)
        for leg, reason in removal.missed:
            self.progress.report(out, leg, "failed", now, reason=reason, with_route=False)

    # ------------------------------------------------------------------ a restarted auctioneer

    def _on_resync(self, out: Outbox, resync: Resync) -> None:
        """Tell a restarted auctioneer what this robot holds and finished, then send every task
        report again (it may have lost them in its restart; it drops the copies it has)."""
        held = self.progress.answer_resync(out, resync)
        self._report_state(out, force=True)
        out.log("info", "resynced", term=resync.term, held=held, reports=len(self.progress.reports))

    def _on_lost_myself(self, out: Outbox, now: float) -> None:
        """The swarm lost this robot (its driver saw the hub drop it): the auctioneer takes back
        every unfinished task of a lost robot, so none of them is this robot's any more.  Each
        is reported ``failed`` (a started one with its route cut at ``now``): to the auctioneer
        of a lost robot that only adds the route; to one that did not notice, it puts the task
        back on the market.  Either way no task is done twice."""
        dropped = []
        while self.schedule.legs:
            task_id = self.schedule.legs[0].task_id
            self._forget_offers(task_id)
            removal = self.schedule.remove(task_id, now)
            if removal is None:
                break
            reason = "dropped: this robot was lost to the swarm (stopped past its lease)"
            self.progress.report(
                out, removal.removed, "failed", now, reason=reason, with_route=removal.was_started
            )
            dropped.append(task_id)
            for leg, missed in removal.missed:
                self.progress.report(out, leg, "failed", now, reason=missed, with_route=False)
                dropped.append(leg.task_id)
        self._offers.clear()  # a lost robot's bids were dropped with it
        out.log("warning", "lost_to_swarm", dropped=dropped)

    # ------------------------------------------------------------------ peers and state

    def _on_peer_state(self, state: RobotState) -> None:
        if state.robot in (self.robot_id, AUCTIONEER_ID) or state.robot != state.sender:
            return  # only a robot speaks for itself
        if state.available:
            self._peers[state.robot] = Availability(
                robot=state.robot,
                position=state.position,
                speed=state.speed,
                ready_at=state.ready_at,
            )
        else:
            self._peers.pop(state.robot, None)

    def _report_state(self, out: Outbox, *, force: bool = False) -> None:
        state = (self.schedule.end_position, self.schedule.end_time)
        if not force and state == self._reported_state:
            return
        self._reported_state = state
        msg = RobotState(
            **self._envelope(),
            robot=self.robot_id,
            position=state[0],
            speed=self.speed,
            ready_at=state[1],
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=msg))
        if self.share_state:
            out.actions.append(Send(to=BROADCAST, message=msg))

    def _remember(self, auction: Auction) -> None:
        self._auctions[auction.auction_id] = auction
        self._auctions.move_to_end(auction.auction_id)
        while len(self._auctions) > KEEP_AUCTIONS:
            old, _ = self._auctions.popitem(last=False)
            self._pricing.pop(old, None)
            # offers are kept: a standing bid may win long after its auction (they are dropped
            # when superseded, awarded or cancelled)
            self._invited = {k for k in self._invited if k[0] != old}
            self._consented = {k: v for k, v in self._consented.items() if k[0] != old}

    @property
    def msg_prefix(self) -> str:
        """What goes before the sequence number in our message ids (a live driver sets an
        incarnation here, see :mod:`protocol.authority`)."""
        return self._envelopes.prefix

    @msg_prefix.setter
    def msg_prefix(self, value: str) -> None:
        self._envelopes.prefix = value

    def _envelope(self) -> dict[str, Any]:
        return self._envelopes()


def _least(floor: float | None, bound: float) -> float:
    """The floor (s) once a quote bounded by ``bound`` is left out too."""
    return bound if floor is None else min(floor, bound)


def _trade_time(now: float) -> float:
    """The instant trades see: a hair before ``now``, so a leg due to leave exactly at ``now``
    whose start timer has not fired yet (it would be in ``schedule.started``) may still move.
    Bids use ``now`` itself (:meth:`agents.schedule.Schedule.anchor`): an award arriving at the
    instant a leg leaves must not overtake it; a trade is settled before any timer of its
    instant, as messages are handled before timers at equal times."""
    return now - 2 * TIME_TOLERANCE


def _member_value(
    before: float | None, slot: Slot, quote: Quote, robot: str, objective: Objective
) -> float | None:
    """A team member's objective value (s) after its team leg of ``quote`` goes in ``slot``:
    ``makespan`` its schedule end; ``total-time`` its value ``before`` (``None``: unknown) plus
    its share of the leg's finish (:func:`agents.trading.share`) and the delays of its tail
    (:mod:`agents.pair_insertion`)."""
    finish = quote.leg_of(robot).finish_time
    if objective == "makespan":
        return slot.schedule_end(finish)
    if before is None:
        return None
    return before + finish / len(quote.plan.robots) + slot.added_finish_time(finish)


def _bid_auction(award: Award) -> str:
    """The auction whose bid an award took (a standing bid's auction may be an earlier one)."""
    return award.bid_auction or award.auction_id
