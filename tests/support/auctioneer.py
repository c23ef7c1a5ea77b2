"""Drive an :class:`~auctioneer.auctioneer.Auctioneer` by hand, the way a driver would.

Every message goes through ``protocol.codec.encode``/``decode`` in both directions (what the
auctioneer receives and what it sends), so these tests exercise the wire format too.  Actions go
through the driver kernel's interpreter and timer heap (:mod:`launch_scripts.drive.kernel`), as in
the simulator and the live driver; the test decides when timers fire.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from auctioneer.auctioneer import Auctioneer
from auctioneer.config import MarketConfig
from auctioneer.limits import MAX_PLAN_SECONDS
from launch_scripts.drive.kernel import TimerHeap, perform
from protocol.actions import Action, Event, Log, Resumed, Send, TimerFired
from protocol.call_tasks import CallTasks
from protocol.codec import decode, encode
from protocol.messages import (
    AUCTIONEER_ID,
    AwardAck,
    Bid,
    Bids,
    CallForBids,
    Message,
    PlanSummary,
    PushTask,
    ReleaseAck,
    RendezvousTask,
    RobotState,
    TaskProgress,
    TeamAnswer,
    TeamReply,
    VisitTask,
)
from protocol.tasks import WireTask

SWARM = "s1"
Task = WireTask


HAND_TIMED_SLACK = MAX_PLAN_SECONDS
"""The market-clock slack of a :class:`Market` unless a test asks for the real one: most tests
write report times by hand, apart from the harness's clock (``now`` moves only when they say)."""


def visit(task_id: str, x: float = 5.0, y: float = 5.0, **kw: Any) -> VisitTask:
    return VisitTask(id=task_id, location=(x, y), **kw)


def push(task_id: str, solo_speed: float = 0.0, **kw: Any) -> PushTask:
    return PushTask(id=task_id, box=(2.0, 2.0), goal=(8.0, 8.0), solo_speed=solo_speed, joint_speed=1.0, **kw)


def rendezvous(task_id: str, **kw: Any) -> RendezvousTask:
    return RendezvousTask(id=task_id, **kw)


class Market:
    """An auctioneer plus the bookkeeping of a driver; ``history`` holds every action."""

    def __init__(
        self,
        tasks: Sequence[Task],
        robots: Sequence[str] = ("r1", "r2"),
        cancellations: dict[str, float] | None = None,
        journal: bool = False,
        report_slack: float = HAND_TIMED_SLACK,
        **market: Any,
    ) -> None:
        # The one-award-per-round, re-price-everything market these tests pin down; the standing
        # book, multi-award, pipelined rounds, trading and team ordering have their own tests.
        engine = {
            "standing_bids": False,
            "multi_award": False,
            "pipeline_rounds": False,
            "trading": False,
            "team_first": False,
            "meetings_last": False,
        }
        config = MarketConfig(**{**engine, **market})
        self.auctioneer = Auctioneer(SWARM, tasks, config, robots, cancellations)
        self.auctioneer.journal = journal
        self.auctioneer.report_slack = self.report_slack = report_slack
        self.now = 0.0
        self.timer_heap = TimerHeap()
        self.history: list[Action] = []
        self.records: list[tuple[str, bool]] = []
        """What a journaling auctioneer persisted: (record, durable)."""
        self._ids = 0
        self.tasks, self.robots, self.config, self.cancellations = tasks, robots, config, cancellations
        self.started = self._record(self.auctioneer.start(0.0))

    def call_task_ids(self, call: Send) -> list[str]:
        """The ids of every task of ``call``, a call for bids in ``history``: one of changes
        only (``CallForBids.since``) resolved from the calls before it."""
        memory = CallTasks()
        for send in sends(self.history, "call_for_bids"):
            assert isinstance(send.message, CallForBids)
            tasks = memory.tasks_of(send.message)
            if send.message is call.message:
                assert tasks is not None, "a call naming a call not in the history"
                return [t.id for t in tasks]
        raise AssertionError("not a call for bids of the history")

    # ----------------------------------------------------------------- plumbing

    @property
    def timers(self) -> dict[str, float]:
        """The armed timers: name -> due time (market s); a copy."""
        return self.timer_heap.armed(AUCTIONEER_ID)

    def send(self, owner: str, action: Send) -> None:
        # what the auctioneer sends must survive the wire unchanged
        assert decode(encode(action.message)) == action.message

    def log_action(self, owner: str, action: Log) -> None:
        pass  # in ``history`` with every other action

    def append(self, record: str, *, durable: bool) -> None:
        self.records.append((record, durable))  # the kernel's ``Journal``

    def after_crash(self) -> list[str]:
        """The records a ``kill -9`` now would leave: up to the last durable one."""
        last = max((i for i, (_, durable) in enumerate(self.records) if durable), default=-1)
        return [record for record, _ in self.records[: last + 1]]

    def restart(
        self, term: int = 2, alive: Sequence[str] | None = None, at: float | None = None
    ) -> list[Action]:
        """Kill the auctioneer now and resume a new one from what its journal kept."""
        records = self.after_crash()
        self.records = [(r, True) for r in records]
        fresh = Auctioneer(SWARM, self.tasks, self.config, self.robots, self.cancellations)
        fresh.journal = True
        fresh.report_slack = self.report_slack
        self.auctioneer = fresh
        self.timer_heap = TimerHeap()
        self._record(fresh.replay(records))
        alive = tuple(self.robots if alive is None else alive)
        return self.event(Resumed(term=term, alive=alive), at)

    def _record(self, actions: list[Action]) -> list[Action]:
        perform(AUCTIONEER_ID, actions, self.now, self.timer_heap, self, self)
        self.history.extend(actions)
        return actions

    def msg_id(self) -> str:
        self._ids += 1
        return f"t{self._ids}"

    def deliver(self, message: Message, at: float | None = None) -> list[Action]:
        """Hand ``message`` to the auctioneer as bytes off the wire would be."""
        return self.event(decode(encode(message)), at)

    def event(self, event: Event, at: float | None = None) -> list[Action]:
        if at is not None:
            self.now = max(self.now, at)
        if isinstance(event, TimerFired):
            self.timer_heap.cancel(AUCTIONEER_ID, event.name)  # a fired timer is gone, even one fired early
        return self._record(self.auctioneer.handle(event, self.now))

    def fire(self, name: str) -> list[Action]:
        """Fire an armed timer at its time (``name`` may be a prefix such as ``"deadline"``)."""
        armed = self.timers
        matches = [n for n in armed if n == name or n.startswith(name + ":")]
        assert len(matches) == 1, f"timer {name!r}: armed {sorted(armed)}"
        return self.event(TimerFired(name=matches[0]), armed[matches[0]])

    def run_timers_until(self, t: float) -> list[Action]:
        """Fire every timer due by ``t`` in time order (as a driver would), then move to ``t``."""
        out: list[Action] = []
        while (due := self.timer_heap.next_at()) is not None and due <= t:
            at, _, name = self.timer_heap.pop()
            out += self.event(TimerFired(name=name), at)
        self.now = max(self.now, t)
        return out

    # ----------------------------------------------------------------- messages

    def join(
        self, *robots: str, position: tuple[float, float] = (0.0, 0.0), at: float | None = None
    ) -> list[Action]:
        out: list[Action] = []
        for robot in robots:
            out += self.deliver(
                RobotState(
                    swarm=SWARM,
                    sender=robot,
                    msg_id=self.msg_id(),
                    robot=robot,
                    position=position,
                    speed=1.0,
                    ready_at=0.0,
                ),
                at,
            )
        return out

    @property
    def auction(self) -> str:
        current = self.auctioneer.current_auction
        assert current is not None
        return current

    def bid_message(
        self,
        sender: str,
        task: str,
        price: float,
        team: Iterable[str] | None = None,
        auction: str | None = None,
        start: float = 0.0,
        finish: float | None = None,
    ) -> Bids:
        """A ``Bids`` frame of ``sender`` carrying one bid, with more to come (as a v4 ``Bid``
        alone: it says nothing of the end of the sender's bidding)."""
        return self.bids_frame(sender, [one_bid(sender, task, price, team, start, finish)], auction)

    def bids_frame(
        self, sender: str, bids: Iterable[Bid], auction: str | None = None, total: int | None = None
    ) -> Bids:
        """``sender``'s frame of ``bids``; with ``total`` its last one (``more=False``)."""
        return Bids(
            swarm=SWARM,
            sender=sender,
            msg_id=self.msg_id(),
            auction_id=auction or self.auction,
            bids=tuple(bids),
            more=total is None,
            total=total or 0,
        )

    def bid(self, sender: str, task: str, price: float, **kw: Any) -> list[Action]:
        at = kw.pop("at", None)
        return self.deliver(self.bid_message(sender, task, price, **kw), at)

    def bids_done(self, sender: str, total: int, auction: str | None = None) -> list[Action]:
        """``sender``'s last frame of the auction, with no bids: it sent ``total`` in all."""
        return self.deliver(self.bids_frame(sender, [], auction, total=total))

    def reply(
        self,
        partner: str,
        inviter: str,
        task: str | tuple[str, ...],
        consent: bool = True,
        auction: str | None = None,
    ) -> list[Action]:
        """``partner``'s answers to ``inviter`` for ``task`` (several tasks: one frame, one answer
        each, all with ``consent``)."""
        tasks = (task,) if isinstance(task, str) else task
        return self.deliver(
            TeamReply(
                swarm=SWARM,
                sender=partner,
                msg_id=self.msg_id(),
                auction_id=auction or self.auction,
                inviter=inviter,
                speed=1.0,
                answers=tuple(
                    TeamAnswer(task_id=t, consent=consent, position=(1.0, 1.0), ready_at=0.0) for t in tasks
                ),
            )
        )

    def ack(
        self, robot: str, task: str, accepted: bool = True, auction: str | None = None, reason: str = ""
    ) -> list[Action]:
        return self.deliver(
            AwardAck(
                swarm=SWARM,
                sender=robot,
                msg_id=self.msg_id(),
                auction_id=auction or self.auction,
                task_id=task,
                accepted=accepted,
                reason=reason,
            )
        )

    def release_ack(self, robot: str, trade: str, task: str, accepted: bool = True) -> list[Action]:
        """``robot`` answers the release of ``task`` in trade ``trade`` (refused: "already started")."""
        return self.deliver(
            ReleaseAck(
                swarm=SWARM,
                sender=robot,
                msg_id=self.msg_id(),
                trade_id=trade,
                task_id=task,
                accepted=accepted,
                reason="" if accepted else "already started",
            )
        )

    def awarded_in(self, task: str) -> str:
        """The auction of the last award of ``task`` the auctioneer sent (or of the current round)."""
        awards = [s.message for s in sends(self.history, "award") if s.message.task_id == task]
        if awards:
            return str(awards[-1].auction_id)
        return self.auctioneer.current_auction or "a0"

    def progress(
        self, robot: str, task: str, status: str, time: float | None = None, **kw: Any
    ) -> list[Action]:
        """``robot`` reports on ``task`` (about the task's last award unless ``auction_id=``)."""
        at = kw.pop("at", None)
        kw.setdefault("auction_id", self.awarded_in(task))
        return self.deliver(
            TaskProgress(
                swarm=SWARM,
                sender=robot,
                msg_id=self.msg_id(),
                task_id=task,
                status=status,  # type: ignore[arg-type]
                time=self.now if time is None else time,
                **kw,
            ),
            at,
        )

    def award(self, task: str, robot: str, price: float = 3.0) -> None:
        """Bid ``robot`` alone for ``task`` in the current round, clear it and acknowledge."""
        self.bid(robot, task, price)
        auction = self.auction
        self.fire("deadline")
        self.ack(robot, task, auction=auction)


def one_bid(
    sender: str,
    task: str,
    price: float,
    team: Iterable[str] | None = None,
    start: float = 0.0,
    finish: float | None = None,
    values: tuple[float, ...] = (),
) -> Bid:
    """A bid of ``sender`` (alone, or for ``team``) for ``task``; a pair meets at (3, 3) at 1 s."""
    robots = tuple(team) if team is not None else (sender,)
    plan = PlanSummary(
        robots=robots,
        start_time=start,
        finish_time=price if finish is None else finish,
        meet_point=(3.0, 3.0) if len(robots) == 2 else None,
        meet_time=1.0 if len(robots) == 2 else None,
    )
    return Bid(task_id=task, price=price, plan=plan, values=values)


# --------------------------------------------------------------------------- reading actions


def refusals(actions: Iterable[Action]) -> list[str]:
    return [a.detail["reason"] for a in actions if isinstance(a, Log) and a.event == "refused"]


def sends(actions: Iterable[Action], kind: str | None = None) -> list[Send]:
    return [a for a in actions if isinstance(a, Send) and (kind is None or a.message.kind == kind)]


def logs(actions: Iterable[Action], event: str) -> list[Log]:
    return [a for a in actions if isinstance(a, Log) and a.event == event]
