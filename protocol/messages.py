"""Every message that crosses the wire, as pydantic v2 models.

One discriminated union, :data:`Message`, tagged by the literal ``kind`` of each model, with one
module-level :data:`MESSAGE_ADAPTER`.  Every message carries the envelope fields ``v`` (protocol
version), ``swarm`` (swarm id), ``sender`` (robot id or ``"auctioneer"``) and ``msg_id`` (unique per
sender).  Units: metres, seconds (on the market clock), metres per second.

Models are frozen, reject unknown fields and reject NaN / infinity, so a decoded message is always
safe to act on.  A change here is a wire-visible change: ``tests/protocol/test_frames.py`` pins the
serialized frame of every message.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, TypeAdapter, model_validator

from protocol.fields import (
    MAX_WIRE_INTEGER,
    Count,
    Frozen,
    Identifier,
    NonNegative,
    Point,
    Positive,
    TimedPoint,
)
from protocol.fields import Finite as Finite
from protocol.tasks import TASK_KINDS, WireTask, rebuild_models
from protocol.tasks.push import PushTask as PushTask
from protocol.tasks.rendezvous import RendezvousTask as RendezvousTask
from protocol.tasks.visit import VisitTask as VisitTask

PROTOCOL_VERSION = 14
"""2: standing bids (``CallForBids.repricing``, ``Award.bid_auction``, ``BidsDone``), trading
(``TradeCall``, ``TradeQuote``, ``Release``, ``ReleaseAck``) and receipted delivery
(``Receipt``).  3: the auctioneer survives a restart: a fencing ``term`` on every auctioneer
market message, the resync exchange (``Resync``, ``SyncReport``) and ``TaskProgress.resent``.
4: team trades, the re-auction of held team tasks (``CallForBids.held_by``, ``Bid.values``,
``TeamReply.value``).  5: a robot's bids of one call travel together: one ``Bids`` frame carries
them and says whether more follow (it replaces the frames ``Bid`` and ``BidsDone``).  6: one
round trip per SSI step: the next call goes out with the awards (``Award.reprice_in``,
``CallForBids.after_awards``).  7: bidding with floors: a robot may price only its cheapest
single-robot tasks and bound the rest (``CallForBids.floors``, ``CallForBids.deepen``,
``Bids.floor``).  8: compound team trades, several held tasks re-auctioned together
(``CallForBids.held_jointly``, ``CallForBids.placed``).  9: capped trade quotes: a trade call
may say which values cannot make a move, and a robot bounds those tasks instead of pricing them
(``TradeCall.insert_cap``, ``TradeQuote.floor``).  10: a robot's invitations of one call
travel together: one ``TeamInvite`` per partner lists its tasks (``TeamInvite.tasks``), and one
``TeamReply`` answers them all (``TeamReply.answers``, :class:`TeamAnswer`).  11: a call for
bids may carry only what changed since an earlier call (``CallForBids.since``,
``CallForBids.dropped``; :mod:`protocol.call_tasks`).  12: pair floors: a robot may bound a
pair instead of pricing it, and prices it once the market asks (``CallForBids.pair_floors``,
``CallForBids.price_pairs``, ``Bids.pair_floors``, :class:`PairFloor`, :class:`PairAsk`).  13: a
recreate step may ask each team for the one bid it needs (``CallForBids.wanted``,
:class:`Wanted`), and a robot remembers at least :data:`REMEMBERED_CALLS` calls.  14: a recreate
step after the first (``placed`` or ``wanted``) is answered without a ``TradeQuote``
(:attr:`CallForBids.quoted`): the market has the values it needs from the recreation's first
step, and a replayed step costs a robot one frame.  Older peers are refused."""
KNOWN_PROTOCOL_VERSIONS: frozenset[int] = frozenset({14})

REMEMBERED_CALLS = 256
"""How many calls for bids a robot remembers, with the bids and consents it made in them: an
award of a bid made more calls ago than this may be refused (the market keeps what it awards
within it: a recreation whose best plan was priced longer ago prices it again before it is made,
:data:`auctioneer.recreate.FRESH_STEPS`)."""

MAX_TERM = 1 << 31
"""The largest fencing term (a ledger restarted every second would take 68 years to reach it)."""

AUCTIONEER_ID = "auctioneer"
"""The sender id of the auctioneer; robots may not use it."""

MAX_REASON_CHARS = 500
"""Longest ``reason`` text of an ack, a report or a cancel (characters): whoever quotes another's
reason in one of its own cuts it to this."""

# --------------------------------------------------------------------------- tasks

# The task kinds live in protocol/tasks/ (one module each); the union is the registered kinds.
Task = Annotated[WireTask, TASK_KINDS.wire_union()]
TASK_ADAPTER: TypeAdapter[WireTask] = TypeAdapter(Task)

Objective = Literal["makespan", "total-time"]


class PlanSummary(Frozen):
    """What a bid promises: when work starts and ends, and where a pair meets.

    ``robots`` lists the bidders in the order the plan uses them (for a push, the robot that reaches
    the box first comes first).  ``meet_point``/``meet_time`` are set for pair plans.
    """

    robots: Annotated[tuple[Identifier, ...], Field(min_length=1), TASK_KINDS.team_bound()]
    """At most the largest team size of any task kind (:mod:`protocol.tasks`)."""
    start_time: NonNegative
    finish_time: NonNegative
    meet_point: Point | None = None
    meet_time: NonNegative | None = None


class Placed(Frozen):
    """In a recreate step of a joint re-auction (``CallForBids.placed``): a task the market has
    placed for this step only, as its award would place it: ``plan`` of the bid that won it in
    the call ``bid_auction`` (whose offers the team's robots keep)."""

    task_id: Identifier
    plan: PlanSummary
    bid_auction: Identifier


class Wanted(Frozen):
    """In a recreate step (``CallForBids.wanted``): the one bid asked of ``team`` (its robot
    ids, sorted): ``task_id`` done by that team alone (one robot) or together (a pair)."""

    task_id: Identifier
    team: Annotated[tuple[Identifier, ...], Field(min_length=1, max_length=2)]


class PairAsk(Frozen):
    """In a call (``CallForBids.price_pairs``): the pair whose floor stopped the last clearing.
    ``robots`` is (inviter, partner); the inviter prices the pair for ``task_id`` here."""

    task_id: Identifier
    robots: tuple[Identifier, Identifier]
    """(the inviter, the partner)."""


# --------------------------------------------------------------------------- envelope


class _Envelope(Frozen):
    v: int = PROTOCOL_VERSION
    swarm: Identifier
    sender: Identifier
    msg_id: Identifier


class _AuctioneerEnvelope(_Envelope):
    """The envelope of what only the auctioneer sends: with its fencing ``term``.

    ``term`` counts the lives of one market's ledger (1 for the first, one more for each restart
    from it); robots follow the highest term they have accepted and refuse older ones, so an
    auctioneer that lost its place can never award (:mod:`protocol.authority`)."""

    term: int = Field(default=1, ge=1, le=MAX_TERM)


class RobotState(_Envelope):
    """A robot's availability: where and when it is free after its committed work."""

    kind: Literal["robot_state"] = "robot_state"
    robot: Identifier
    position: Point
    speed: Positive
    ready_at: NonNegative
    available: bool = True


class CallForBids(_AuctioneerEnvelope):
    """The auctioneer opens auction ``auction_id`` for ``tasks``; bids close at ``deadline``."""

    kind: Literal["call_for_bids"] = "call_for_bids"
    auction_id: Identifier
    round: Count
    tasks: tuple[Task, ...] = ()
    """The call's tasks (at least one), or with ``since`` the ones new since that call."""
    deadline: NonNegative
    objective: Objective = "makespan"
    team_bids: bool = True
    robots: tuple[Identifier, ...] = ()
    """The robot ids in the swarm, so robots know whom they may invite (empty: unknown)."""
    repricing: tuple[Identifier, ...] = ()
    """Standing bids: only these robots price (their schedules changed since they last bid); the
    others' bids from earlier auctions still stand.  Empty: every robot prices every task.  A pair
    is priced by the robot of the pair that is repricing (by the smaller id if both are)."""
    after_awards: tuple[Identifier, ...] = ()
    """Robots (of ``repricing``, or every robot when that is empty) that were just sent an
    ``Award`` whose ``reprice_in`` names this call: each prices here, and answers invitations
    of this call, only once it has handled that award (the call may arrive first: it travels
    on another key).  The call went out with the awards, before their acks."""
    held_by: tuple[Annotated[tuple[Identifier, ...], Field(min_length=1), TASK_KINDS.team_bound()], ...] = ()
    """Non-empty: a re-auction of held team tasks (a team trade), the team holding each task of
    ``tasks`` (same order).  Every robot prices as if that team had released the task (its members
    on their schedules without it), puts its objective value after each award in ``Bid.values``,
    and answers one ``TradeQuote`` (``trade_id`` = ``auction_id``): its value now and, for each
    task it holds, its value without it in ``release``.  The auctioneer moves a task only when
    the team objective improves (``Release`` to the holders first, then ``Award``)."""
    floors: Count = 0
    """Bidding with floors (0: off): a robot that prices here may price only the single-robot
    tasks of this call that its own lower bounds rank cheapest, at least this many below the
    bound of the rest, and state in ``Bids.floor`` a price that none of the rest beats.  Only
    in calls without team tasks and without ``held_by``."""
    deepen: tuple[Identifier, ...] = ()
    """Robots (of ``repricing``) whose floor stopped the last clearing: their standing bids and
    floor still stand (their schedules did not change); each prices at least twice as many of
    the tasks it has no standing bid for as it last did, sends bids only for those, and states
    its new floor, which replaces the old."""
    held_jointly: bool = False
    """With ``held_by``: a joint re-auction (a compound team trade).  Every robot prices every
    task of ``tasks`` as if all of them had been released together: a robot whose team holds
    any of them prices each on its schedule without all the ones it holds, and each entry of its
    ``TradeQuote.release`` gives that one value (its value without all of them).  The auctioneer
    moves all the tasks at once, each to its own team, no robot in two (``Release`` of every task
    by its holders first, then the ``Award`` of each), only when the team objective improves."""
    placed: tuple[Placed, ...] = ()
    """With ``held_jointly``: a recreate step.  Every robot prices as if the tasks of ``tasks``
    had all been released and then these (each one of ``tasks``) awarded, in this order, each as
    its award would commit it; it prices the tasks of ``tasks`` not placed, and its release
    quote and ``Bid.values`` are its values on that schedule.  Nothing is committed: the market
    tries several recreations of the tasks, then makes the best one (``Release``, then the
    ``Award`` of every task in the order placed) only if it improves the team objective."""
    since: Identifier | None = None
    """A call that carries only what changed (``None``: ``tasks`` are all the call's tasks): the
    ``auction_id`` of an earlier ordinary call (no ``held_by``) of the same auctioneer term.  The
    call's tasks are that call's, in its order, without the ids of ``dropped`` and of ``tasks``,
    then ``tasks``; ``tasks`` may then be empty (:mod:`protocol.call_tasks`).  A receiver that
    does not have call ``since`` keeps this call until it does (under receipted delivery the
    earlier call is re-sent until confirmed); the auctioneer sends every task again (``since``
    ``None``) in the first call of its term, after a robot joined, and at least every
    :data:`protocol.call_tasks.FULL_CALL_EVERY` calls, so a robot that lost a call (or its
    memory) is back in the market within that many."""
    dropped: tuple[Identifier, ...] = ()
    """With ``since``: the ids of that call's tasks that are not in this one (awarded,
    withdrawn, done)."""
    pair_floors: bool = False
    """Pair floors: an inviter may answer a partner's consent for a pair task with a
    :class:`PairFloor` (in ``Bids.pair_floors``) instead of a bid, and prices that pair only
    when a later call names it in ``price_pairs``.  Only in calls without ``held_by``."""
    price_pairs: tuple[PairAsk, ...] = ()
    """The pairs whose floor stopped the last clearing: each inviter (of ``repricing``, its
    schedule unchanged) prices each of its pairs here as it would have in the call it stated
    the floor in (the same availabilities and slots), sends the bid in this call's ``Bids``, and
    prices nothing else: its other standing bids and floors stand."""
    wanted: tuple[Wanted, ...] = ()
    """With ``held_jointly`` (a recreate step, usually with ``placed``): only these bids are
    asked.  A robot of ``repricing`` prices a task of ``tasks`` only as each entry names it:
    alone if the entry's team is itself, with the entry's partner if it is a pair (the pair's
    smaller id invites, the other answers); it prices nothing else, and its release quote is
    as in any recreate step.  Empty: every robot of ``repricing`` prices every task not placed,
    with every partner it would invite.  The market replays a plan it has in mind and needs one
    bid per step, often several of teams that share no robot at once."""

    @property
    def quoted(self) -> bool:
        """Whether a robot of ``repricing`` answers this call with a ``TradeQuote`` too: every
        re-auction (``held_by``) but a recreate step after the first (``held_jointly`` with
        ``placed`` or ``wanted``), whose values the market took from that first step's quotes."""
        return bool(self.held_by) and not (self.held_jointly and (self.placed or self.wanted))

    # the schema states the validator's rule too (a full call lists a task and drops none; a
    # call of changes is no re-auction), so a JSON Schema validator judges frames alike
    model_config = ConfigDict(
        json_schema_extra={
            "if": {"properties": {"since": {"type": "null"}}},
            "then": {
                "required": ["tasks"],
                "properties": {"tasks": {"minItems": 1}, "dropped": {"maxItems": 0}},
            },
            "else": {"properties": {"held_by": {"maxItems": 0}, "placed": {"maxItems": 0}}},
            "anyOf": [
                {"properties": {"wanted": {"maxItems": 0}}},
                {"properties": {"held_jointly": {"const": True}}, "required": ["held_jointly"]},
            ],
        }
    )

    @model_validator(mode="after")
    def _full_or_since(self) -> CallForBids:
        if self.since is None:
            if not self.tasks:
                raise ValueError("tasks: a call without since lists at least one task")
            if self.dropped:
                raise ValueError("dropped: only a call with since drops tasks")
        elif self.held_by or self.placed:
            raise ValueError("since: a re-auction (held_by, placed) lists its tasks in full")
        if self.wanted and not self.held_jointly:
            raise ValueError("wanted: only a recreate step (held_jointly) asks for named bids")
        return self


class Bid(Frozen):
    """A price for one task, by one robot or a team (``plan.robots``), inside a :class:`Bids`
    frame; sent by ``plan.robots[0]`` or by the inviter of a team.  ``price`` is the marginal
    cost under the objective (seconds)."""

    task_id: Identifier
    price: NonNegative
    plan: PlanSummary
    values: Annotated[tuple[NonNegative, ...], TASK_KINDS.team_bound()] = ()
    """In a re-auction (``CallForBids.held_by``): each member's objective value (s) after taking
    on the task, in ``plan.robots`` order (``makespan``: its schedule end; ``total-time``: the
    sum of its unfinished tasks' finish times).  Empty in an ordinary auction."""


class PairFloor(Frozen):
    """A pair the inviter bounded instead of pricing (``Bids.pair_floors``): its bid with
    ``partner`` for ``task_id`` would cost at least ``floor`` (s), or there is none, and its plan
    would start at ``start_time`` (s; the pair's fixed meeting makes a bid stale once that
    passes)."""

    task_id: Identifier
    partner: Identifier
    floor: NonNegative
    start_time: NonNegative


class Bids(_Envelope):
    """Bids of the sender in auction ``auction_id``: all it priced on one call, or on a reply.

    A robot answers a call with one frame; only bids that wait for a partner's ``TeamReply``
    come in later frames, one per reply that priced a team.  ``more`` says whether more
    follow: ``false`` once every partner it invited answered (possibly with no bids, then).
    When every robot asked to price has sent its last frame, the auctioneer may clear before
    the deadline."""

    kind: Literal["bids"] = "bids"
    auction_id: Identifier
    bids: tuple[Bid, ...] = ()
    more: bool = False
    total: Count = 0
    """With ``more`` false: how many bids the sender sent in the auction, over all its frames,
    this one's included (a frame sent again may arrive after a later one); the auctioneer
    clears early only once that many arrived."""
    floor: NonNegative | None = None
    """With ``more`` false, in a call with ``floors``: the sender's price (s) for every
    single-robot task of the call it has no bid for in the book (this frame's and its standing
    ones) is at least this, or it cannot do that task.  ``None``: it priced every such task."""
    pair_floors: tuple[PairFloor, ...] = ()
    """In a call with ``pair_floors``: the pairs the sender (their inviter) bounded instead of
    pricing, each after its partner's consenting answer."""


class TeamInvite(_Envelope):
    """The sender asks ``partner`` to bid with it on each task of ``tasks`` (of one auction).

    A robot invites a partner once per call: every task it wants that partner for goes in one
    frame, in the order it priced them (a task that teams of three or more may do goes in a
    frame of its own, so the answers of its partners keep the order of its invitations).
    ``speed`` is the sender's top speed (m/s): a pushing team is no faster than its slower
    member, so the partner needs it to time its own leg of the plan.
    """

    kind: Literal["team_invite"] = "team_invite"
    auction_id: Identifier
    tasks: tuple[Identifier, ...] = Field(min_length=1)
    partner: Identifier
    speed: Positive


MAX_TEAM_SLOTS = 8
"""Most earlier places a partner offers in one ``TeamReply`` (``TeamReply.slots``)."""


class TeamSlot(Frozen):
    """An earlier place for a team leg in the partner's schedule: between two of its flexible
    legs, which the team leg would then delay.  The partner is free at ``position`` (m) from
    ``ready_at`` (s) there; if the team finishes at ``f`` (s) at the task's fixed end place (a
    push's goal), the partner's schedule ends at ``f + tail`` and the sum of the finish times of
    its delayed legs (``tail_legs`` of them) grows by ``tail_legs * f + tail_offset`` (s)."""

    position: Point
    ready_at: NonNegative
    tail: NonNegative
    tail_legs: int = Field(ge=1, le=MAX_WIRE_INTEGER)
    tail_offset: Finite


class TeamAnswer(Frozen):
    """The answer to one task of a :class:`TeamInvite`: consent, and the partner's availability
    for that task after its committed work (``position`` m, ``ready_at`` s), optionally with
    earlier ``slots`` where the team leg could go between its flexible legs."""

    task_id: Identifier
    consent: bool
    position: Point
    ready_at: NonNegative
    slots: tuple[TeamSlot, ...] = Field(default=(), max_length=MAX_TEAM_SLOTS)
    value: NonNegative | None = None
    """In a re-auction: the partner's objective value (s) on the schedule it offers (without the
    task, if it holds it), which the inviter adds to for ``Bid.values``; ``None`` otherwise."""


class TeamReply(_Envelope):
    """The partner's answers to one invitation, one per task of it in the invitation's order,
    sent to the inviter and to the auctioneer; ``speed`` is the partner's top speed (m/s)."""

    kind: Literal["team_reply"] = "team_reply"
    auction_id: Identifier
    inviter: Identifier
    speed: Positive
    answers: tuple[TeamAnswer, ...] = Field(min_length=1)


class Award(_AuctioneerEnvelope):
    """The auctioneer gives ``task_id`` to ``plan.robots``; each must acknowledge by
    ``ack_deadline``."""

    kind: Literal["award"] = "award"
    auction_id: Identifier
    task_id: Identifier
    plan: PlanSummary
    ack_deadline: NonNegative
    bid_auction: Identifier | None = None
    """The auction (or trade) whose bid won, when it is not ``auction_id`` (a standing bid)."""
    reprice_in: Identifier | None = None
    """The call for bids, sent with this award, in which the robot prices again once it has
    handled this award (it is in that call's ``after_awards``); ``None``: no such call."""


class AwardAck(_Envelope):
    """A robot accepts (or refuses, with ``reason``) an award."""

    kind: Literal["award_ack"] = "award_ack"
    auction_id: Identifier
    task_id: Identifier
    accepted: bool
    reason: str = Field(default="", max_length=MAX_REASON_CHARS)


class TaskProgress(_Envelope):
    """A robot reports a task started, done or failed, with its timed route for that task.

    ``auction_id`` names the auction whose award the report is about, so the auctioneer can tell a
    late report about an award it withdrew from one about the task's current award (the same robot
    may be awarded the same task again).
    """

    kind: Literal["task_progress"] = "task_progress"
    task_id: Identifier
    status: Literal["started", "done", "failed"]
    time: NonNegative
    reason: str = Field(default="", max_length=MAX_REASON_CHARS)
    route: tuple[TimedPoint, ...] = ()
    box_route: tuple[TimedPoint, ...] = ()
    meet_point: Point | None = None
    auction_id: Identifier
    resent: bool = False
    """A copy sent again in answer to a ``Resync`` (the auctioneer may have lost the first in its
    restart): a copy of a report it already has is dropped quietly."""


class CancelTask(_AuctioneerEnvelope):
    """The auctioneer withdraws ``task_id`` (robots drop it from their schedules)."""

    kind: Literal["cancel"] = "cancel"
    task_id: Identifier
    reason: str = Field(default="", max_length=MAX_REASON_CHARS)


class TradeCall(_AuctioneerEnvelope):
    """The auctioneer asks robots to quote trades of the tasks held but not started.

    ``tasks`` are the tradable tasks (single-robot, held, not started) with their ``holders``
    (same order).  Each robot in ``repricing`` (empty: every robot) answers one ``TradeQuote`` by
    ``deadline``; the others' quotes from earlier trade rounds still stand.  With
    ``improve_routes`` a robot first re-orders the unstarted, flexible part of its schedule.
    """

    kind: Literal["trade_call"] = "trade_call"
    trade_id: Identifier
    tasks: tuple[Task, ...]
    holders: tuple[Identifier, ...]
    deadline: NonNegative
    objective: Objective = "makespan"
    repricing: tuple[Identifier, ...] = ()
    improve_routes: bool = True
    swaps: bool = False
    """Also quote swaps: giving up each task held for each task held by another robot."""
    insert_cap: NonNegative | None = None
    """Under ``makespan``: the auctioneer's estimate (s) of the team makespan at clearing, above
    which no insert or swap quote can be in a move.  A robot may leave out every such quote
    whose value is certainly above the cap (with ``swaps``, not the insert quotes that rank its
    swap candidates) and states the least bound of those in ``TradeQuote.floor``.  If
    a floor is not above the makespan at clearing, the round makes no move and that robot is
    asked again.  ``None``: quote everything."""


class TradePrice(Frozen):
    """A robot's objective ``value`` (s) if it gave up (or took on) ``task_id``; for a task taken
    on, when its leg would start and finish (s)."""

    task_id: Identifier
    value: NonNegative
    start_time: NonNegative
    finish_time: NonNegative


class SwapPrice(Frozen):
    """A robot's objective ``value`` (s) if it gave up ``give`` and took on ``take`` (inserted at
    the best place once ``give`` is gone), and when ``take``'s leg would start and finish (s)."""

    give: Identifier
    take: Identifier
    value: NonNegative
    start_time: NonNegative
    finish_time: NonNegative


class TradeQuote(_Envelope):
    """A robot's answer to a ``TradeCall``.  ``value`` is its objective now (``makespan``: its
    schedule end; ``total-time``: the sum of its unfinished tasks' finish times, s); ``release``:
    its value without each task it holds and could give up; ``insert``: its value with each task
    it could take on (inserted at the best place); ``swap``: its value after each exchange of a
    task it holds for one another robot holds (when the call asked for swaps)."""

    kind: Literal["trade_quote"] = "trade_quote"
    trade_id: Identifier
    value: NonNegative
    release: tuple[TradePrice, ...] = ()
    insert: tuple[TradePrice, ...] = ()
    swap: tuple[SwapPrice, ...] = ()
    floor: NonNegative | None = None
    """In answer to a call with ``insert_cap``: each insert or swap quote the sender left out
    for the cap would have had a value (s) of at least this, which is above the cap.  ``None``:
    it left nothing out."""


class Release(_AuctioneerEnvelope):
    """The auctioneer takes ``task_id`` from its holder (traded to ``buyer``); it must answer
    ``ReleaseAck``.  A task that has started is never released."""

    kind: Literal["release"] = "release"
    trade_id: Identifier
    task_id: Identifier
    buyer: Identifier


class ReleaseAck(_Envelope):
    """The holder gave up the task (``accepted``), or kept it, with ``reason``."""

    kind: Literal["release_ack"] = "release_ack"
    trade_id: Identifier
    task_id: Identifier
    accepted: bool
    reason: str = Field(default="", max_length=MAX_REASON_CHARS)


class Resync(_AuctioneerEnvelope):
    """The auctioneer restarted from its ledger (at ``term``): every robot answers one
    ``SyncReport`` and sends its task reports again, before the market goes on."""

    kind: Literal["resync"] = "resync"


class Holding(Frozen):
    """One task a robot holds or finished, under the award of ``auction_id`` (an auction or a
    trade round)."""

    task_id: Identifier
    auction_id: Identifier
    status: Literal["committed", "started", "done"]


class SyncReport(_Envelope):
    """A robot's answer to the ``Resync`` of term ``resync_term``: every task it holds or finished
    (the auctioneer cancels what it no longer gives the robot and re-auctions what the robot
    does not hold)."""

    kind: Literal["sync_report"] = "sync_report"
    resync_term: int = Field(ge=1, le=MAX_TERM)
    held: tuple[Holding, ...] = ()


MAX_RECEIPT_IDS = 256
"""Message ids one :class:`Receipt` confirms at most."""


class Receipt(_Envelope):
    """The sender got (and handed to its state machine, or had already) the frames ``msg_ids``
    of the robot or auctioneer it is addressed to, which stops their re-sending.  Receipts are
    never receipted: a lost one means the frame comes again, and gets another receipt.  Their
    own ``msg_id`` is ``[i<incarnation>.]r<seq>``, a sequence of their own."""

    kind: Literal["receipt"] = "receipt"
    msg_ids: tuple[Identifier, ...] = Field(min_length=1, max_length=MAX_RECEIPT_IDS)


Message = Annotated[
    RobotState
    | CallForBids
    | Bids
    | TeamInvite
    | TeamReply
    | Award
    | AwardAck
    | TaskProgress
    | CancelTask
    | TradeCall
    | TradeQuote
    | Release
    | ReleaseAck
    | Resync
    | SyncReport
    | Receipt,
    Field(discriminator="kind"),
]
MESSAGE_ADAPTER: TypeAdapter[
    RobotState
    | CallForBids
    | Bids
    | TeamInvite
    | TeamReply
    | Award
    | AwardAck
    | TaskProgress
    | CancelTask
    | TradeCall
    | TradeQuote
    | Release
    | ReleaseAck
    | Resync
    | SyncReport
    | Receipt
] = TypeAdapter(Message)


def _rebuild() -> None:
    """A task kind was registered: rebuild every model holding the task union or a team."""
    rebuild_models(PlanSummary, CallForBids, Bid, Bids, Award, TradeCall)()
    for adapter in (TASK_ADAPTER, MESSAGE_ADAPTER):
        adapter.rebuild(force=True)


TASK_KINDS.on_change(_rebuild)
