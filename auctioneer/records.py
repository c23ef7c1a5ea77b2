"""The auctioneer's records: what it keeps per robot, task, award, auction round, trade round and
re-auction (plain data, with the few properties that read them).

The state machine (:mod:`auctioneer.auctioneer`) and its parts share these records; the rules
that change them live with the parts.  Times are market seconds.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from auctioneer.bid_book import BookedBid
from auctioneer.lifecycle import RoundState, TaskState
from auctioneer.pair_floors import StandingPairFloor
from auctioneer.recreate import Recreation
from auctioneer.trading import Move, TeamMove
from protocol.messages import PlanSummary, TaskProgress, TradeQuote
from protocol.tasks import WireTask

if TYPE_CHECKING:
    from auctioneer.box_moves import BoxWait

Point = tuple[float, float]
TimedPoint = tuple[float, float, float]


@dataclass(slots=True)
class RobotRecord:
    id: str
    expected: bool
    joined_at: float | None = None
    start_position: Point | None = None
    position: Point | None = None
    speed: float | None = None
    ready_at: float = 0.0
    available: bool = True
    token: bool | None = None
    """Liveliness token: ``None`` never reported by the driver, then present / gone."""
    lost_at: float | None = None
    orphaned: set[str] = field(default_factory=set)
    """Tasks re-auctioned when the robot was lost: cancelled with it should it come back."""

    @property
    def alive(self) -> bool:
        return self.joined_at is not None and self.lost_at is None


@dataclass(slots=True)
class AwardRecord:
    auction_id: str
    task_id: str
    plan: PlanSummary
    price: float
    awarded_at: float = 0.0
    """Market time (s) the award was given: no report of it may say its work happened before."""
    acks: set[str] = field(default_factory=set)
    committed: bool = False
    withdrawn_by: str = ""
    """Why the award was taken back (``ack_timeout``, ``refused``, ``robot_lost``...); "" if not."""

    @property
    def withdrawn(self) -> bool:
        return bool(self.withdrawn_by)

    @property
    def resolved(self) -> bool:
        return self.committed or self.withdrawn


@dataclass(slots=True)
class TaskRecord:
    task: WireTask
    state: TaskState = TaskState.PENDING
    auction_id: str | None = None
    award: AwardRecord | None = None
    started: dict[str, float] = field(default_factory=dict)
    done: dict[str, TaskProgress] = field(default_factory=dict)
    idle_rounds: int = 0
    failed_awards: int = 0
    awards: int = 0
    reason: str = ""
    former_holders: set[str] = field(default_factory=set)
    start_time: float | None = None
    finish_time: float | None = None
    meet_point: Point | None = None
    box_route: tuple[TimedPoint, ...] = ()
    box_cuts: list[tuple[TimedPoint, ...]] = field(default_factory=list)
    """The box routes of attempts cut off after the box moved, in order (:mod:`auctioneer.box_moves`)."""
    box_wait: BoxWait | None = None
    """Withdrawn after it started: the reports awaited before it goes back on the market."""


@dataclass(slots=True)
class AuctionRound:
    auction_id: str
    number: int
    deadline: float
    task_ids: tuple[str, ...]
    repricing: tuple[str, ...] = ()
    """Standing bids: the robots asked to price in this round (empty: every robot)."""
    floors: int = 0
    """``CallForBids.floors`` of its call (0: every robot asked prices every task)."""
    floor_of: dict[str, float | None] = field(default_factory=dict)
    """robot -> the floor its last ``Bids`` frame stated (``None``: it priced every task)."""
    deepen: tuple[str, ...] = ()
    """``CallForBids.deepen`` of its call."""
    after_awards: tuple[str, ...] = ()
    """Pipelined rounds: robots that price here once they hold an award of the round before."""
    overdue: bool = False
    """Its deadline passed while the round before was still settling: it clears once that is."""
    asked: frozenset[str] = frozenset()
    """Robots whose last ``Bids`` frame lets the round clear before its deadline."""
    done: dict[str, int] = field(default_factory=dict)
    """robot -> the number of bids its last ``Bids`` frame (``more=False``) says it sent."""
    received: Counter[str] = field(default_factory=Counter)
    """robot -> bids that arrived from it in time (refused ones too)."""
    state: RoundState = RoundState.ANNOUNCED
    bids: dict[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    consents: dict[tuple[str, str], set[str]] = field(default_factory=dict)
    """(task, inviter) -> partners whose TeamReply(consent=True) the auctioneer saw."""
    declined: dict[tuple[str, str], set[str]] = field(default_factory=dict)
    awards: dict[str, AwardRecord] = field(default_factory=dict)
    bids_by: Counter[str] = field(default_factory=Counter)
    """Bids each robot sent in this round, refused ones included (bounded work per robot)."""
    pair_floors: bool = False
    """``CallForBids.pair_floors`` of its call."""
    price_pairs: tuple[StandingPairFloor, ...] = ()
    """The floors its call asked to be priced (``CallForBids.price_pairs``)."""
    floors_in: dict[tuple[str, tuple[str, ...]], StandingPairFloor] = field(default_factory=dict)
    """The pair floors that came in this round, by (task, sorted robots)."""

    def silent_partner(self, task_id: str, inviter: str, robots: Iterable[str]) -> str | None:
        """The first of ``robots`` (besides ``inviter``) whose TeamReply(consent=True) to
        ``inviter``'s invitation to ``task_id`` has not arrived; ``None`` once all have."""
        consents = self.consents.get((task_id, inviter), ())
        return next((r for r in robots if r != inviter and r not in consents), None)


@dataclass(slots=True)
class TradeMove:
    """One move of a trade round: release by the seller, then the award to the buyer."""

    move: Move
    seller_award: AwardRecord
    bid_trade: str
    """The trade round whose quote of the buyer the move uses (a standing quote's may be older)."""
    stage: str = "release"
    """``release`` (asked the seller) -> [``released``: half of a swap whose other half has not
    been released yet] -> ``award`` (awarded the buyer) -> ``done`` | ``aborted``."""
    award: AwardRecord | None = None

    @property
    def resolved(self) -> bool:
        if self.stage in ("done", "aborted"):
            return True
        if self.stage == "award":
            return self.award is not None and self.award.withdrawn
        return self.seller_award.withdrawn


@dataclass(slots=True)
class TradeRound:
    trade_id: str
    deadline: float
    tasks: tuple[str, ...]
    asked: tuple[str, ...]
    answered: set[str] = field(default_factory=set)
    moves: dict[str, TradeMove] = field(default_factory=dict)
    swaps: bool = False
    """Whether the robots were asked to quote swaps."""
    insert_cap: float | None = None
    """The call's ``TradeCall.insert_cap`` (:mod:`auctioneer.trade_caps`)."""
    state: str = "quoting"
    """``quoting`` -> ``moving`` -> ``closed``."""


@dataclass(slots=True)
class TeamTrade:
    """A re-auction of held team tasks (``CallForBids.held_by``): quotes and bids, then at most
    one move: release by every holder, then the award to the new team."""

    trade_id: str
    deadline: float
    held: dict[str, tuple[str, ...]]
    """Task -> the team holding it when the re-auction opened."""
    seller_awards: dict[str, AwardRecord]
    asked: tuple[str, ...]
    quotes: dict[str, TradeQuote] = field(default_factory=dict)
    done: dict[str, int] = field(default_factory=dict)
    received: Counter[str] = field(default_factory=Counter)
    bids: dict[tuple[str, tuple[str, ...]], BookedBid] = field(default_factory=dict)
    consents: dict[tuple[str, str], set[str]] = field(default_factory=dict)
    declined: dict[tuple[str, str], set[str]] = field(default_factory=dict)
    state: str = "quoting"
    """``quoting`` -> ``releasing`` (asked the holders) -> ``awarding`` (awarded the new teams)
    -> ``closed``."""
    joint: bool = False
    """A joint re-auction (``CallForBids.held_jointly``): every task of ``held`` moves at once."""
    moves: tuple[TeamMove, ...] = ()
    """The move chosen (one task; in a joint re-auction, every task of it, each to its team)."""
    released: set[tuple[str, str]] = field(default_factory=set)
    """(robot, task) pairs whose release was acknowledged."""
    awards: dict[str, AwardRecord] = field(default_factory=dict)
    """Task -> its award to the new team, once every release of the move is in."""
    recreation: Recreation | None = None
    """A recreate step: the recreation it prices for (``CallForBids.placed``)."""
    quoted: bool = True
    """Whether the robots asked answer with a ``TradeQuote`` too (``CallForBids.quoted``: not in
    a recreation's later steps)."""
    won: dict[str, BookedBid] = field(default_factory=dict)
    """A recreation's move: task -> the bid that placed it."""
