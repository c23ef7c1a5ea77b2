r"""The market as a sans-I/O state machine: messages and local events in, actions out.

``Auctioneer.start(now)`` then ``Auctioneer.handle(event, now)`` for every decoded message and
local event (timers, robots' liveliness, undecodable frames); both return the actions for the
driver (``Send``, ``StartTimer``, ``CancelTimer``, ``Log``).  No I/O, no wall clock, no randomness:
the same events at the same times give the same actions.  Times are market seconds.

How a market runs:

1. **Join.**  Robots announce themselves with ``RobotState`` (position, speed).  The first round
   starts when every expected robot has joined, or ``join_timeout`` after the start with whoever
   joined.  Robots not in the expected list may join only when ``market.open_joining`` is set
   (else their state and liveliness are refused, ``not_in_roster``).
2. **Rounds.**  One auction round at a time: a ``CallForBids`` broadcast with every open released
   task, bids until ``deadline = now + bid_window``, then clearing (:mod:`auctioneer.clearing`),
   an ``Award`` to every robot of each winning plan, acks until ``now + ack_timeout``.  When every
   award is acknowledged (or withdrawn) the round closes and the next one starts at once if tasks
   are still open.
3. **Work.**  Holders report ``TaskProgress``; a task is done when every robot of its plan reported
   ``done``.  Its result (times, meet point, routes) is assembled from those reports.
4. **Recovery.**  An award refused or not acknowledged in time, a holder's ``failed`` report, or
   the loss of a holder (``PeerLost``) puts the task back on the market; the other holders get a
   ``CancelTask`` so they release their schedules.  A task no remaining robot can do, one that got
   no valid bid for ``max_idle_rounds`` rounds, or one whose awards fell through
   ``max_award_attempts`` times, fails with its reason.  Tasks with ``release_at`` enter the market
   at that time; cancellations withdraw a task at their time.

5. **Restart.**  With :attr:`Auctioneer.journal` set, every list of actions starts with a
   :class:`~protocol.actions.Persist` of the event that caused it (:mod:`auctioneer.journal`).  A
   new auctioneer built the same way :meth:`~Auctioneer.replay`\ s a ledger's records and, on
   ``Resumed``, takes up its next ``term``: it ends the round that was collecting bids (the bids
   sent while it was away are lost), gives pending acks a new ``ack_timeout``, broadcasts a
   ``Resync`` and starts nothing new until every robot alive answered with a ``SyncReport`` (or
   ``ack_timeout`` passed): a report counts as the acks of the awards it holds; what a robot holds
   that is no longer its own is cancelled on it, what it should hold and does not is re-auctioned.

Every message the rules do not allow is refused: a ``Log(event="refused")`` with a stable reason
code (``late_bid``, ``duplicate_bid``, ``pair_without_consent``...) and a human detail; refusals
are counted by reason (:attr:`Auctioneer.refusals`, and ``results()["refusals"]``).  The states
and their transitions are the tables of :mod:`auctioneer.lifecycle`.

The class keeps the dispatch and the flows that run across parts (rounds, awards and acks,
trades, re-auctions, recreations); each other concept is a module it composes.  A part with
state of its own is a component given what it reads explicitly (:mod:`auctioneer.roster`,
:mod:`auctioneer.resync`, :mod:`auctioneer.call_chain`, the routes of
:mod:`auctioneer.reports`); a part without is functions of the records
(:mod:`auctioneer.records`) it is given (:mod:`auctioneer.outcome`,
:mod:`auctioneer.round_clearing`, :mod:`auctioneer.teams`, :mod:`auctioneer.limits`).  Components
rather than mixins: each holds its own state, so what a part may change is what it is given.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Mapping
from itertools import chain
from typing import Any

from auctioneer.bid_book import BookedBid, StandingBook
from auctioneer.box_moves import Report, left_at, moved_task, open_wait
from auctioneer.call_chain import CallChain
from auctioneer.chains import choose_chain
from auctioneer.clearing import Candidate
from auctioneer.config import MarketConfig
from auctioneer.exchanges import Script
from auctioneer.floors import floor_cut
from auctioneer.journal import entry_of, record_of
from auctioneer.lifecycle import (
    HELD_TASK_STATES,
    TERMINAL_TASK_STATES,
    RoundEvent,
    RoundState,
    TaskEvent,
    TaskState,
    TransitionRefused,
    next_round_state,
    next_task_state,
)
from auctioneer.limits import MAX_PLAN_SECONDS, REPORT_CLOCK_SLACK, quote_out_of_range
from auctioneer.line_shifts import line_shifts
from auctioneer.outcome import makespan, market_results, total_time
from auctioneer.pair_floors import PairFloorBook, StandingPairFloor
from auctioneer.records import (
    AuctionRound,
    AwardRecord,
    RobotRecord,
    TaskRecord,
    TeamTrade,
    TradeMove,
    TradeRound,
)
from auctioneer.recreate import Recreation
from auctioneer.refusal_lines import RefusalLines
from auctioneer.refusals import MISSED_BIDS, Refuse
from auctioneer.reports import (
    ReportedRoutes,
    check_report,
    check_report_after_award,
    check_report_time,
    complete,
)
from auctioneer.resync import ResyncWait, holds_current
from auctioneer.roster import Roster
from auctioneer.round_clearing import round_winners
from auctioneer.step_frames import StepFrame, answered, asked_for
from auctioneer.string_ruins import leaves_idle, string_ruins
from auctioneer.teams import impossible_reason, team_sizes
from auctioneer.timers import (
    JOIN_TIMER,
    RESYNC_TIMER,
    ack_timer,
    cancel_timer,
    deadline_timer,
    release_timer,
    team_ack_timer,
    team_trade_timer,
    trade_ack_timer,
    trade_timer,
)
from auctioneer.trade_caps import insert_cap, short_floors, values_after
from auctioneer.trade_columns import Lazy, QuoteColumns
from auctioneer.trading import (
    Move,
    TeamMove,
    choose_joint_move,
    choose_moves,
    choose_team_move,
    insert_prices,
    release_prices,
    team_objective,
)
from protocol.actions import (
    BROADCAST,
    Action,
    CancelTimer,
    Event,
    Log,
    PeerJoined,
    PeerLost,
    Persist,
    Rejected,
    Resumed,
    Send,
    StartTimer,
    TimerFired,
)
from protocol.codec import LocalProtocolError
from protocol.keys import check_id
from protocol.messages import (
    AUCTIONEER_ID,
    MAX_REASON_CHARS,
    Award,
    AwardAck,
    Bids,
    CallForBids,
    CancelTask,
    PairAsk,
    Placed,
    PlanSummary,
    Release,
    ReleaseAck,
    Resync,
    RobotState,
    SyncReport,
    TaskProgress,
    TeamAnswer,
    TeamReply,
    TradeCall,
    TradeQuote,
    Wanted,
)
from protocol.tasks import WireTask
from protocol.tasks.push import PushTask

Task = WireTask


def joint_groups(held: Mapping[str, tuple[str, ...]]) -> list[tuple[str, ...]]:
    """The groups a joint re-auction offers: every two held team tasks whose teams share a
    robot (taking that robot off one task can move the other's meeting earlier), in task order."""
    ids = sorted(held)
    return [(a, b) for i, a in enumerate(ids) for b in ids[i + 1 :] if set(held[a]) & set(held[b])]


def _team_trade_open(trade: TeamTrade) -> Log:
    """The log line of a re-auction of held team tasks opening (``joint``: all moved at once)."""
    detail: dict[str, Any] = {
        "trade": trade.trade_id,
        "tasks": {t: list(team) for t, team in trade.held.items()},
    }
    if trade.joint:
        detail["joint"] = True
    return Log(level="info", event="team_trade_open", detail=detail)


class Auctioneer:
    """The market for one swarm; see the module docstring.

    ``tasks`` are wire task models (ids unique), ``robots`` the ids expected in the swarm,
    ``cancellations`` maps task ids to the market time (s) at which they are withdrawn.
    """

    def __init__(
        self,
        swarm: str,
        tasks: Iterable[Task],
        market: MarketConfig,
        robots: Iterable[str],
        cancellations: Mapping[str, float] | None = None,
    ) -> None:
        self.swarm = check_id("swarm", swarm)
        self.market = market
        self.report_slack = REPORT_CLOCK_SLACK
        """Market s a report's times may disagree with this clock (a live market widens it)."""
        self._tasks: dict[str, TaskRecord] = {}
        for task in tasks:
            if task.id in self._tasks:
                raise ValueError(f"task id {task.id!r} appears twice")
            self._tasks[task.id] = TaskRecord(task=task)
        self._in_state: Counter[TaskState] = Counter(rec.state for rec in self._tasks.values())
        """How many tasks are in each state (kept by :meth:`_move`): the checks after every event
        read it instead of walking every task."""
        self._team_tasks: dict[str, bool] = {}
        """task -> whether a team may bid for it (:meth:`_team_task`)."""
        # The fewest robots any task needs (inf: a task no team may do) is static: while at least
        # that many are alive, the check after every event (_give_up_impossible) has nothing to do.
        self._most_needed: float = max(
            (min(team_sizes(rec.task, market.team_bids), default=math.inf) for rec in self._tasks.values()),
            default=0,
        )
        self._roster = Roster(robots, market.open_joining)
        self._cancellations: dict[str, float] = {}
        for task_id, at in (cancellations or {}).items():
            if task_id not in self._tasks:
                raise ValueError(f"cancellation for unknown task {task_id!r}")
            if not (at >= 0.0 and at < float("inf")):
                raise ValueError(f"cancellation time of task {task_id!r} must be >= 0 s, got {at}")
            self._cancellations[task_id] = float(at)
        self._started = False
        self._market_open = False
        self._now = 0.0
        self._msg_count = 0
        self._round: AuctionRound | None = None
        self._settling: AuctionRound | None = None
        """The round before ``_round`` while its awards await acks (``pipeline_rounds``: the next
        call went out with the awards)."""
        self._rounds: dict[str, AuctionRound] = {}
        self._refusals: Counter[str] = Counter()
        self._refusal_lines = RefusalLines()
        self._reauctions: list[dict[str, Any]] = []
        self._routes = ReportedRoutes()
        self._finish_logged = False
        # standing bids (see auctioneer.bid_book)
        self._book = StandingBook()
        """(task, sorted robots) -> (bid, the auction it answered)."""
        self._book_tasks: set[str] = set()
        """Tasks every robot was asked to price in the last full call."""
        self._stale: set[str] = set()
        """Robots whose schedules changed since they last priced (their bids are dropped)."""
        self._need_full_call = True
        self._calls = CallChain()
        """The last ordinary call, which the next may carry only the changes since (``since``)."""
        self._floors: dict[str, float] = {}
        """robot -> its floor in the book (auctioneer.floors): what its unpriced tasks cost at least."""
        self._deepen: set[str] = set()
        """Robots whose floor stopped the last clearing: they price more in the next call."""
        self._pair_floors = PairFloorBook()
        """The pair floors that stand (auctioneer.pair_floors)."""
        self._pair_asks: list[StandingPairFloor] = []
        """The pair floors that stopped the last clearing: the next call asks for their bids."""
        # trading (see auctioneer.trading)
        self._trades: dict[str, TradeRound] = {}
        self._trade: TradeRound | None = None
        self._quotes: dict[str, tuple[TradeQuote, frozenset[str]]] = {}
        """robot -> (its standing quote, the tasks of the call it answered)."""
        self._quote_stale: set[str] = set()
        self._quote_columns = QuoteColumns()
        """The standing quotes' insert and swap prices as columns (auctioneer.trade_columns)."""
        self._single_tasks: dict[str, bool] = {}
        """task -> whether one robot may do it (static)."""
        self._trade_caps = market.trade_caps
        """Trade calls carry ``insert_cap`` (``MarketConfig.trade_caps``); off for good once a
        cap was short."""
        self._ends: dict[str, float] = {}
        """Per robot, what its value (s, under ``makespan``) is expected to be at most: its
        value after the last trade round's moves, raised by every award since (its price and
        plan finish); what the next trade call's cap is made of (:mod:`auctioneer.trade_caps`)."""
        self._trade_dirty = False
        self._quiet_trade_rounds = 0
        self._swap_phase = False
        """Trade rounds quote swaps beyond ``swap_limit``: single moves stalled (``swaps_after_stall``)."""
        self._traded: list[dict[str, Any]] = []
        self._team_trades: dict[str, TeamTrade] = {}
        self._team_trade: TeamTrade | None = None
        self._team_dirty = False
        # standing answers of the last re-auction: they hold until a robot's schedule changes
        self._team_quotes: dict[str, TradeQuote] = {}
        self._team_book: dict[tuple[str, tuple[str, ...]], BookedBid] = {}
        self._team_held: dict[str, tuple[str, ...]] = {}
        self._team_stale: set[str] = set()
        self._joint_todo: list[tuple[str, ...]] = []
        self._recreate_dirty = False
        """A schedule changed since the last recreation (``recreate``)."""
        self._ruins: list[tuple[str, ...]] | None = None
        """String ruins still to try on this plan (:mod:`auctioneer.string_ruins`); ``None``:
        not found yet since a schedule last changed."""
        self._line_seeds: dict[tuple[str, ...], Script] = {}
        """The line shifts among :attr:`_ruins` (:mod:`auctioneer.line_shifts`): ruin -> its seeded plan."""
        self._recreated: tuple[tuple[str, ...], int] | None = None
        """The tasks of the last recreation and how many tasks had started then: the same again
        would recreate the same plan (every one of them is released, the rest is unchanged)."""
        """Groups of held team tasks (two whose teams share a robot) still to re-auction jointly
        since the last plain re-auction opened (``joint_team_trades``)."""
        self.msg_prefix = "m"
        """What goes before the sequence number in our message ids (a live driver sets an
        incarnation here, see :mod:`protocol.authority`)."""
        self.journal = False
        """Put a :class:`~protocol.actions.Persist` of each event first in its actions."""
        self.term = 1
        """The fencing term on our messages: this life of the ledger (``Resumed`` sets it)."""
        self._resync = ResyncWait()
        """The robots a restart waits for (:mod:`auctioneer.resync`)."""

    # ------------------------------------------------------------------ public view

    @property
    def finished(self) -> bool:
        """Every task is done, failed or cancelled."""
        return all(state in TERMINAL_TASK_STATES for state, count in self._in_state.items() if count)

    @property
    def refusals(self) -> dict[str, int]:
        """How many messages were refused, by reason code."""
        return dict(sorted(self._refusals.items()))

    @property
    def round_state(self) -> RoundState | None:
        """The current (or last) auction round's state; ``None`` before the first round."""
        return None if self._round is None else self._round.state

    @property
    def current_auction(self) -> str | None:
        return None if self._round is None else self._round.auction_id

    @property
    def deliberation(self) -> str | None:
        """What the market is busy with: ``"joining"`` until the market opens (robots are
        announcing themselves), then the auction round or trade round under way (its id) until
        it is settled (every award acknowledged or withdrawn, every trade move done); ``None``
        while the market waits for nothing but time.  (A live driver may stop the market clock
        meanwhile, so that this takes no market time, as in the simulator.)"""
        if not self._market_open:
            return "joining"
        rnd, trade = self._round, self._trade
        if rnd is not None and rnd.state is not RoundState.CLOSED:
            return rnd.auction_id
        if self._settling is not None:
            return self._settling.auction_id
        if trade is not None and trade.state != "closed":
            return trade.trade_id
        team = self._team_trade
        if team is not None and team.state != "closed":
            return team.trade_id
        return None

    @property
    def alive_robots(self) -> tuple[str, ...]:
        return self._roster.alive()

    def task_state(self, task_id: str) -> TaskState:
        return self._tasks[task_id].state

    def task_team(self, task_id: str) -> tuple[str, ...]:
        award = self._tasks[task_id].award
        return () if award is None else award.plan.robots

    # ------------------------------------------------------------------ driving

    def start(self, now: float) -> list[Action]:
        """Release the tasks due now, arm release / cancellation / join timers."""
        if self._started:
            raise LocalProtocolError("started_twice", "Auctioneer.start() called twice")
        self._started = True
        self._now = now
        out: list[Action] = [
            Log(
                level="info",
                event="market_start",
                detail={
                    "swarm": self.swarm,
                    "tasks": list(self._tasks),
                    "robots": list(self._roster.robots),
                    "objective": self.market.objective,
                    "clearing": self.market.clearing,
                },
            )
        ]
        for rec in self._tasks.values():
            if rec.task.release_at <= now:
                self._move(rec, TaskEvent.RELEASE, out)
            else:
                out.append(StartTimer(name=release_timer(rec.task.id), at=rec.task.release_at))
        for task_id, at in self._cancellations.items():
            if at <= now:
                self._cancel(self._tasks[task_id], now, out)
            else:
                out.append(StartTimer(name=cancel_timer(task_id), at=at))
        if not self.finished:
            out.append(StartTimer(name=JOIN_TIMER, at=now + self.market.join_timeout))
        self._after(now, out)
        return self._journaled(None, now, out, durable=True)

    def _journaled(self, event: Event | None, now: float, out: list[Action], durable: bool) -> list[Action]:
        if not self.journal:
            return out
        return [Persist(record=record_of(event, now), durable=durable), *out]

    def replay(self, records: Iterable[str]) -> list[Action]:
        """Rebuild the state of an earlier life from its journal ``records`` (in order; the first
        is its start).  Nothing is sent: the earlier life did that.  Returns the timers that
        life left armed (``StartTimer`` at their due times, some maybe past) for the driver to
        arm again.  A record that cannot be read raises :class:`~auctioneer.journal.JournalError`.
        """
        journal, self.journal = self.journal, False
        armed: dict[str, float] = {}
        try:
            for index, record in enumerate(records):
                entry = entry_of(record)
                if entry.event is None:
                    actions = self.start(entry.at)
                elif index == 0:
                    raise LocalProtocolError("replay_without_start", "the first journal record is no start")
                else:
                    if isinstance(entry.event, TimerFired):
                        armed.pop(entry.event.name, None)
                    actions = self.handle(entry.event, entry.at)
                for action in actions:
                    if isinstance(action, StartTimer):
                        armed[action.name] = action.at
                    elif isinstance(action, CancelTimer):
                        armed.pop(action.name, None)
        finally:
            self.journal = journal
        return [StartTimer(name=name, at=at) for name, at in armed.items()]

    def handle(self, event: Event, now: float) -> list[Action]:
        """React to one decoded message or local event at market time ``now`` (s).

        Never raises on anything a peer can send: what the rules do not allow is refused (logged
        and counted).
        """
        if not self._started:
            raise LocalProtocolError("not_started", "Auctioneer.handle() before start()")
        now = max(now, self._now)  # a driver's clock may jitter; market time never runs back
        self._now = now
        out: list[Action] = []
        self._refusal_lines.begin()
        try:
            self._dispatch(event, now, out)
        except Refuse as refusal:
            if isinstance(event, TaskProgress) and event.resent:
                # a report sent again after our restart: we had it, or it no longer matters
                out.append(
                    Log(
                        level="debug",
                        event="resent_report_dropped",
                        detail={"task": event.task_id, "robot": event.sender, "reason": refusal.reason},
                    )
                )
            else:
                self._refuse(event, refusal.reason, refusal.detail, out)
        summary = self._refusal_lines.summary(
            getattr(event, "kind", type(event).__name__),
            getattr(event, "sender", ""),
            getattr(event, "msg_id", ""),
        )
        if summary is not None:
            out.append(summary)
        self._after(now, out)
        return self._journaled(event, now, out, durable=any(isinstance(a, Send) for a in out))

    def _dispatch(self, event: Event, now: float, out: list[Action]) -> None:
        if isinstance(event, TimerFired):
            self._on_timer(event.name, now, out)
        elif isinstance(event, PeerJoined):
            self._on_peer_joined(event.robot, now, out)
        elif isinstance(event, PeerLost):
            self._on_peer_lost(event.robot, now, out)
        elif isinstance(event, Rejected):
            raise Refuse(event.code, event.reason)
        elif isinstance(event, Resumed):
            self._on_resumed(event, now, out)
        else:
            if event.swarm != self.swarm:
                raise Refuse("wrong_swarm", f"message for swarm {event.swarm!r}, this is {self.swarm!r}")
            if isinstance(event, RobotState):
                self._on_robot_state(event, now, out)
            elif isinstance(event, Bids | TeamReply | TradeQuote | ReleaseAck | AwardAck) and (
                self._team_trade_of(event)
            ):
                self._on_team_trade_message(event, now, out)
            elif isinstance(event, Bids):
                self._on_bids(event, now, out)
            elif isinstance(event, TeamReply):
                if self._each_answer(event, lambda answer: self._on_team_reply(event, answer, now, out), out):
                    self._maybe_clear_early(now, out)
            elif isinstance(event, AwardAck):
                if event.auction_id in self._trades:
                    self._on_trade_ack(event, now, out)
                else:
                    self._on_ack(event, now, out)
            elif isinstance(event, TradeQuote):
                self._on_trade_quote(event, now, out)
            elif isinstance(event, ReleaseAck):
                self._on_release_ack(event, now, out)
            elif isinstance(event, TaskProgress):
                self._on_progress(event, now, out)
            elif isinstance(event, SyncReport):
                self._on_sync_report(event, now, out)
            else:
                raise Refuse("unexpected_kind", f"the auctioneer does not accept {event.kind!r} messages")

    # ------------------------------------------------------------------ restart

    def _on_resumed(self, event: Resumed, now: float, out: list[Action]) -> None:
        """Take up a new life (see the module docstring, 5.)."""
        if event.term <= self.term:
            raise Refuse("stale_term", f"resumed at term {event.term}, already at term {self.term}")
        self.term = event.term
        up = set(event.alive)
        for robot in [r for r in self.alive_robots if r not in up]:
            self._on_peer_lost(robot, now, out)  # its token went while we were away
        rnd = self._round
        interrupted = None
        if rnd is not None and rnd.state is RoundState.ANNOUNCED:
            # the bids sent while we were away are lost: end the round, idle for nobody
            interrupted = rnd.auction_id
            out.append(CancelTimer(name=deadline_timer(rnd.auction_id)))
            self._move_round(rnd, RoundEvent.DEADLINE, out)
            self._move_round(rnd, RoundEvent.NOTHING_TO_AWARD, out)
            self._need_full_call = True
        elif rnd is not None and rnd.state is RoundState.AWARDING:
            out.append(StartTimer(name=ack_timer(rnd.auction_id), at=now + self.market.ack_timeout))
        if self._settling is not None:  # the awards the interrupted round was priced after
            out.append(
                StartTimer(name=ack_timer(self._settling.auction_id), at=now + self.market.ack_timeout)
            )
        trade = self._trade
        if trade is not None and trade.state == "quoting":
            trade.state = "closed"
            out.append(CancelTimer(name=trade_timer(trade.trade_id)))
        elif trade is not None and trade.state == "moving":
            out.append(StartTimer(name=trade_ack_timer(trade.trade_id), at=now + self.market.ack_timeout))
        team = self._team_trade
        if team is not None and team.state == "quoting":
            team.state = "closed"  # its quotes and bids came from the last life: ask again later
            self._team_dirty = True
            self._recreate_dirty = True
            self._ruins = None
            out.append(CancelTimer(name=team_trade_timer(team.trade_id)))
        elif team is not None and team.state in ("releasing", "awarding"):
            out.append(StartTimer(name=team_ack_timer(team.trade_id), at=now + self.market.ack_timeout))
        if self._resync.begin(self.alive_robots):
            out.append(self._send(BROADCAST, Resync))
            out.append(StartTimer(name=RESYNC_TIMER, at=now + self.market.ack_timeout))
        out.append(
            Log(
                level="info",
                event="market_resumed",
                detail={
                    "term": self.term,
                    "robots": sorted(self._resync.pending),
                    "interrupted_auction": interrupted,
                    "statuses": dict(Counter(r.state.value for r in self._tasks.values())),
                },
            )
        )

    def _on_sync_report(self, msg: SyncReport, now: float, out: list[Action]) -> None:
        """Reconcile what robot ``msg.sender`` holds with what the market gives it."""
        self._roster.alive_sender(msg.sender)
        self._resync.take(msg, self.term)
        sender = msg.sender
        reported = {h.task_id: h for h in msg.held}
        cancelled: list[str] = []
        for holding in msg.held:
            rec = self._tasks.get(holding.task_id)
            award = None if rec is None else rec.award
            if not holds_current(rec, sender, holding):
                if holding.status != "done":  # it works on a task that is not (or no longer) its own
                    cancelled.append(holding.task_id)
                    out.append(
                        self._send(
                            sender,
                            CancelTask,
                            task_id=holding.task_id,
                            reason="not yours: the auctioneer restarted and took it back",
                        )
                    )
                continue
            assert award is not None
            if sender not in award.acks:  # its ack was lost while we were away
                ack = AwardAck(
                    swarm=self.swarm,
                    sender=sender,
                    msg_id=msg.msg_id,
                    auction_id=award.auction_id,
                    task_id=holding.task_id,
                    accepted=True,
                )
                try:
                    if award.auction_id in self._trades:
                        self._on_trade_ack(ack, now, out)
                    else:
                        self._on_ack(ack, now, out)
                except Refuse as refusal:
                    out.append(
                        Log(
                            level="debug",
                            event="sync_ack_dropped",
                            detail={"task": holding.task_id, "robot": sender, "reason": refusal.reason},
                        )
                    )
        missing = [
            rec
            for rec in self._tasks.values()
            if rec.state in HELD_TASK_STATES
            and rec.award is not None
            and sender in rec.award.plan.robots
            and rec.task.id not in reported
            and sender not in rec.done
        ]
        for rec in missing:  # the award never reached it, or it refused and the answer was lost
            self._withdraw(
                rec,
                TaskEvent.REPORTED_FAILED,
                cause="lost_in_restart",
                detail=f"{sender} does not hold it after the auctioneer restarted",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
        self._resync.answered(sender)
        out.append(
            Log(
                level="info",
                event="robot_resynced",
                detail={
                    "robot": sender,
                    "held": sorted(reported),
                    "cancelled": cancelled,
                    "reauctioned": [rec.task.id for rec in missing],
                },
            )
        )

    # ------------------------------------------------------------------ robots

    def _on_robot_state(self, msg: RobotState, now: float, out: list[Action]) -> None:
        if self._roster.on_state(msg, now, out):
            self._need_full_call = True  # a newcomer has no bids in the book
            self._calls.restart()  # nor the tasks of the earlier calls
        if not self._market_open and self._roster.every_expected_joined():
            self._open_market(now, out)

    def _on_peer_joined(self, robot_id: str, now: float, out: list[Action]) -> None:
        robot = self._roster.on_token(robot_id)
        if robot is not None:
            self._rejoin(robot, now, out)

    def _rejoin(self, robot: RobotRecord, now: float, out: list[Action]) -> None:
        """A lost robot is back: it may still hold tasks that were re-auctioned; drop them."""
        self._need_full_call = True  # its bids were dropped while it was lost
        self._calls.restart()  # and it may have lost its memory of the calls
        for task_id in sorted(robot.orphaned):
            out.append(
                self._send(robot.id, CancelTask, task_id=task_id, reason="re-auctioned after you were lost")
            )
        out.append(
            Log(
                level="info",
                event="robot_rejoined",
                detail={"robot": robot.id, "cancelled": sorted(robot.orphaned)},
            )
        )
        robot.orphaned.clear()

    def _on_peer_lost(self, robot_id: str, now: float, out: list[Action]) -> None:
        robot = self._roster.on_token_gone(robot_id, now, out)
        if robot is None:
            return
        held = [
            rec
            for rec in self._tasks.values()
            if rec.state in HELD_TASK_STATES and rec.award is not None and robot_id in rec.award.plan.robots
        ]
        out.append(
            Log(
                level="warning",
                event="robot_lost",
                detail={"robot": robot_id, "tasks": [rec.task.id for rec in held]},
            )
        )
        for rec in self._tasks.values():
            wait = rec.box_wait
            if wait is not None and robot_id in wait.awaited and rec.state is TaskState.PENDING:
                wait.awaited.discard(robot_id)  # its report will not come
                if robot_id in wait.reporters:
                    wait.unplaced = f"{robot_id} was lost at {now:.6g} s before it said where it left the box"
                if not wait.awaited:
                    out.append(CancelTimer(name=f"boxwait:{rec.task.id}"))
                    self._place_box(rec, now, out)
        for rec in held:
            robot.orphaned.add(rec.task.id)
            self._withdraw(
                rec,
                TaskEvent.ROBOT_LOST,
                cause="robot_lost",
                detail=f"{robot_id} lost",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
        self._maybe_clear_early(now, out)  # a lost robot's bids are not awaited

    # ------------------------------------------------------------------ the market

    def _open_market(self, now: float, out: list[Action]) -> None:
        self._market_open = True
        out.append(CancelTimer(name=JOIN_TIMER))
        joined = [r.id for r in self._roster.robots.values() if r.joined_at is not None]
        missing = [r.id for r in self._roster.robots.values() if r.expected and r.joined_at is None]
        out.append(Log(level="info", event="market_open", detail={"robots": joined, "missing": missing}))

    def _on_timer(self, name: str, now: float, out: list[Action]) -> None:
        kind, _, arg = name.partition(":")
        rnd = self._round
        if name == JOIN_TIMER:
            if not self._market_open:
                self._open_market(now, out)
        elif name == RESYNC_TIMER:
            self._resync.on_timer(out)
        elif kind == "deadline" and rnd is not None and rnd.auction_id == arg:
            if rnd.state is RoundState.ANNOUNCED and self._settling is not None:
                rnd.overdue = True  # the awards it was priced after are not all settled yet
            elif rnd.state is RoundState.ANNOUNCED:
                self._clear_round(rnd, now, out)
        elif kind == "acks" and self._settling is not None and self._settling.auction_id == arg:
            self._ack_timeout(self._settling, now, out)
        elif kind == "acks" and rnd is not None and rnd.auction_id == arg:
            if rnd.state is RoundState.AWARDING:
                self._ack_timeout(rnd, now, out)
        elif kind == "release" and arg in self._tasks:
            rec = self._tasks[arg]
            if rec.state is TaskState.PENDING:
                self._move(rec, TaskEvent.RELEASE, out)
                out.append(Log(level="info", event="task_released", detail={"task": arg}))
        elif kind == "cancel" and arg in self._tasks:
            self._cancel(self._tasks[arg], now, out)
        elif kind == "boxwait" and arg in self._tasks:
            rec = self._tasks[arg]
            if rec.box_wait is not None and rec.state is TaskState.PENDING:
                self._place_box(rec, now, out)
        elif kind == "trade" and self._trade is not None and self._trade.trade_id == arg:
            if self._trade.state == "quoting":
                self._clear_trade(self._trade, now, out)
        elif kind == "tacks" and self._trade is not None and self._trade.trade_id == arg:
            self._trade_ack_timeout(self._trade, now, out)
        elif kind in ("trade", "tacks"):
            pass  # a stale timer of an earlier trade round
        elif kind in ("pairs", "packs"):
            team = self._team_trade
            if team is not None and team.trade_id == arg:
                self._on_team_trade_timer(team, kind, now, out)
        elif kind in ("deadline", "acks"):
            pass  # a stale timer of an earlier round
        else:
            out.append(Log(level="warning", event="unknown_timer", detail={"name": name}))

    def _after(self, now: float, out: list[Action]) -> None:
        """What follows any event: settle the round, give up the impossible, start a round."""
        settling = self._settling
        if settling is not None and (
            settling.state is not RoundState.AWARDING or all(a.resolved for a in settling.awards.values())
        ):
            self._settle(settling, out)
            self._settling = None
            overdue = self._round
            if overdue is not None and overdue.overdue and overdue.state is RoundState.ANNOUNCED:
                self._clear_round(overdue, now, out)
        rnd = self._round
        if (
            rnd is not None
            and rnd.state is RoundState.AWARDING
            and all(a.resolved for a in rnd.awards.values())
        ):
            self._settle(rnd, out)
        self._maybe_clear_early(now, out)
        trade = self._trade
        if trade is not None and trade.state == "moving" and all(m.resolved for m in trade.moves.values()):
            self._close_trade(trade, out)
        team = self._team_trade
        self._settle_team_trade(now, out)
        self._resync.prune(self.alive_robots, self.term, out)
        if self._market_open and not self._resync.waiting:
            self._give_up_impossible(out)
            idle = (
                (rnd is None or rnd.state is RoundState.CLOSED)
                and self._settling is None
                and (trade is None or trade.state == "closed")
                and (team is None or team.state == "closed")
            )
            if idle and self._in_state[TaskState.OPEN]:
                self._quiet_trade_rounds = 0
                self._swap_phase = False  # new work: single moves first again
                self._start_round(now, out)
            elif idle and self.market.trading:
                if self._trade_dirty:
                    self._start_trade(now, out)
                quiet = self._trade is None or self._trade.state == "closed"
                if quiet and not self._release_pending():
                    # no single-task trade under way: re-auction the held team tasks, then
                    # (once that moves nothing) pairs of them jointly, then recreate them all
                    if self.market.team_trading and self._team_dirty:
                        self._start_team_trade(now, out)
                    elif self.market.team_trading and self._joint_todo:
                        self._start_joint_trade(now, out)
                    elif self.market.recreate_in_use and self._recreate_dirty:
                        self._start_recreation(now, out)
                    if self.market.recreate_in_use and self._team_trade is team and self._ruins != []:
                        self._start_string_ruin(now, out)  # nothing else opened: a string ruin
        if self.finished and not self._finish_logged:
            self._finish_logged = True
            out.append(
                Log(
                    level="info",
                    event="market_finished",
                    detail={
                        "makespan": self._makespan(),
                        "total_time": total_time(self._tasks.values()),
                        "statuses": dict(Counter(r.state.value for r in self._tasks.values())),
                    },
                )
            )

    def _settle(self, rnd: AuctionRound, out: list[Action]) -> None:
        """Every award of ``rnd`` was acknowledged or withdrawn (or its ack timeout closed it)."""
        if rnd.state is RoundState.AWARDING:
            out.append(CancelTimer(name=ack_timer(rnd.auction_id)))
            self._move_round(rnd, RoundEvent.SETTLED, out)

    def _give_up_impossible(self, out: list[Action]) -> None:
        alive = len(self.alive_robots)
        if alive >= self._most_needed:
            return  # every task has a team size the swarm can field
        for rec in self._tasks.values():
            if rec.state is not TaskState.OPEN:
                continue
            reason = impossible_reason(rec.task, self.market.team_bids, alive)
            if reason is not None:
                self._fail(rec, reason, out)

    def _next_auction_id(self) -> str:
        return f"a{len(self._rounds) + 1}"

    def _start_round(self, now: float, out: list[Action], after_awards: tuple[str, ...] = ()) -> None:
        """Open the next round for every open task (``after_awards``: see ``CallForBids``)."""
        task_ids = tuple(tid for tid, rec in self._tasks.items() if rec.state is TaskState.OPEN)
        floors = self._floors_for(task_ids)
        repricing, deepen = self._repricing(task_ids, now + self.market.bid_window, floors > 0)
        asks, self._pair_asks = tuple(self._pair_asks), []
        number = len(self._rounds) + 1
        rnd = AuctionRound(
            auction_id=self._next_auction_id(),
            number=number,
            deadline=now + self.market.bid_window,
            task_ids=task_ids,
            repricing=repricing,
            floors=floors,
            deepen=deepen,
            asked=frozenset(repricing or self.alive_robots),
            after_awards=after_awards,
            pair_floors=self.market.pair_floors_in_use,
            price_pairs=asks,
        )
        self._round = self._rounds[rnd.auction_id] = rnd
        # a robot that prices a call drops every earlier offer, its trade quotes' too: they no
        # longer stand (a trade on one would be refused, "no bid on record", and re-auctioned)
        self._quote_stale.update(rnd.asked)
        for tid in task_ids:
            self._tasks[tid].auction_id = rnd.auction_id
        since, dropped, listed = self._calls.changes(rnd.auction_id, task_ids, self.term)
        out.append(
            self._send(
                BROADCAST,
                CallForBids,
                auction_id=rnd.auction_id,
                round=number,
                tasks=tuple(self._tasks[tid].task for tid in listed),
                since=since,
                dropped=dropped,
                deadline=rnd.deadline,
                objective=self.market.objective,
                team_bids=self.market.team_bids,
                robots=self.alive_robots,
                repricing=repricing,
                after_awards=after_awards,
                floors=floors,
                deepen=deepen,
                pair_floors=rnd.pair_floors,
                price_pairs=tuple(PairAsk(task_id=f.task_id, robots=(f.inviter, f.partner)) for f in asks),
            )
        )
        out.append(StartTimer(name=deadline_timer(rnd.auction_id), at=rnd.deadline))
        out.append(
            Log(
                level="info",
                event="round_open",
                detail={
                    "auction": rnd.auction_id,
                    "tasks": list(task_ids),
                    "deadline": rnd.deadline,
                    "repricing": list(repricing),
                    "after_awards": list(after_awards),
                    **({"floors": floors, "deepen": list(deepen)} if floors else {}),
                    **({"price_pairs": [[f.task_id, f.inviter, f.partner] for f in asks]} if asks else {}),
                },
            )
        )

    def _repricing(
        self, task_ids: tuple[str, ...], clears_at: float, floors: bool
    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Who prices in the next round, and who of them deepens (``CallForBids.deepen``):
        ``()`` (everybody, the book starts afresh) unless bids stand, every open task was in the
        last full call and some robots' schedules changed or floors stopped the last clearing;
        then just those robots (the standing bids and floors of the changed ones are dropped).
        A call without ``floors`` after one with them starts afresh too.  A pair's plan has a
        fixed meeting: a standing pair bid that would start before the round clears (at
        ``clears_at``, s) is stale too (live rounds take market time)."""
        for bid in self._book.pairs():
            if bid.plan.start_time < clears_at - 1e-6:
                self._stale.update(bid.plan.robots)
        for pair_floor in self._pair_floors:  # a floor stands for a bid, whose plan would start then
            if pair_floor.start_time < clears_at - 1e-6:
                self._stale.update((pair_floor.inviter, pair_floor.partner))
        stale = tuple(sorted(r for r in self._stale if self._roster.robots[r].alive))
        deepen = tuple(
            sorted(r for r in self._deepen if self._roster.robots[r].alive and r not in self._stale)
        )
        self._pair_asks = [
            f
            for f in self._pair_asks
            if f.inviter not in self._stale
            and f.partner not in self._stale
            and self._roster.robots[f.inviter].alive
            and self._roster.robots[f.partner].alive
        ]
        inviters = {f.inviter for f in self._pair_asks}
        full = (
            not self.market.standing_bids
            or self._need_full_call
            or not (stale or deepen or inviters)
            or not set(task_ids) <= self._book_tasks
            or (bool(self._floors) and not floors)
        )
        self._stale.clear()
        self._deepen.clear()
        if full:
            self._need_full_call = False
            self._book.clear()
            self._floors.clear()
            self._pair_floors.clear()
            self._pair_asks = []
            self._book_tasks = set(task_ids)
            return (), ()
        changed = set(stale)
        self._book.drop_robots(changed)
        self._pair_floors.drop_robots(changed)
        for robot in stale:
            self._floors.pop(robot, None)
        return tuple(sorted(changed.union(deepen, inviters))), deepen

    def _floors_for(self, task_ids: tuple[str, ...]) -> int:
        """``CallForBids.floors`` of a call for ``task_ids``: ``MarketConfig.floors_in_use``, but 0 while
        a team may bid for one of them (floors are for single-robot tasks only)."""
        if not self.market.floors_in_use or any(self._team_task(tid) for tid in task_ids):
            return 0
        return self.market.floors_in_use

    # ------------------------------------------------------------------ bids

    def _round_for(self, auction_id: str, event: RoundEvent, now: float) -> AuctionRound:
        rnd = self._rounds.get(auction_id)
        if rnd is None:
            raise Refuse("unknown_auction", f"no auction {auction_id!r}")
        if rnd is not self._round:
            raise Refuse("closed_auction", f"auction {auction_id!r} is closed")
        try:
            next_round_state(rnd.state, event)
        except TransitionRefused as refused:
            raise Refuse(refused.reason, f"auction {auction_id!r} is {rnd.state}") from None
        if event in (RoundEvent.BID, RoundEvent.TEAM_REPLY) and now > rnd.deadline:
            raise Refuse(
                "late_bid" if event is RoundEvent.BID else "late_team_reply",
                f"arrived at {now:.6g} s, after the deadline {rnd.deadline:.6g} s",
            )
        return rnd

    def _task_in_round(self, task_id: str, rnd: AuctionRound, event: TaskEvent) -> TaskRecord:
        rec = self._tasks.get(task_id)
        if rec is None:
            raise Refuse("unknown_task", f"no task {task_id!r}")
        if task_id not in rnd.task_ids:
            raise Refuse("task_not_in_auction", f"task {task_id!r} is not in auction {rnd.auction_id!r}")
        self._check_allowed(rec, event)
        return rec

    def _check_allowed(self, rec: TaskRecord, event: TaskEvent) -> None:
        try:
            next_task_state(rec.state, event)
        except TransitionRefused as refused:
            raise Refuse(refused.reason, f"task {rec.task.id!r} is {rec.state}") from None

    def _on_bids(self, frame: Bids, now: float, out: list[Action]) -> None:
        """Each bid of ``frame`` on its own (a refusal refuses that bid alone), then, in its last
        frame (``more=False``), the end of the sender's bidding in the round."""
        self._each_bid(frame, lambda bid: self._on_bid(bid, now, out), out)
        if frame.pair_floors:
            self._on_pair_floors(frame, now, out)
        if not frame.more:
            self._roster.alive_sender(frame.sender)
            rnd = self._round_for(frame.auction_id, RoundEvent.BID, now)
            rnd.done[frame.sender] = frame.total
            if rnd.floors:
                rnd.floor_of[frame.sender] = frame.floor
            elif frame.floor is not None:
                raise Refuse(
                    "floor_not_asked", f"a floor in auction {rnd.auction_id!r}, which asked for none"
                )

    def _on_pair_floors(self, frame: Bids, now: float, out: list[Action]) -> None:
        """Take the pair floors of ``frame`` (each checked on its own, a bad one logged and left
        out: the pair then simply has no bid); their consents are checked at clearing."""
        rnd = self._round_for(frame.auction_id, RoundEvent.BID, now)
        if not rnd.pair_floors:
            raise Refuse(
                "pair_floor_not_asked", f"a pair floor in auction {rnd.auction_id!r}, which asked for none"
            )
        for item in frame.pair_floors:
            rec = self._tasks.get(item.task_id)
            partner = self._roster.robots.get(item.partner)
            problem = ""
            if rec is None or item.task_id not in rnd.task_ids:
                problem = "not a task of the round"
            elif 2 not in team_sizes(rec.task, self.market.team_bids):
                problem = "not a pair task"
            elif partner is None or not partner.alive or item.partner == frame.sender:
                problem = "no such partner"
            elif max(item.floor, item.start_time) > MAX_PLAN_SECONDS:
                problem = "out of range"
            if problem:
                out.append(
                    Log(
                        level="warning",
                        event="pair_floor_refused",
                        detail={"sender": frame.sender, "task": item.task_id, "reason": problem},
                    )
                )
                continue
            pair_floor = StandingPairFloor(
                item.task_id, frame.sender, item.partner, item.floor, item.start_time, rnd.auction_id
            )
            rnd.floors_in[pair_floor.key] = pair_floor

    def _each_bid(self, frame: Bids, handle: Callable[[BookedBid], None], out: list[Action]) -> None:
        """``handle`` every bid of ``frame`` on its own: a refusal refuses that bid alone."""
        for item in frame.bids:
            bid = BookedBid.of(frame, item)
            try:
                handle(bid)
            except Refuse as refusal:
                self._refuse(bid, refusal.reason, refusal.detail, out)

    def _on_bid(self, bid: BookedBid, now: float, out: list[Action]) -> None:
        sender = self._roster.alive_sender(bid.sender)
        rnd = self._round_for(bid.auction_id, RoundEvent.BID, now)
        rnd.received[bid.sender] += 1
        rnd.bids_by[bid.sender] += 1
        allowed = len(rnd.task_ids) * self.market.max_bids_per_task
        if rnd.bids_by[bid.sender] > allowed:
            raise Refuse(
                "too_many_bids",
                f"{bid.sender!r} sent more than {allowed} bids in auction {rnd.auction_id!r}",
            )
        rec = self._task_in_round(bid.task_id, rnd, TaskEvent.BID)
        plan = bid.plan
        if bid.sender not in plan.robots:
            raise Refuse("sender_not_bidder", f"{bid.sender!r} bid for {list(plan.robots)} without itself")
        if len(set(plan.robots)) != len(plan.robots):
            raise Refuse("pair_repeats_robot", f"plan names {plan.robots[0]!r} twice")
        sizes = team_sizes(rec.task, self.market.team_bids)
        if len(plan.robots) not in sizes:
            if len(plan.robots) > 1 and not self.market.team_bids:
                raise Refuse("team_bids_disabled", "this market takes single-robot bids only")
            raise Refuse(
                "wrong_team_size",
                f"a {rec.task.kind} task {rec.task.id!r} takes {' or '.join(map(str, sorted(sizes)))}"
                f" robot(s), the bid names {len(plan.robots)}",
            )
        for robot_id in plan.robots:
            robot = self._roster.robots.get(robot_id)
            if robot is None or not robot.alive:
                raise Refuse("bidder_not_alive", f"plan names {robot_id!r}, who is not alive")
        if not sender.available:
            raise Refuse("sender_unavailable", f"{bid.sender!r} reported it takes no new work")
        if plan.finish_time < plan.start_time:
            raise Refuse(
                "inconsistent_plan",
                f"plan finishes at {plan.finish_time} s, before it starts at {plan.start_time} s",
            )
        if max(bid.price, plan.finish_time) > MAX_PLAN_SECONDS:
            raise Refuse("price_out_of_range", f"price {bid.price} s / finish {plan.finish_time} s")
        key = (rec.task.id, tuple(sorted(plan.robots)))
        if key in rnd.bids or key in self._book:
            raise Refuse(
                "duplicate_bid",
                f"{list(key[1])} already bid for {rec.task.id!r} in auction {rnd.auction_id!r}",
            )
        declined = rnd.declined.get((rec.task.id, bid.sender), set())
        for partner in (r for r in plan.robots if r != bid.sender):  # every partner of a team
            if partner in declined:
                raise Refuse(
                    "pair_without_consent",
                    f"{partner!r} declined {bid.sender!r}'s invitation for {rec.task.id!r}",
                )
        rnd.bids[key] = bid
        self._move(rec, TaskEvent.BID, out)
        out.append(
            Log(
                level="debug",
                event="bid",
                detail={
                    "auction": rnd.auction_id,
                    "task": rec.task.id,
                    "robots": list(plan.robots),
                    "price": bid.price,
                },
            )
        )

    def _maybe_clear_early(self, now: float, out: list[Action]) -> None:
        """Clear before the deadline once every robot asked has sent all its bids and every pair
        bid's and pair floor's consent has arrived (a partner's reply may come after the
        inviter's bids, live or with delayed frames)."""
        rnd = self._round
        if rnd is None or rnd.state is not RoundState.ANNOUNCED or self._settling is not None:
            return  # (a pipelined round clears only once the awards it was priced after settled)
        robots, done, received = self._roster.robots, rnd.done, rnd.received
        for r in rnd.asked:  # runs on every bid: no list, stop at the first robot still pricing
            if robots[r].alive and (r not in done or received[r] < done[r]):
                return
        asked_for = {(f.key, f.inviter) for f in rnd.price_pairs}
        invitations = chain(  # (an asked pair's consent came with its floor; a floor stands for a pair bid)
            (
                (bid.task_id, bid.sender, bid.plan.robots)
                for key, bid in rnd.bids.items()
                if (key, bid.sender) not in asked_for
            ),
            ((f.task_id, f.inviter, (f.partner,)) for f in rnd.floors_in.values()),
        )
        if any(rnd.silent_partner(*invitation) is not None for invitation in invitations):
            return  # a partner's consent is still on its way
        out.append(CancelTimer(name=deadline_timer(rnd.auction_id)))
        self._clear_round(rnd, now, out)

    def _each_answer(self, frame: TeamReply, handle: Callable[[TeamAnswer], None], out: list[Action]) -> bool:
        """``handle`` every answer of ``frame`` on its own: a refusal refuses (and counts) that
        answer alone.  Whether any answer was taken."""
        taken = False
        for answer in frame.answers:
            try:
                handle(answer)
            except Refuse as refusal:
                self._refuse(frame, refusal.reason, refusal.detail, out)
            else:
                taken = True
        return taken

    def _on_team_reply(self, msg: TeamReply, answer: TeamAnswer, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(msg.sender)
        rnd = self._round_for(msg.auction_id, RoundEvent.TEAM_REPLY, now)
        rec = self._task_in_round(answer.task_id, rnd, TaskEvent.TEAM_REPLY)
        if msg.inviter == msg.sender:
            raise Refuse("team_reply_to_self", f"{msg.sender!r} answered its own invitation")
        key = (rec.task.id, msg.inviter)
        agreed = rnd.consents.setdefault(key, set())
        declined = rnd.declined.setdefault(key, set())
        if answer.consent:
            agreed.add(msg.sender)
            declined.discard(msg.sender)
        else:
            declined.add(msg.sender)
            agreed.discard(msg.sender)
        self._move(rec, TaskEvent.TEAM_REPLY, out)

    def _clear_round(self, rnd: AuctionRound, now: float, out: list[Action]) -> None:
        self._move_round(rnd, RoundEvent.DEADLINE, out)
        # the floors this call asked to be priced give way to their bids (or to none)
        asked = {f.key: f for f in rnd.price_pairs if self._pair_floors.pop(f.key) is not None}
        for key, bid in rnd.bids.items():
            rec = self._tasks[bid.task_id]
            robots = bid.plan.robots
            if rec.state is not TaskState.OPEN or rec.auction_id != rnd.auction_id:
                continue  # cancelled or failed since the bid came in
            if not all(self._roster.robots[r].alive for r in robots):
                continue  # a bidder was lost since
            bounded = asked.get(key)
            if bounded is not None and bounded.inviter == bid.sender:
                booked_in = bounded.auction_id  # the pair's consent came with its floor: a bid of that call
            else:
                silent = rnd.silent_partner(bid.task_id, bid.sender, robots)
                if silent is not None:  # every partner of a team must have said yes
                    self._refuse(
                        bid,
                        "pair_without_consent",
                        f"no TeamReply(consent=true) from {silent!r} for {bid.sender!r}'s "
                        f"invitation to {bid.task_id!r} in auction {rnd.auction_id!r}",
                        out,
                    )
                    continue
                booked_in = rnd.auction_id
            self._book.add(
                key,
                bid,
                booked_in,
                team=self._team_task(bid.task_id),
                meeting=self._meeting_task(bid.task_id),
            )
        for robot in rnd.deepen:
            if robot not in rnd.done:
                # its frame did not come in time: the tasks it priced there (and left out of its
                # standing bids from now on) have no bid in the book, so its floor no longer
                # holds; it prices afresh in the next call
                self._book.drop_robots((robot,))
                self._floors.pop(robot, None)
                self._stale.add(robot)
        for robot, floor in rnd.floor_of.items():
            if floor is None:
                self._floors.pop(robot, None)
            else:
                self._floors[robot] = floor
        for inviter in {f.inviter for f in asked.values()} - rnd.done.keys():
            # its frame did not come in time: it prices afresh in the next call
            self._book.drop_robots((inviter,))
            self._pair_floors.drop_robots((inviter,))
            self._stale.add(inviter)
        for key, pair_floor in rnd.floors_in.items():
            rec = self._tasks[pair_floor.task_id]
            if rec.state is not TaskState.OPEN or rec.auction_id != rnd.auction_id:
                continue
            if rnd.silent_partner(pair_floor.task_id, pair_floor.inviter, (pair_floor.partner,)) is not None:
                out.append(
                    Log(
                        level="warning",
                        event="pair_floor_refused",
                        detail={
                            "sender": pair_floor.inviter,
                            "task": pair_floor.task_id,
                            "reason": f"no TeamReply(consent=true) from {pair_floor.partner!r}",
                        },
                    )
                )
                continue
            if key not in rnd.bids and key not in self._book:
                self._pair_floors.add(pair_floor)
        # the bids that may no longer win leave the book (only what changed is checked)
        working = frozenset(self._roster.working())
        self._book.settle(now, rnd.auction_id, working, self._is_open)
        self._pair_floors.settle(now, rnd.auction_id, working, self._is_open)
        winners, self._pair_asks = round_winners(
            self.market,
            self._book,
            self._pair_floors,
            self._current_objective,
            self._team_task,
            self._meeting_task,
        )
        floors = self._standing_floors()
        if floors:
            winners, deepen = floor_cut(winners, floors)
            self._deepen.update(deepen)
        with_bids = self._book.tasks
        bounded_tasks = self._pair_floors.tasks
        # a round that only asks for pairs is no round of the market without pair floors: its
        # tasks are not idle (and a full call would drop the floors it asks for)
        for tid in () if self._pair_asks else rnd.task_ids:
            rec = self._tasks[tid]
            if rec.state is not TaskState.OPEN:
                continue
            if tid in with_bids or floors or tid in bounded_tasks:  # (a floor may hide its bid)
                rec.idle_rounds = 0
                continue
            rec.idle_rounds += 1
            self._need_full_call = True  # whoever could bid for it prices again
            self._move(rec, TaskEvent.IDLE_ROUND, out)
            if rec.idle_rounds >= self.market.max_idle_rounds:
                self._fail(rec, f"no valid bid in {rec.idle_rounds} consecutive auction rounds", out)
        out.append(
            Log(
                level="info",
                event="round_cleared",
                detail={
                    "auction": rnd.auction_id,
                    "bids": len(self._book),
                    "awards": [[c.task_id, list(c.robots), c.price] for c in winners],
                    **({"deepen": sorted(self._deepen)} if rnd.floors else {}),
                    **({"pair_floors": len(self._pair_floors)} if rnd.pair_floors else {}),
                },
            )
        )
        if not winners:
            self._move_round(rnd, RoundEvent.NOTHING_TO_AWARD, out)
            return
        ack_deadline = now + self.market.ack_timeout
        after_awards = self._pipelined(winners)
        reprice_in = self._next_auction_id() if after_awards else None
        for winner in winners:
            bid, bid_auction = self._book.pop((winner.task_id, winner.team))
            rec = self._tasks[winner.task_id]
            rnd.awards[rec.task.id] = self._grant(
                rec,
                rnd.auction_id,
                bid.plan,
                bid.price,
                TaskEvent.AWARD,
                ack_deadline,
                bid_auction,
                out,
                reprice_in=reprice_in,
            )
        self._move_round(rnd, RoundEvent.AWARDS_SENT, out)
        out.append(StartTimer(name=ack_timer(rnd.auction_id), at=ack_deadline))
        if after_awards:
            # one round trip per SSI step: the next call goes out with the awards; its winners
            # price once they hold their award, and it clears once these awards are settled
            self._settling = rnd
            self._start_round(now, out, after_awards=after_awards)

    def _pipelined(self, winners: list[Candidate]) -> tuple[str, ...]:
        """The robots that price in the next round once they hold their award of this one, if
        that round goes out with the awards (``pipeline_rounds``); ``()`` if it waits for the
        acks: no task stays open, or a team may bid for an open task (partners are picked by the
        robots' states, and the winners' new states would come after the call).  Every clearing
        rule gives a robot at most one award per round (its winners' teams are disjoint), so a
        winner knows it holds all it won here once its one award with ``reprice_in`` came."""
        if not self.market.pipeline_rounds or self._resync.waiting:
            return ()
        awarded = {w.task_id for w in winners}
        still_open = [
            tid for tid, r in self._tasks.items() if r.state is TaskState.OPEN and tid not in awarded
        ]
        if not still_open or any(self._team_task(tid) for tid in still_open):
            return ()
        return tuple(sorted(r for w in winners for r in w.robots))

    def _standing_floors(self) -> dict[str, float]:
        """The floors in the book of robots that may still win (alive, taking work)."""
        return {
            r: f
            for r, f in self._floors.items()
            if self._roster.robots[r].alive and self._roster.robots[r].available
        }

    def _is_open(self, task_id: str) -> bool:
        """Whether ``task_id`` is open (a bid for it in the book may still win)."""
        return self._tasks[task_id].state is TaskState.OPEN

    def _team_task(self, task_id: str) -> bool:
        """Whether a team may bid for ``task_id`` (see ``MarketConfig.team_first``)."""
        known = self._team_tasks.get(task_id)
        if known is None:  # static (the task and the market's team_bids): once per task
            known = self._team_tasks[task_id] = (
                max(team_sizes(self._tasks[task_id].task, self.market.team_bids), default=1) > 1
            )
        return known

    def _meeting_task(self, task_id: str) -> bool:
        """Whether ``task_id`` is only a meeting (see ``MarketConfig.meetings_last``)."""
        return self._tasks[task_id].task.MEETING_ONLY

    def _current_objective(self) -> float:
        """The team objective (s) of the work awarded so far, as clearing weighs new awards."""
        awarded = [
            rec
            for rec in self._tasks.values()
            if rec.award is not None and (rec.state in HELD_TASK_STATES or rec.state is TaskState.DONE)
        ]
        if self.market.objective == "makespan":
            values = [0.0]
            for rec in awarded:
                assert rec.award is not None
                values.append(rec.award.price)
                if rec.finish_time is not None:
                    values.append(rec.finish_time)
            return max(values)
        return sum(rec.award.price for rec in awarded if rec.award is not None)

    # ------------------------------------------------------------------ trading

    def _held_unstarted(self) -> list[tuple[TaskRecord, AwardRecord]]:
        """Held, committed tasks that have not started, with their awards: what a trade may move."""
        return [
            (rec, rec.award)
            for rec in self._tasks.values()
            if rec.state is TaskState.COMMITTED
            and rec.award is not None
            and rec.award.committed
            and not rec.started
        ]

    def _tradable(self) -> list[TaskRecord]:
        """Held, committed, not started tasks that one robot does (they may move)."""
        return [
            rec
            for rec, award in self._held_unstarted()
            if len(award.plan.robots) == 1 and self._single_task(rec.task.id)
        ]

    def _single_task(self, task_id: str) -> bool:
        """Whether one robot may do ``task_id`` (static: found once per task)."""
        known = self._single_tasks.get(task_id)
        if known is None:
            known = self._single_tasks[task_id] = 1 in team_sizes(
                self._tasks[task_id].task, self.market.team_bids
            )
        return known

    def _start_trade(self, now: float, out: list[Action]) -> None:
        """Open a trade round: ask the robots whose quotes do not stand for a ``TradeQuote``."""
        self._trade_dirty = False
        tradable = self._tradable()
        alive = self._roster.working()
        if not tradable or len(alive) < 2 or self._quiet_trade_rounds >= self.market.max_trade_rounds:
            return
        task_ids = frozenset(rec.task.id for rec in tradable)
        stale = self._quote_stale
        self._quotes = {r: q for r, q in self._quotes.items() if r in alive and r not in stale}
        self._quote_stale = set()
        asked = tuple(r for r in alive if r not in self._quotes or not task_ids <= self._quotes[r][1])
        if not asked:
            return  # every quote stands: the last trade round's answer would not change
        self._quiet_trade_rounds += 1
        trade = TradeRound(
            trade_id=f"t{len(self._trades) + 1}",
            deadline=now + self.market.bid_window,
            tasks=tuple(rec.task.id for rec in tradable),
            asked=asked,
            swaps=len(tradable) <= self.market.swap_limit or self._swap_phase,
        )
        if self._trade_caps:  # a robot never awarded anything is where its state said
            known = (self._makespan(), *(self._ends.get(r, self._roster.robots[r].ready_at) for r in alive))
            trade.insert_cap = insert_cap(self.market.objective, known)
        self._trade = self._trades[trade.trade_id] = trade
        repricing = () if len(asked) == len(alive) else asked
        out += self._send_each(
            asked,
            TradeCall,
            trade_id=trade.trade_id,
            tasks=tuple(rec.task for rec in tradable),
            holders=tuple(rec.award.plan.robots[0] for rec in tradable if rec.award is not None),
            deadline=trade.deadline,
            objective=self.market.objective,
            repricing=repricing,
            improve_routes=self.market.improve_routes,
            swaps=trade.swaps,
            insert_cap=trade.insert_cap,
        )
        out.append(StartTimer(name=trade_timer(trade.trade_id), at=trade.deadline))
        out.append(
            Log(
                level="info",
                event="trade_open",
                detail={"trade": trade.trade_id, "tasks": list(trade.tasks), "asked": list(asked)},
            )
        )

    def _trade_for(self, trade_id: str) -> TradeRound:
        trade = self._trades.get(trade_id)
        if trade is None:
            raise Refuse("unknown_trade", f"no trade round {trade_id!r}")
        return trade

    def _on_trade_quote(self, msg: TradeQuote, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(msg.sender)
        trade = self._trade_for(msg.trade_id)
        if trade is not self._trade or trade.state != "quoting" or now > trade.deadline:
            raise Refuse("late_quote", f"trade round {msg.trade_id!r} no longer takes quotes")
        if msg.sender not in trade.asked:
            raise Refuse("quote_not_asked", f"{msg.sender!r} was not asked to quote in {msg.trade_id!r}")
        if msg.sender in trade.answered:
            raise Refuse("duplicate_quote", f"{msg.sender!r} already quoted in {msg.trade_id!r}")
        if (problem := quote_out_of_range(msg)) is not None:
            raise Refuse("price_out_of_range", f"{msg.sender!r}'s quote: {problem}")
        if msg.floor is not None and (trade.insert_cap is None or not msg.floor > trade.insert_cap):
            raise Refuse("floor_not_above_cap", f"{msg.sender!r}'s floor is not above the call's insert_cap")
        trade.answered.add(msg.sender)
        self._quotes[msg.sender] = (msg, frozenset(trade.tasks))
        if trade.answered >= set(trade.asked):
            self._clear_trade(trade, now, out)  # everyone asked has answered: no need to wait

    def _clear_trade(self, trade: TradeRound, now: float, out: list[Action]) -> None:
        """Choose the round's moves from the standing quotes and ask the sellers to release."""
        trade.state = "moving"
        out.append(CancelTimer(name=trade_timer(trade.trade_id)))
        alive = self._roster.working()
        moves: list[Move] = []
        if all(r in self._quotes for r in alive):  # a robot without a quote could be critical
            holders = self._single_holders()
            values = {r: self._quotes[r][0].value for r in alive}
            quotes = {r: self._quotes[r][0] for r in alive}
            release = release_prices(quotes, holders)
            insert = Lazy(lambda: insert_prices(quotes, holders))
            swap = Lazy(
                lambda: {
                    (r, p.give, p.take): p
                    for r in alive
                    for p in quotes[r].swap
                    if holders.get(p.give) == r and p.take in holders and holders[p.take] != r
                }
            )
            baseline = self._makespan() if self.market.objective == "makespan" else 0.0
            floors = {r: f for r in alive if (f := self._quotes[r][0].floor) is not None}
            short = short_floors(values, floors, self.market.objective, baseline)
            if short:
                self._cap_short(trade, short, out)
                return
            moves = choose_moves(
                values,
                release,
                insert,
                holders,
                self.market.objective,
                baseline,
                self.market.trade_threshold,
                swap,
                singles=self._quote_columns.columns(quotes, holders, release),
                swap_columns=self._quote_columns.swaps(quotes, holders),
            )
            if not moves and trade.swaps and self.market.chains:
                moves = choose_chain(
                    values, release, insert, holders, self.market.objective, baseline,
                    self.market.trade_threshold, swap,
                )  # fmt: skip
            self._ends.update(values_after(values, release, moves))
        out.append(
            Log(
                level="info",
                event="trade_cleared",
                detail={
                    "trade": trade.trade_id,
                    "moves": [[m.task_id, m.seller, m.buyer, m.quote.value] for m in moves],
                },
            )
        )
        for move in moves:
            rec = self._tasks[move.task_id]
            assert rec.award is not None
            trade.moves[move.task_id] = TradeMove(
                move=move, seller_award=rec.award, bid_trade=self._quotes[move.buyer][0].trade_id
            )
            out.append(
                self._send(
                    move.seller, Release, trade_id=trade.trade_id, task_id=move.task_id, buyer=move.buyer
                )
            )
        if moves:
            out.append(StartTimer(name=trade_ack_timer(trade.trade_id), at=now + self.market.ack_timeout))
        else:
            trade.state = "closed"
            if not trade.swaps and self.market.swaps_after_stall:
                # no single move helps any more: ask everybody again, for swaps too
                self._swap_phase = True
                self._quote_stale = set(alive)
                self._trade_dirty = True
                out.append(Log(level="info", event="trade_swaps_on", detail={"trade": trade.trade_id}))

    def _cap_short(self, trade: TradeRound, short: list[str], out: list[Action]) -> None:
        """A round whose cap was short (:mod:`auctioneer.trade_caps`): no move, and the robots
        whose floor does not clear the makespan quote again, every later call uncapped."""
        trade.state = "closed"
        self._trade_caps = False
        self._quote_stale.update(short)
        self._trade_dirty = True
        out.append(
            Log(level="warning", event="trade_cap_short", detail={"trade": trade.trade_id, "robots": short})
        )

    def _close_trade(self, trade: TradeRound, out: list[Action]) -> None:
        trade.state = "closed"
        out.append(CancelTimer(name=trade_ack_timer(trade.trade_id)))
        done = [t for t, m in trade.moves.items() if m.stage == "done"]
        out.append(Log(level="info", event="trade_closed", detail={"trade": trade.trade_id, "moved": done}))

    def _move_of(self, trade_id: str, task_id: str, sender: str, stage: str) -> TradeMove:
        move = self._trade_for(trade_id).moves.get(task_id)
        who = "seller" if stage == "release" else "buyer"
        if move is None or getattr(move.move, who) != sender:
            raise Refuse("not_in_trade", f"{sender!r} is not the {who} of {task_id!r} in {trade_id!r}")
        return move

    def _on_release_ack(self, msg: ReleaseAck, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(msg.sender)
        move = self._move_of(msg.trade_id, msg.task_id, msg.sender, "release")
        rec = self._tasks[msg.task_id]
        still_held = rec.award is move.seller_award and rec.state is TaskState.COMMITTED
        if move.stage != "release" or not still_held:
            if msg.accepted and rec.award is move.seller_award and rec.state in HELD_TASK_STATES:
                # released after the move was given up (its ack came too late): nobody holds it
                self._withdraw(
                    rec,
                    TaskEvent.REPORTED_FAILED,
                    cause="released_late",
                    detail=f"{msg.sender} released it after the trade gave up",
                    now=now,
                    out=out,
                    counts_as_attempt=False,
                )
            if move.stage == "release":
                move.stage = "aborted"
                return
            raise Refuse("late_release_ack", f"the move of {msg.task_id!r} is {move.stage}")
        trade = self._trades[msg.trade_id]
        partners = [trade.moves[t] for t in move.move.partners]
        if not msg.accepted:
            move.stage = "aborted"
            out.append(
                Log(
                    level="info",
                    event="trade_kept",
                    detail={"task": rec.task.id, "robot": msg.sender, "reason": msg.reason},
                )
            )
            for partner in partners:
                if partner.stage == "released":
                    self._break_swap(partner, now, out)
            return
        if not partners:
            self._award_move(move, msg.trade_id, now, out)
            return
        move.stage = "released"
        if any(partner.stage == "aborted" for partner in partners):
            self._break_swap(move, now, out)
        elif all(partner.stage == "released" for partner in partners):
            for half in sorted((move, *partners), key=lambda m: m.move.task_id):
                if half.seller_award.withdrawn_by not in ("", "traded"):
                    self._break_swap(half, now, out)
                else:
                    self._award_move(half, msg.trade_id, now, out)

    def _break_swap(self, move: TradeMove, now: float, out: list[Action]) -> None:
        """Half of a swap was released but the other half was not: the released task goes back
        on the market (held by nobody, so by no two)."""
        move.stage = "aborted"
        rec = self._tasks[move.move.task_id]
        if rec.award is move.seller_award and rec.state in HELD_TASK_STATES:
            self._withdraw(
                rec,
                TaskEvent.REPORTED_FAILED,
                cause="swap_broken",
                detail=f"{move.move.seller} released it, the other half of the swap fell through",
                now=now,
                out=out,
                counts_as_attempt=False,
            )

    def _award_move(self, move: TradeMove, trade_id: str, now: float, out: list[Action]) -> None:
        """The seller let go: award the task to the buyer (or re-auction it if the buyer is lost)."""
        rec = self._tasks[move.move.task_id]
        seller = move.move.seller
        buyer = move.move.buyer
        if not self._roster.robots[buyer].alive:
            move.stage = "aborted"
            self._withdraw(
                rec,
                TaskEvent.REPORTED_FAILED,
                cause="robot_lost",
                detail=f"{buyer} lost during a trade",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
            return
        move.seller_award.withdrawn_by = "traded"
        rec.former_holders.add(seller)
        quote = move.move.quote
        plan = PlanSummary(robots=(buyer,), start_time=quote.start_time, finish_time=quote.finish_time)
        rec.auction_id = trade_id
        move.stage = "award"
        move.award = self._grant(
            rec,
            trade_id,
            plan,
            quote.value,
            TaskEvent.TRADE,
            now + self.market.ack_timeout,
            move.bid_trade,
            out,
        )

    def _on_trade_ack(self, ack: AwardAck, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(ack.sender)
        move = self._move_of(ack.auction_id, ack.task_id, ack.sender, "award")
        award = move.award
        if move.stage != "award" or award is None or award.withdrawn:
            raise Refuse("award_withdrawn", f"the trade award of {ack.task_id!r} is {move.stage}")
        rec = self._tasks[ack.task_id]
        if not ack.accepted:
            move.stage = "aborted"
            self._withdraw(
                rec,
                TaskEvent.REFUSAL,
                cause="refused",
                detail=f"{ack.sender} refused a traded task: {ack.reason}",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
            return
        award.acks.add(ack.sender)
        award.committed = True
        move.stage = "done"
        self._move(rec, TaskEvent.ALL_ACKED, out)
        if rec.started or rec.done:
            self._move(rec, TaskEvent.STARTED, out)
        entry = {
            "task": rec.task.id,
            "from": move.move.seller,
            "to": ack.sender,
            "trade": ack.auction_id,
            "time": now,
        }
        self._traded.append(entry)
        out.append(Log(level="info", event="traded", detail=dict(entry)))

    def _trade_ack_timeout(self, trade: TradeRound, now: float, out: list[Action]) -> None:
        unanswered = [m for m in trade.moves.values() if not m.resolved and m.stage == "release"]
        for move in unanswered:
            move.stage = "aborted"
        for move in unanswered:
            # The seller may have let go (its ack lost, or it stopped answering): kept as its
            # own, the task would be done by nobody and the market never end.  So it goes back
            # on the market, cancelled on the seller, as a team trade's unanswered release does.
            rec = self._tasks[move.move.task_id]
            if rec.award is move.seller_award and rec.state is TaskState.COMMITTED:
                self._withdraw(
                    rec,
                    TaskEvent.REPORTED_FAILED,
                    cause="ack_timeout",
                    detail=f"no release ack from {move.move.seller} in trade {trade.trade_id} by {now:.6g} s",
                    now=now,
                    out=out,
                    counts_as_attempt=False,
                )
        for task_id, move in trade.moves.items():
            if move.resolved:
                continue
            if move.stage == "released":
                self._break_swap(move, now, out)
                continue
            self._withdraw(
                self._tasks[task_id],
                TaskEvent.ACK_TIMEOUT,
                cause="ack_timeout",
                detail=f"no ack from {move.move.buyer} for a traded task by {now:.6g} s",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
            move.stage = "aborted"

    # ------------------------------------------------------------------ team trades (re-auctions)

    def _team_tradable(self) -> list[TaskRecord]:
        """Held, committed, not started tasks that a team does, every member alive (they may move)."""
        return [
            rec
            for rec, award in self._held_unstarted()
            if len(award.plan.robots) > 1 and all(self._roster.robots[r].alive for r in award.plan.robots)
        ]

    def _release_pending(self) -> bool:
        """Whether a task of the market is still to be released.  Re-auctions of team tasks wait
        for the last release: a move that improves the plan now can be the worse start for a
        task released later (each move is greedy in time), while once every task is out, the
        moves of the last quiet spell only ever improve on the plan the market would keep."""
        return self._in_state[TaskState.PENDING] > 0

    def _start_team_trade(self, now: float, out: list[Action]) -> None:
        """Open a re-auction of every held, unstarted team task (``CallForBids.held_by``)."""
        self._team_dirty = False
        tradable = self._team_tradable()
        alive = self._roster.working()
        if not tradable or len(alive) < 2 or self._quiet_trade_rounds >= self.market.max_trade_rounds:
            return
        held = {rec.task.id: rec.award.plan.robots for rec in tradable if rec.award is not None}
        asked = self._team_repricing(held, alive, now)
        if not asked:
            return  # nobody's schedule changed since the last re-auction: its answer stands
        self._quiet_trade_rounds += 1
        trade = self._new_team_trade(held, tradable, asked, now)
        self._joint_todo = joint_groups(held) if self.market.joint_team_trades else []
        self._open_team_call(
            trade,
            tuple(rec.task for rec in tradable),
            out,
            repricing=() if len(asked) == len(alive) else asked,
        )
        out.append(_team_trade_open(trade))

    def _new_team_trade(
        self,
        held: dict[str, tuple[str, ...]],
        recs: Iterable[TaskRecord],
        asked: tuple[str, ...],
        now: float,
        *,
        joint: bool = False,
        recreation: Recreation | None = None,
    ) -> TeamTrade:
        """The next re-auction of the held tasks ``recs`` (``held``: their teams), open for one
        bid window from ``now`` (s), asking ``asked``; their current awards are what it may move."""
        return TeamTrade(
            trade_id=f"p{len(self._team_trades) + 1}",
            deadline=now + self.market.bid_window,
            held=held,
            seller_awards={rec.task.id: rec.award for rec in recs if rec.award is not None},
            asked=asked,
            joint=joint,
            recreation=recreation,
        )

    def _open_team_call(
        self, trade: TeamTrade, tasks: tuple[Task, ...], out: list[Action], **call: Any
    ) -> None:
        """Make ``trade`` the re-auction under way and send its call for bids (``held_by``: its
        teams, in the order of ``tasks``; ``call``: the call's other fields)."""
        self._team_trade = self._team_trades[trade.trade_id] = trade
        send = self._send(
            BROADCAST,
            CallForBids,
            auction_id=trade.trade_id,
            round=len(self._team_trades),
            tasks=tasks,
            deadline=trade.deadline,
            objective=self.market.objective,
            team_bids=self.market.team_bids,
            robots=self.alive_robots,
            held_by=tuple(trade.held[task.id] for task in tasks),
            **call,
        )
        assert isinstance(send.message, CallForBids)
        trade.quoted = send.message.quoted
        out.append(send)
        out.append(StartTimer(name=team_trade_timer(trade.trade_id), at=trade.deadline))

    def _start_joint_trade(self, now: float, out: list[Action]) -> None:
        """Open a joint re-auction of the next group of ``_joint_todo`` still held as it was
        (``CallForBids.held_jointly``): every robot prices afresh, nothing stands."""
        alive = self._roster.working()
        while self._joint_todo:
            group = self._joint_todo.pop(0)
            tradable = {rec.task.id: rec for rec in self._team_tradable()}
            if len(alive) < 2 or self._quiet_trade_rounds >= self.market.max_trade_rounds:
                self._joint_todo = []
                return
            if not all(t in tradable for t in group):
                continue
            recs = [tradable[t] for t in group]
            held = {rec.task.id: rec.award.plan.robots for rec in recs if rec.award is not None}
            self._quiet_trade_rounds += 1
            trade = self._new_team_trade(held, recs, alive, now, joint=True)
            self._open_team_call(trade, tuple(rec.task for rec in recs), out, held_jointly=True)
            out.append(_team_trade_open(trade))
            return

    def _team_repricing(
        self, held: dict[str, tuple[str, ...]], alive: tuple[str, ...], now: float
    ) -> tuple[str, ...]:
        """Who prices in the next re-auction: everybody when the held tasks are not the last
        re-auction's (with the same teams), else the robots whose schedules changed since (their
        standing quotes and bids are dropped).  A quote or bid about a leg that would have left by
        ``now`` (s) no longer stands either."""
        stale, self._team_stale = self._team_stale, set()
        same = all(self._team_held.get(t) == team for t, team in held.items())
        if not same:
            self._team_quotes, self._team_book = {}, {}
            return alive
        soon = now + 1e-6
        for robot, quote in list(self._team_quotes.items()):
            if robot in stale or robot not in alive or any(p.start_time <= soon for p in quote.release):
                del self._team_quotes[robot]
        self._team_book = {
            key: bid
            for key, bid in self._team_book.items()
            if key[0] in held
            and all(r in self._team_quotes for r in bid.plan.robots)
            and bid.plan.start_time > soon
        }
        return tuple(r for r in alive if r not in self._team_quotes)

    def _team_trade_of(self, msg: Bids | TeamReply | TradeQuote | ReleaseAck | AwardAck) -> bool:
        """Whether ``msg`` answers a re-auction (rather than a trade round or an auction)."""
        key = msg.trade_id if isinstance(msg, TradeQuote | ReleaseAck) else msg.auction_id
        return key in self._team_trades

    def _on_team_trade_message(
        self,
        msg: Bids | TeamReply | TradeQuote | ReleaseAck | AwardAck,
        now: float,
        out: list[Action],
    ) -> None:
        trade_id = msg.trade_id if isinstance(msg, TradeQuote | ReleaseAck) else msg.auction_id
        trade = self._team_trades[trade_id]
        counted = trade.recreation is not None and trade.state == "quoting" and asked_for(trade, msg)
        before = answered(trade, msg) if counted else None  # (see _count_step_frame)
        if isinstance(msg, TeamReply):  # each answer checked (and refused, and counted) alone
            reply = msg
            if self._each_answer(reply, lambda answer: self._on_team_trade_answer(reply, answer, now), out):
                self._count_step_frame(trade, msg, before)
                self._maybe_clear_team_trade(trade, now, out)
            return
        self._roster.alive_sender(msg.sender)
        if isinstance(msg, ReleaseAck):
            self._on_team_release_ack(trade, msg, now, out)
            return
        if isinstance(msg, AwardAck):
            self._on_team_award_ack(trade, msg, now, out)
            return
        if trade is not self._team_trade or trade.state != "quoting" or now > trade.deadline:
            raise Refuse("late_bid", f"re-auction {trade_id!r} no longer takes bids or quotes")
        if isinstance(msg, Bids):
            self._each_bid(msg, lambda bid: self._on_team_bid(trade, bid), out)
            if not msg.more and msg.sender not in trade.asked:
                raise Refuse("quote_not_asked", f"{msg.sender!r} was not asked to price in {trade_id!r}")
            if not msg.more:
                trade.done[msg.sender] = msg.total
            self._count_step_frame(trade, msg, before)
            self._maybe_clear_team_trade(trade, now, out)
            return
        if isinstance(msg, TradeQuote) and (msg.sender not in trade.asked or not trade.quoted):
            raise Refuse("quote_not_asked", f"{msg.sender!r} was not asked to quote in {trade_id!r}")
        if isinstance(msg, TradeQuote):
            if msg.sender in trade.quotes:
                raise Refuse("duplicate_quote", f"{msg.sender!r} already quoted in {trade_id!r}")
            if (problem := quote_out_of_range(msg)) is not None:
                raise Refuse("price_out_of_range", f"{msg.sender!r}'s quote: {problem}")
            trade.quotes[msg.sender] = msg
        self._count_step_frame(trade, msg, before)
        self._maybe_clear_team_trade(trade, now, out)

    def _count_step_frame(self, trade: TeamTrade, msg: StepFrame, before: tuple[int, ...] | None) -> None:
        """Count ``msg`` against its sender's frames for the recreation (what its steps cost the
        robot's gate, :mod:`auctioneer.step_frames`) if the step asked for it and it moved the
        step on; counted before the step may clear, where the search checks the budget."""
        if before is not None and trade.recreation is not None and answered(trade, msg) != before:
            trade.recreation.frames[msg.sender] += 1

    def _on_team_trade_answer(self, msg: TeamReply, answer: TeamAnswer, now: float) -> None:
        """One answer of a partner in a re-auction (each answer is checked, and refused, alone)."""
        self._roster.alive_sender(msg.sender)
        trade = self._team_trades[msg.auction_id]
        if trade is not self._team_trade or trade.state != "quoting" or now > trade.deadline:
            raise Refuse("late_bid", f"re-auction {msg.auction_id!r} no longer takes bids or quotes")
        if answer.task_id not in trade.held:
            raise Refuse("task_not_in_auction", f"task {answer.task_id!r} is not in {trade.trade_id!r}")
        key = (answer.task_id, msg.inviter)
        agreed = trade.consents.setdefault(key, set())
        declined = trade.declined.setdefault(key, set())
        (agreed if answer.consent else declined).add(msg.sender)
        (declined if answer.consent else agreed).discard(msg.sender)

    def _on_team_bid(self, trade: TeamTrade, bid: BookedBid) -> None:
        trade.received[bid.sender] += 1
        if trade.received[bid.sender] > len(trade.held) * self.market.max_bids_per_task:
            raise Refuse("too_many_bids", f"{bid.sender!r} sent too many bids in {trade.trade_id!r}")
        rec = self._tasks.get(bid.task_id)
        if rec is None or bid.task_id not in trade.held:
            raise Refuse("task_not_in_auction", f"task {bid.task_id!r} is not in {trade.trade_id!r}")
        robots = bid.plan.robots
        if bid.sender not in robots or len(set(robots)) != len(robots):
            raise Refuse("sender_not_bidder", f"{bid.sender!r} bid for {list(robots)}")
        if len(robots) not in team_sizes(rec.task, self.market.team_bids):
            raise Refuse("wrong_team_size", f"{rec.task.id!r} takes no team of {len(robots)}")
        if len(bid.values) != len(robots):
            raise Refuse("missing_values", f"a re-auction bid gives each member's value ({list(robots)})")
        if not all(r in self._roster.robots and self._roster.robots[r].alive for r in robots):
            raise Refuse("bidder_not_alive", f"plan names a robot that is not alive: {list(robots)}")
        if bid.plan.finish_time < bid.plan.start_time:
            raise Refuse("inconsistent_plan", f"plan finishes at {bid.plan.finish_time} s, before its start")
        if max(bid.price, bid.plan.finish_time, *bid.values) > MAX_PLAN_SECONDS:
            raise Refuse("price_out_of_range", f"price {bid.price} s / finish {bid.plan.finish_time} s")
        key = (rec.task.id, tuple(sorted(robots)))
        if key in trade.bids:
            raise Refuse("duplicate_bid", f"{list(key[1])} already bid for {rec.task.id!r}")
        trade.bids[key] = bid

    def _maybe_clear_team_trade(self, trade: TeamTrade, now: float, out: list[Action]) -> None:
        """Clear once every robot asked quoted and sent all its bids, with every consent in."""
        if trade.state != "quoting":
            return
        alive = [r for r in trade.asked if self._roster.robots[r].alive]
        if any(
            (trade.quoted and r not in trade.quotes)
            or r not in trade.done
            or trade.received[r] < trade.done[r]
            for r in alive
        ):
            return
        for bid in trade.bids.values():
            consents = trade.consents.get((bid.task_id, bid.sender), set())
            if any(r != bid.sender and r not in consents for r in bid.plan.robots):
                return
        self._clear_team_trade(trade, now, out)

    def _clear_team_trade(self, trade: TeamTrade, now: float, out: list[Action]) -> None:
        """Choose the re-auction's move (if any improves) and ask every holder to release."""
        out.append(CancelTimer(name=team_trade_timer(trade.trade_id)))
        if trade.recreation is not None:
            self._recreate_step(trade, now, out)
            return
        if trade.joint:
            self._release_team_moves(trade, self._joint_move(trade), now, out)
            return
        alive = self._roster.working()
        for bid in trade.bids.values():
            consents = trade.consents.get((bid.task_id, bid.sender), set())
            if all(r == bid.sender or r in consents for r in bid.plan.robots):
                self._team_book[(bid.task_id, tuple(sorted(bid.plan.robots)))] = bid
        self._team_quotes.update(trade.quotes)
        self._team_held = dict(trade.held)
        quotes = self._team_quotes
        move: TeamMove | None = None
        if all(r in quotes for r in alive):  # a robot without a value could be critical
            values = {r: quotes[r].value for r in alive}
            holders = {
                t: team
                for t, team in trade.held.items()
                if self._tasks[t].award is trade.seller_awards[t]
                and self._tasks[t].state is TaskState.COMMITTED
            }
            release = {
                (r, p.task_id): p.value
                for r in alive
                for p in quotes[r].release
                if r in holders.get(p.task_id, ())
            }
            # only bids with every partner's consent are in the book
            bids = {
                (bid.task_id, bid.plan.robots): bid.values
                for bid in self._team_book.values()
                if all(r in values for r in bid.plan.robots)
            }
            baseline = self._makespan() if self.market.objective == "makespan" else 0.0
            move = choose_team_move(
                values, release, bids, holders, self.market.objective, baseline, self.market.trade_threshold
            )
        out.append(
            Log(
                level="info",
                event="team_trade_cleared",
                detail={
                    "trade": trade.trade_id,
                    "bids": len(trade.bids),
                    "move": None
                    if move is None
                    else [move.task_id, list(move.holders), list(move.team), list(move.values)],
                },
            )
        )
        self._release_team_moves(trade, () if move is None else (move,), now, out, logged=True)

    def _joint_move(self, trade: TeamTrade) -> tuple[TeamMove, ...]:
        """The compound move of a joint re-auction from its own quotes and bids (none stand)."""
        alive = self._roster.working()
        quotes = trade.quotes
        if not all(r in quotes for r in alive):  # a robot without a value could be critical
            return ()
        values = {r: quotes[r].value for r in alive}
        holders = {
            t: team
            for t, team in trade.held.items()
            if self._tasks[t].award is trade.seller_awards[t] and self._tasks[t].state is TaskState.COMMITTED
        }
        if len(holders) < len(trade.held):
            return ()
        release: dict[str, float] = {}
        for task_id, team in holders.items():
            for robot in team:
                price = (
                    next((p for p in quotes[robot].release if p.task_id == task_id), None)
                    if robot in quotes
                    else None
                )
                if price is None:
                    return ()  # that holder may not let go of its leg
                release.setdefault(robot, price.value)
        bids = {
            (bid.task_id, bid.plan.robots): bid.values
            for bid in trade.bids.values()
            if all(
                r == bid.sender or r in trade.consents.get((bid.task_id, bid.sender), set())
                for r in bid.plan.robots
            )
        }
        baseline = self._makespan() if self.market.objective == "makespan" else 0.0
        return choose_joint_move(
            values, release, bids, holders, self.market.objective, baseline, self.market.trade_threshold
        )

    def _release_team_moves(
        self,
        trade: TeamTrade,
        moves: tuple[TeamMove, ...],
        now: float,
        out: list[Action],
        logged: bool = False,
    ) -> None:
        """Ask every holder of every task of ``moves`` to release it (or close: no move)."""
        if not logged:
            out.append(
                Log(
                    level="info",
                    event="team_trade_cleared",
                    detail={
                        "trade": trade.trade_id,
                        "bids": len(trade.bids),
                        "joint": True,
                        "moves": [[m.task_id, list(m.holders), list(m.team), list(m.values)] for m in moves],
                    },
                )
            )
        if not moves:
            trade.state = "closed"
            return
        trade.moves = moves
        trade.state = "releasing"
        for move in sorted(moves, key=lambda m: m.task_id):  # as the robots priced the releases
            for robot_id in move.holders:
                out.append(
                    self._send(
                        robot_id, Release, trade_id=trade.trade_id, task_id=move.task_id, buyer=move.team[0]
                    )
                )
        out.append(StartTimer(name=team_ack_timer(trade.trade_id), at=now + self.market.ack_timeout))

    def _team_bid(self, trade: TeamTrade, move: TeamMove) -> BookedBid:
        """The bid that won ``move``: a joint re-auction's own, else the book's standing one."""
        if move.task_id in trade.won:
            return trade.won[move.task_id]
        key = (move.task_id, tuple(sorted(move.team)))
        return trade.bids[key] if trade.joint else self._team_book[key]

    # ------------------------------------------------------------------ recreations

    def _start_recreation(self, now: float, out: list[Action]) -> None:
        """Recreate every held, unstarted task through the market (:mod:`auctioneer.recreate`):
        the first step's call; nothing moves unless the best recreation beats the plan."""
        self._recreate_dirty = False
        recs = [
            rec
            for rec, award in self._held_unstarted()
            if all(self._roster.robots[r].alive for r in award.plan.robots)
        ]
        alive = self._roster.working()
        if not 2 <= len(recs) <= self.market.recreate_limit or len(alive) < 2:
            return
        recs.sort(key=lambda rec: rec.task.id)
        held = {rec.task.id: rec.award.plan.robots for rec in recs if rec.award is not None}
        started = sum(
            1 for rec in self._tasks.values() if rec.started or rec.state is not TaskState.COMMITTED
        )
        if self._recreated == (tuple(held), started):
            return
        self._recreated = (tuple(held), started)
        self._open_recreation(recs, now, out)

    def _open_recreation(
        self, recs: list[TaskRecord], now: float, out: list[Action], seed: Script | None = None
    ) -> None:
        """The first call of a recreation of ``recs`` (sorted by task id); with ``seed`` (a line
        shift, :mod:`auctioneer.line_shifts`), only that plan is replayed, no rollouts."""
        held = {rec.task.id: rec.award.plan.robots for rec in recs if rec.award is not None}
        recreation = Recreation(
            tasks=tuple(held),
            held=held,
            objective=self.market.objective,
            baseline=self._makespan() if self.market.objective == "makespan" else 0.0,
            threshold=self.market.trade_threshold,
            width=self.market.recreate_width if seed is None else 0,
            seeds=() if seed is None else (seed,),
            detours=self.market.recreate_detours,
            detour_depth=self.market.recreate_detour_depth,
            exchanges=self.market.recreate_exchanges,
            kicks=self.market.recreate_kicks,
            team_tasks=frozenset(t for t in held if self._team_task(t) and not self._meeting_task(t)),
            meetings=frozenset(t for t in held if self._meeting_task(t)),
        )
        out.append(Log(level="info", event="recreation_open", detail={"tasks": list(held)}))
        self._recreate_call(recreation, {rec.task.id: rec for rec in recs}, now, out)

    def _start_string_ruin(self, now: float, out: list[Action]) -> None:
        """Recreate the next string ruin (:mod:`auctioneer.string_ruins`): a task of the
        makespan robot and the block of another robot's route it displaces, from the last
        trade round's quotes; the candidates are found once per plan."""
        if self._ruins is None:
            self._ruins = self._string_ruin_candidates()
        tradable = {rec.task.id: rec for rec in self._tradable()}
        alive = self._roster.working()
        while self._ruins:
            ruin = self._ruins.pop(0)
            if len(alive) < 2 or not all(t in tradable for t in ruin):
                continue
            seed = self._line_seeds.get(ruin)
            event = "string_ruin" if seed is None else "line_shift"
            out.append(Log(level="info", event=event, detail={"tasks": list(ruin)}))
            self._open_recreation([tradable[t] for t in ruin], now, out, seed)
            return

    def _string_ruin_candidates(self) -> list[tuple[str, ...]]:
        """The string ruins of the plan from the standing trade quotes (none if a robot's is stale)."""
        alive = self._roster.working()
        limit = self.market.string_ruins
        if self.market.objective != "makespan" or limit <= 0 or self._quote_stale:
            return []
        if not all(r in self._quotes for r in alive):
            return []
        quotes = {r: self._quotes[r][0] for r in alive}
        values = {r: q.value for r, q in quotes.items()}
        if len(self._tradable()) > self.market.string_ruin_limit and not leaves_idle(
            values, self.market.string_ruin_idle
        ):
            return []  # each ruin is a recreation: in a large market only where a robot idles
        routes: dict[str, list[tuple[float, str]]] = {}
        for rec in self._tradable():
            if rec.award is not None:
                plan = rec.award.plan
                routes.setdefault(plan.robots[0], []).append((plan.start_time, rec.task.id))
        for route in routes.values():
            route.sort()
        holders = self._single_holders()
        release, insert = release_prices(quotes, holders), insert_prices(quotes, holders)
        found = string_ruins(values, release, insert, routes, self._makespan(), limit)
        self._line_seeds = {}
        if self.market.line_shifts and leaves_idle(values, self.market.string_ruin_idle):
            # once every string ruin failed: work moved along a line of robots to an idle one
            for script in line_shifts(
                values,
                insert,
                routes,
                self._makespan(),
                self.market.string_ruin_idle,
                self.market.line_shifts,
            ):
                ruin = tuple(sorted(t for t, _ in script))
                if ruin not in self._line_seeds and ruin not in found:
                    self._line_seeds[ruin] = script
                    found.append(ruin)
        return found

    def _single_holders(self) -> dict[str, str]:
        """Task -> the robot holding it, of every tradable task (what trade quotes are read by)."""
        return {rec.task.id: rec.award.plan.robots[0] for rec in self._tradable() if rec.award is not None}

    def _recreate_call(
        self, recreation: Recreation, recs: Mapping[str, TaskRecord], now: float, out: list[Action]
    ) -> None:
        """The call of the next step of ``recreation``, priced after its placements.  A
        recreation is one trade round of its quiet spell (``max_trade_rounds``): its own steps
        are bounded (``Recreation.max_steps``), and a cut in the middle would lose its move."""
        if not recreation.steps:
            if self._quiet_trade_rounds >= self.market.max_trade_rounds:
                out.append(Log(level="info", event="recreation_closed", detail={"moved": [], "cut": True}))
                return
            self._quiet_trade_rounds += 1
        alive = self._roster.working()
        repricing = recreation.repricing()
        trade = self._new_team_trade(
            dict(recreation.held),
            [recs[t] for t in recreation.tasks],
            tuple(r for r in alive if r in repricing) if repricing else alive,
            now,
            joint=True,
            recreation=recreation,
        )
        self._open_team_call(
            trade,
            tuple(recs[t].task for t in recreation.tasks),
            out,
            held_jointly=True,
            repricing=repricing,
            placed=tuple(
                Placed(task_id=p.task_id, plan=p.bid.plan, bid_auction=p.bid.auction_id)
                for p in recreation.prefix
            ),
            wanted=tuple(Wanted(task_id=task_id, team=team) for task_id, team in recreation.wanted()),
        )

    def _recreate_step(self, trade: TeamTrade, now: float, out: list[Action]) -> None:
        """One step of a recreation priced: place a task, start the next step, or, once every
        rollout is done, make the best recreation if it improves the plan."""
        recreation = trade.recreation
        assert recreation is not None
        trade.state = "closed"
        alive = self._roster.working()
        recs = {t: self._tasks[t] for t in recreation.tasks}
        intact = all(
            rec.award is trade.seller_awards[t] and rec.state is TaskState.COMMITTED
            for t, rec in recs.items()
        )
        if not intact or (trade.quoted and not all(r in trade.quotes for r in alive if r in trade.asked)):
            out.append(Log(level="info", event="recreation_closed", detail={"moved": [], "broken": True}))
            return  # a task moved, started or was withdrawn, or a robot gave no value: try again later
        if not recreation.steps:  # the first step (a replay may start from no placement too)
            if not all(r in trade.quotes for r in alive):
                out.append(Log(level="info", event="recreation_closed", detail={"moved": [], "broken": True}))
                return
            release: dict[str, float] = {}
            for t, team in recreation.held.items():
                for robot in team:
                    price = next((p for p in trade.quotes[robot].release if p.task_id == t), None)
                    if price is not None:
                        release.setdefault(robot, price.value)
            if not recreation.start({r: trade.quotes[r].value for r in alive}, release):
                out.append(Log(level="info", event="recreation_closed", detail={"moved": [], "fixed": True}))
                return
        bids = {
            key: bid
            for key, bid in trade.bids.items()
            if all(
                r == bid.sender or r in trade.consents.get((bid.task_id, bid.sender), set())
                for r in bid.plan.robots
            )
        }
        nxt = recreation.step(bids)
        if nxt is not None:
            self._recreate_call(recreation, recs, now, out)
            return
        best = recreation.result()
        out.append(
            Log(
                level="info",
                event="recreation_closed",
                detail={
                    "before": list(recreation.before),
                    "best": None if recreation.best is None else list(recreation.best[0]),
                    "moved": [[p.task_id, list(p.team)] for p in best],
                },
            )
        )
        if not best:
            return
        trade.won = {p.task_id: p.bid for p in best}
        after = team_objective(recreation.values_after(best), self.market.objective, recreation.baseline)
        moves = tuple(
            TeamMove(
                task_id=p.task_id,
                holders=recreation.held[p.task_id],
                team=p.team,
                values=p.values,
                after=after,
            )
            for p in best
        )
        self._release_team_moves(trade, moves, now, out, logged=True)

    def _on_team_release_ack(self, trade: TeamTrade, msg: ReleaseAck, now: float, out: list[Action]) -> None:
        move = next((m for m in trade.moves if m.task_id == msg.task_id), None)
        if move is None or msg.sender not in move.holders:
            raise Refuse("not_in_trade", f"{msg.sender!r} holds no task released in {trade.trade_id!r}")
        rec = self._tasks[msg.task_id]
        seller = trade.seller_awards[msg.task_id]
        if (
            trade.state != "releasing"
            or rec.award is not seller
            or (msg.sender, msg.task_id) in trade.released
        ):
            raise Refuse("late_release_ack", f"the move of {msg.task_id!r} is {trade.state}")
        if not msg.accepted:
            # the other holders may have let go already: nobody holds the whole task, it goes
            # back on the market (held by nobody, so by no two teams); so does every other task
            # of a compound move, whose new teams were priced on schedules without this one
            for other in trade.moves:
                held = self._tasks[other.task_id]
                if held.award is trade.seller_awards[other.task_id]:
                    self._withdraw(
                        held,
                        TaskEvent.REPORTED_FAILED,
                        cause="team_release_refused",
                        detail=f"{msg.sender} kept {'it' if held is rec else msg.task_id}: {msg.reason}",
                        now=now,
                        out=out,
                        counts_as_attempt=False,
                    )
            trade.state = "closed"
            out.append(CancelTimer(name=team_ack_timer(trade.trade_id)))
            return
        trade.released.add((msg.sender, msg.task_id))
        if any((r, m.task_id) not in trade.released for m in trade.moves for r in m.holders):
            return
        trade.state = "awarding"
        for move in trade.moves:
            rec = self._tasks[move.task_id]
            seller = trade.seller_awards[move.task_id]
            if rec.award is not seller:
                continue  # withdrawn meanwhile (a holder was lost): back on the market
            if not all(self._roster.robots[r].alive for r in move.team):
                self._withdraw(
                    rec,
                    TaskEvent.REPORTED_FAILED,
                    cause="robot_lost",
                    detail=f"a robot of {list(move.team)} was lost during a team trade",
                    now=now,
                    out=out,
                    counts_as_attempt=False,
                )
                continue
            bid = self._team_bid(trade, move)
            seller.withdrawn_by = "traded"
            rec.former_holders.update(move.holders)
            rec.auction_id = trade.trade_id
            trade.awards[move.task_id] = self._grant(
                rec,
                trade.trade_id,
                bid.plan,
                bid.price,
                TaskEvent.TRADE,
                now + self.market.ack_timeout,
                bid.auction_id,
                out,
            )
        if not trade.awards:
            trade.state = "closed"

    def _on_team_award_ack(self, trade: TeamTrade, ack: AwardAck, now: float, out: list[Action]) -> None:
        award = trade.awards.get(ack.task_id)
        if award is None or ack.sender not in award.plan.robots:
            raise Refuse(
                "ack_not_awarded", f"{ack.sender!r} was not awarded {ack.task_id!r} in {trade.trade_id!r}"
            )
        if award.withdrawn or trade.state != "awarding":
            raise Refuse("award_withdrawn", f"the trade award of {ack.task_id!r} was withdrawn")
        if ack.sender in award.acks:
            raise Refuse("duplicate_ack", f"{ack.sender!r} already acknowledged {ack.task_id!r}")
        rec = self._tasks[ack.task_id]
        if not ack.accepted:
            self._withdraw(
                rec,
                TaskEvent.REFUSAL,
                cause="refused",
                detail=f"{ack.sender} refused a traded team task: {ack.reason}",
                now=now,
                out=out,
                counts_as_attempt=False,
            )
            return
        award.acks.add(ack.sender)
        if award.acks < set(award.plan.robots):
            self._move(rec, TaskEvent.ACK, out)
            return
        award.committed = True
        self._move(rec, TaskEvent.ALL_ACKED, out)
        if rec.started or rec.done:
            self._move(rec, TaskEvent.STARTED, out)
        move = next(m for m in trade.moves if m.task_id == ack.task_id)
        entry = {
            "task": rec.task.id,
            "from": "+".join(move.holders),  # a team trade names teams: "r1+r2"
            "to": "+".join(award.plan.robots),
            "trade": trade.trade_id,
            "time": now,
        }
        self._traded.append(entry)
        out.append(Log(level="info", event="traded", detail=dict(entry)))

    def _on_team_trade_timer(self, trade: TeamTrade, kind: str, now: float, out: list[Action]) -> None:
        if kind == "pairs" and trade.state == "quoting":
            self._clear_team_trade(trade, now, out)
            return
        if kind != "packs" or not trade.moves or trade.state not in ("releasing", "awarding"):
            return
        for move in trade.moves:
            rec = self._tasks[move.task_id]
            award = trade.awards.get(move.task_id)
            if trade.state == "releasing" and rec.award is trade.seller_awards[rec.task.id]:
                # some holder did not answer: whoever let go did, so the task goes back on the market
                self._withdraw(
                    rec,
                    TaskEvent.REPORTED_FAILED,
                    cause="ack_timeout",
                    detail=f"a holder did not release it in team trade {trade.trade_id} by {now:.6g} s",
                    now=now,
                    out=out,
                    counts_as_attempt=False,
                )
            elif trade.state == "awarding" and award is not None and not award.resolved:
                missing = sorted(set(award.plan.robots) - award.acks)
                self._withdraw(
                    rec,
                    TaskEvent.ACK_TIMEOUT,
                    cause="ack_timeout",
                    detail=f"no ack from {', '.join(missing)} for a traded team task by {now:.6g} s",
                    now=now,
                    out=out,
                    counts_as_attempt=False,
                )
        trade.state = "closed"

    def _settle_team_trade(self, now: float, out: list[Action]) -> None:
        """Close the re-auction under way once its move is done or fell through."""
        trade = self._team_trade
        if trade is None or not trade.moves or trade.state not in ("releasing", "awarding"):
            return
        if trade.state == "releasing":
            # every task withdrawn (a robot lost); one still releasing is awarded when it is out
            settled = all(
                self._tasks[m.task_id].award is not trade.seller_awards[m.task_id] for m in trade.moves
            )
        else:
            settled = all(award.resolved for award in trade.awards.values())
        if settled:
            trade.state = "closed"
            out.append(CancelTimer(name=team_ack_timer(trade.trade_id)))
            moved = [task_id for task_id, award in trade.awards.items() if award.committed]
            out.append(
                Log(
                    level="info",
                    event="team_trade_closed",
                    detail={"trade": trade.trade_id, "moved": moved},
                )
            )

    # ------------------------------------------------------------------ awards

    def _on_ack(self, ack: AwardAck, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(ack.sender)
        rnd = self._rounds.get(ack.auction_id)
        if rnd is None:
            raise Refuse("unknown_auction", f"no auction {ack.auction_id!r}")
        rec = self._tasks.get(ack.task_id)
        if rec is None:
            raise Refuse("unknown_task", f"no task {ack.task_id!r}")
        award = rnd.awards.get(ack.task_id)
        if award is None or ack.sender not in award.plan.robots:
            raise Refuse(
                "ack_not_awarded",
                f"{ack.sender!r} was not awarded {ack.task_id!r} in auction {ack.auction_id!r}",
            )
        if award.withdrawn:
            late = award.withdrawn_by == "ack_timeout"
            raise Refuse(
                "late_ack" if late else "award_withdrawn",
                f"the award of {ack.task_id!r} was withdrawn ({award.withdrawn_by})",
            )
        if ack.sender in award.acks:
            raise Refuse("duplicate_ack", f"{ack.sender!r} already acknowledged {ack.task_id!r}")
        if not ack.accepted:
            self._check_allowed(rec, TaskEvent.REFUSAL)
            self._withdraw(
                rec,
                TaskEvent.REFUSAL,
                cause="refused",
                detail=f"{ack.sender} refused: {ack.reason}",
                now=now,
                out=out,
                counts_as_attempt=True,
            )
            return
        everyone = award.acks | {ack.sender} >= set(award.plan.robots)
        self._check_allowed(rec, TaskEvent.ALL_ACKED if everyone else TaskEvent.ACK)
        award.acks.add(ack.sender)
        if rnd.state is RoundState.AWARDING:
            self._move_round(rnd, RoundEvent.ACK, out)
        if not everyone:
            self._move(rec, TaskEvent.ACK, out)
            return
        award.committed = True
        self._move(rec, TaskEvent.ALL_ACKED, out)
        out.append(
            Log(
                level="info",
                event="committed",
                detail={"task": rec.task.id, "robots": list(award.plan.robots)},
            )
        )
        if rec.started or rec.done:  # a partner started before the last ack arrived
            self._move(rec, TaskEvent.STARTED, out)

    def _ack_timeout(self, rnd: AuctionRound, now: float, out: list[Action]) -> None:
        for task_id, award in rnd.awards.items():
            if award.resolved:
                continue
            missing = sorted(set(award.plan.robots) - award.acks)
            self._withdraw(
                self._tasks[task_id],
                TaskEvent.ACK_TIMEOUT,
                cause="ack_timeout",
                detail=f"no ack from {', '.join(missing)} by {now:.6g} s",
                now=now,
                out=out,
                counts_as_attempt=True,
            )
        self._move_round(rnd, RoundEvent.ACK_TIMEOUT, out)

    def _withdraw(
        self,
        rec: TaskRecord,
        event: TaskEvent,
        *,
        cause: str,
        detail: str,
        now: float,
        out: list[Action],
        counts_as_attempt: bool,
        reported: Mapping[str, Report] | None = None,
    ) -> None:
        """Take a held task back (to ``OPEN``) and tell its other holders to release it
        (``reported``: the ``failed`` reports in hand, robot -> its route and box route)."""
        award = rec.award
        assert award is not None
        award.withdrawn_by = cause
        self._need_full_call = True  # the book dropped its bids for the task when it was awarded
        robots = award.plan.robots
        rec.former_holders.update(robots)
        self._move(rec, event, out)
        rec.award = None
        rec.auction_id = None
        started = dict(rec.started)
        # a holder that reported its part done sends nothing more: its report says where the box is
        in_hand = {robot_id: (p.route, p.box_route) for robot_id, p in rec.done.items()}
        rec.started.clear()
        rec.done.clear()
        for robot_id in robots:
            robot = self._roster.robots.get(robot_id)
            if robot is not None and robot.alive:
                # the detail may quote a robot's reason, as long as the field holds
                reason = f"{cause}: {detail}"[:MAX_REASON_CHARS]
                out.append(self._send(robot_id, CancelTask, task_id=rec.task.id, reason=reason))
        self._reauctions.append(
            {"task": rec.task.id, "time": now, "cause": cause, "robots": list(robots), "detail": detail}
        )
        out.append(
            Log(
                level="warning",
                event="reauction",
                detail={"task": rec.task.id, "cause": cause, "robots": list(robots), "detail": detail},
            )
        )
        if counts_as_attempt:
            rec.failed_awards += 1
            if rec.failed_awards >= self.market.max_award_attempts:
                self._fail(rec, f"{rec.failed_awards} awards fell through (last: {cause}: {detail})", out)
        if rec.state is TaskState.OPEN:
            self._await_box(rec, award, started, {**in_hand, **(reported or {})}, now, out)

    # ------------------------------------------------------------------ where a box was left

    def _await_box(
        self,
        rec: TaskRecord,
        award: AwardRecord,
        started: Mapping[str, float],
        reported: Mapping[str, Report],
        now: float,
        out: list[Action],
    ) -> None:
        """A push withdrawn after it started: off the market until its holders in the swarm
        report where they left the box, at most ``ack_timeout`` (:mod:`auctioneer.box_moves`)."""
        wait = open_wait(
            rec.task,
            award.plan,
            award.auction_id,
            started,
            self._roster.robots,
            self._routes.segments,
            reported,
        )
        if wait is None:
            return
        rec.box_wait = wait
        if not wait.awaited:
            self._place_box(rec, now, out)
            return
        self._move(rec, TaskEvent.AWAIT_BOX, out)
        out.append(StartTimer(name=f"boxwait:{rec.task.id}", at=now + self.market.ack_timeout))
        out.append(
            Log(
                level="info",
                event="box_awaited",
                detail={"task": rec.task.id, "robots": sorted(wait.awaited)},
            )
        )

    def _box_reported(self, rec: TaskRecord, msg: TaskProgress, now: float, out: list[Action]) -> None:
        """A holder's ``failed`` report about the withdrawn push ``rec`` waits on."""
        wait = rec.box_wait
        if wait is None or msg.auction_id != wait.auction_id or msg.sender not in wait.awaited:
            return
        wait.awaited.discard(msg.sender)
        wait.reports[msg.sender] = (msg.route, msg.box_route)
        if not wait.awaited:
            out.append(CancelTimer(name=f"boxwait:{rec.task.id}"))
            self._place_box(rec, now, out)

    def _place_box(self, rec: TaskRecord, now: float, out: list[Action]) -> None:
        """Every report awaited came (or the wait ended): the push goes back on the market with
        its box where it was left, or fails if nobody can say where that is."""
        wait = rec.box_wait
        assert wait is not None and isinstance(rec.task, PushTask)
        rec.box_wait = None
        silent = sorted(wait.awaited & wait.reporters)
        if silent and not wait.unplaced:
            wait.unplaced = f"no report from {', '.join(silent)} by {now:.6g} s: the box may have moved"
        cut = left_at(rec.task, wait)
        if cut:
            rec.box_cuts.append(cut)
        if rec.state is TaskState.PENDING:
            self._move(rec, TaskEvent.RELEASE, out)
        if wait.unplaced:
            self._fail(rec, f"box_unknown: {wait.unplaced}", out)
            return
        moved = moved_task(rec.task, cut)
        if moved is not rec.task:
            rec.task = moved
            self._calls.restart()  # an earlier call's copy of the task has the box where it was
            out.append(
                Log(
                    level="info",
                    event="box_moved",
                    detail={"task": rec.task.id, "box": list(moved.box), "at": cut[-1][0]},
                )
            )

    # ------------------------------------------------------------------ progress

    def _on_progress(self, msg: TaskProgress, now: float, out: list[Action]) -> None:
        self._roster.alive_sender(msg.sender)
        rec = self._tasks.get(msg.task_id)
        if rec is None:
            raise Refuse("unknown_task", f"no task {msg.task_id!r}")
        check_report(msg)
        check_report_time(msg, now, self.report_slack)
        award = rec.award
        current = (
            award is not None
            and not award.withdrawn
            and msg.sender in award.plan.robots
            # a late report about a withdrawn award of the same task is not about this one
            and msg.auction_id == award.auction_id
        )
        if award is None or not current or rec.state not in HELD_TASK_STATES:
            if not current and msg.status == "failed":
                self._box_reported(rec, msg, now, out)
            if not current and msg.sender in rec.former_holders and msg.route:
                # it moved for the task before the task was taken back: keep its route whole
                self._routes.add(msg)
                out.append(
                    Log(
                        level="info",
                        event="route_from_former_holder",
                        detail={"task": rec.task.id, "robot": msg.sender, "status": msg.status},
                    )
                )
                return
            if rec.state in TERMINAL_TASK_STATES:
                raise Refuse("task_finished", f"task {rec.task.id!r} is {rec.state}")
            raise Refuse("progress_not_holder", f"{msg.sender!r} does not hold {rec.task.id!r}")
        if rec.state is TaskState.AWARDED and msg.sender not in award.acks:
            raise Refuse("progress_before_ack", f"{msg.sender!r} reported {msg.status} before its ack")
        check_report_after_award(msg, award, self.report_slack)
        if msg.status == "failed":
            self._routes.add(msg)
            self._withdraw(
                rec,
                TaskEvent.REPORTED_FAILED,
                cause="reported_failed",
                detail=f"{msg.sender} failed: {msg.reason}",
                now=now,
                out=out,
                counts_as_attempt=True,
                reported={msg.sender: (msg.route, msg.box_route)},
            )
            return
        if msg.status == "started":
            if msg.sender in rec.started:
                raise Refuse("duplicate_progress", f"{msg.sender!r} already started {rec.task.id!r}")
            self._check_allowed(rec, TaskEvent.STARTED)
            rec.started[msg.sender] = msg.time
            self._move(rec, TaskEvent.STARTED, out)
            return
        if msg.sender in rec.done:
            raise Refuse("duplicate_progress", f"{msg.sender!r} already reported {rec.task.id!r} done")
        everyone = set(rec.done) | {msg.sender} >= set(award.plan.robots)
        event = TaskEvent.ALL_DONE if everyone else TaskEvent.DONE
        self._check_allowed(rec, event)
        rec.done[msg.sender] = msg
        self._routes.add(msg)
        self._move(rec, event, out)
        if everyone:
            complete(rec, award, out)

    # ------------------------------------------------------------------ endings

    def _cancel(self, rec: TaskRecord, now: float, out: list[Action]) -> None:
        if rec.state in TERMINAL_TASK_STATES:
            out.append(
                Log(
                    level="info",
                    event="cancel_ignored",
                    detail={"task": rec.task.id, "state": rec.state.value},
                )
            )
            return
        award = rec.award
        if rec.state in HELD_TASK_STATES and award is not None:
            award.withdrawn_by = "cancelled"
            rec.former_holders.update(award.plan.robots)
            for robot_id in award.plan.robots:
                if self._roster.robots[robot_id].alive:
                    out.append(self._send(robot_id, CancelTask, task_id=rec.task.id, reason="cancelled"))
        self._move(rec, TaskEvent.CANCEL, out)
        rec.reason = f"cancelled at {now:.6g} s"
        out.append(Log(level="info", event="task_cancelled", detail={"task": rec.task.id}))

    def _fail(self, rec: TaskRecord, reason: str, out: list[Action]) -> None:
        self._move(rec, TaskEvent.GIVE_UP, out)
        rec.reason = reason
        out.append(Log(level="warning", event="task_failed", detail={"task": rec.task.id, "reason": reason}))

    # ------------------------------------------------------------------ plumbing

    def _grant(
        self,
        rec: TaskRecord,
        auction_id: str,
        plan: PlanSummary,
        price: float,
        event: TaskEvent,
        ack_deadline: float,
        bid_auction: str | None,
        out: list[Action],
        reprice_in: str | None = None,
    ) -> AwardRecord:
        """Give ``rec`` to ``plan``'s team in ``auction_id`` (an auction round, a trade or a
        re-auction): the award on record, the task's state, and an ``Award`` to every member,
        naming the call its bid answered (``bid_auction``) when that was another one."""
        award = AwardRecord(
            auction_id=auction_id,
            task_id=rec.task.id,
            plan=plan,
            price=price,
            awarded_at=ack_deadline - self.market.ack_timeout,
        )
        for robot_id in plan.robots:
            self._ends[robot_id] = max(self._ends.get(robot_id, 0.0), price, plan.finish_time)
        rec.award = award
        rec.awards += 1
        rec.started.clear()
        rec.done.clear()
        self._move(rec, event, out)
        for robot_id in plan.robots:
            out.append(
                self._send(
                    robot_id,
                    Award,
                    auction_id=auction_id,
                    task_id=rec.task.id,
                    plan=plan,
                    ack_deadline=ack_deadline,
                    bid_auction=None if bid_auction == auction_id else bid_auction,
                    reprice_in=reprice_in,
                )
            )
        return award

    def _move(self, rec: TaskRecord, event: TaskEvent, out: list[Action]) -> None:
        before = rec.state
        rec.state = next_task_state(before, event)
        if rec.state is not before:
            self._book.touch(rec.task.id)
            self._in_state[before] -= 1
            self._in_state[rec.state] += 1
            out.append(
                Log(
                    level="debug",
                    event="task_state",
                    detail={
                        "task": rec.task.id,
                        "from": before.value,
                        "event": event.value,
                        "to": rec.state.value,
                    },
                )
            )

    def _move_round(self, rnd: AuctionRound, event: RoundEvent, out: list[Action]) -> None:
        before = rnd.state
        rnd.state = next_round_state(before, event)
        if rnd.state is not before:
            out.append(
                Log(
                    level="debug",
                    event="round_state",
                    detail={
                        "auction": rnd.auction_id,
                        "from": before.value,
                        "event": event.value,
                        "to": rnd.state.value,
                    },
                )
            )

    def _send_each(self, robots: Iterable[str], kind: type[Any], **fields: Any) -> list[Send]:
        """The same message to each of ``robots``, one message id each: validated once, the
        others copies with their own id (a call of hundreds of tasks costs its validation)."""
        assert kind is not Award and kind is not CancelTask and kind is not Release  # see _send
        sends: list[Send] = []
        for robot_id in robots:
            if not sends:
                sends.append(self._send(robot_id, kind, **fields))
                continue
            self._msg_count += 1
            copy = sends[0].message.model_copy(update={"msg_id": f"{self.msg_prefix}{self._msg_count}"})
            sends.append(Send(to=robot_id, message=copy))
        return sends

    def _send(self, to: str, kind: type[Any], **fields: Any) -> Send:
        if kind is Award or kind is CancelTask or kind is Release:
            # its schedule changes: its standing bids and trade quotes no longer hold
            self._stale.add(to)
            self._quote_stale.add(to)
            self._trade_dirty = True
            self._team_dirty = True
            self._team_stale.add(to)
            self._recreate_dirty = True
            self._ruins = None
        self._msg_count += 1
        message = kind(
            swarm=self.swarm,
            sender=AUCTIONEER_ID,
            msg_id=f"{self.msg_prefix}{self._msg_count}",
            term=self.term,
            **fields,
        )
        return Send(to=to, message=message)

    def _refuse(self, event: Event | BookedBid, reason: str, detail: str, out: list[Action]) -> None:
        """Log and count a refusal of ``event`` (or of one bid of a ``Bids`` frame)."""
        bid = event if isinstance(event, BookedBid) else None
        self._refusals[reason] += event.count if isinstance(event, Rejected) else 1
        missed: tuple[str, ...] = ()
        if reason in MISSED_BIDS and bid is not None:
            missed = (bid.sender, *bid.plan.robots)
        elif reason in MISSED_BIDS and isinstance(event, TeamReply):
            missed = (event.sender, event.inviter)
        for robot_id in missed:  # its bid (or its consent to a team's) is not in the book: it prices again
            if robot_id in self._roster.robots:
                self._stale.add(robot_id)
        if isinstance(event, Rejected):
            kind, sender, msg_id = "frame", event.sender_hint, ""
        elif isinstance(event, TimerFired | PeerJoined | PeerLost | Resumed):
            kind, sender, msg_id = type(event).__name__, "", ""
        else:
            kind, sender, msg_id = event.kind, event.sender, event.msg_id
        if not self._refusal_lines.take(reason):
            return  # counted above; summed in the event's one ``refused_more`` line
        detail_of: dict[str, Any] = {"reason": reason, "kind": kind, "sender": sender, "msg_id": msg_id}
        if bid is not None:
            detail_of["task"] = bid.task_id
        detail_of["detail"] = detail
        out.append(Log(level="warning", event="refused", detail=detail_of))

    # ------------------------------------------------------------------ results

    def _makespan(self) -> float:
        return makespan(self._tasks.values())

    def results(self) -> dict[str, Any]:
        """The results JSON of docs/CONTRACTS.md, through :class:`~auctioneer.results.MarketResults`
        (the driver adds ``scenario`` and ``seed``: :func:`~auctioneer.results.results_document`)."""
        return market_results(
            self.market,
            list(self._tasks.values()),
            self._roster.robots.values(),
            self._routes.segments,
            rounds=len(self._rounds),
            trade_rounds=len(self._trades),
            trades=self._traded,
            refusals=self.refusals,
            reauctions=self._reauctions,
        )
