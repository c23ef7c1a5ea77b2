"""Drive an :class:`~auctioneer.auctioneer.Auctioneer` by hand, the way a driver would.

Every message goes through ``protocol.codec.encode``/``decode`` in both directions (what the
auctioneer receives and what it sends), so these tests exercise the wire format too.  Timers are
kept like a driver keeps them: ``StartTimer`` arms or replaces, ``CancelTimer`` disarms.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from auctioneer.auctioneer import Auctioneer
from auctioneer.config import MarketConfig
from protocol.actions import Action, CancelTimer, Event, Log, Send, StartTimer, TimerFired
from protocol.codec import decode, encode
from protocol.messages import (
    AwardAck,
    Bid,
    Message,
    PlanSummary,
    PushTask,
    RendezvousTask,
    RobotState,
    TaskProgress,
    TeamReply,
    VisitTask,
)

SWARM = "s1"
Task = VisitTask | PushTask | RendezvousTask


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
        **market: Any,
    ) -> None:
        # The one-award-per-round, re-price-everything market these tests pin down; the standing
        # book, multi-award and trading have their own tests.
        engine = {"standing_bids": False, "multi_award": False, "trading": False}
        config = MarketConfig(**{**engine, **market})
        self.auctioneer = Auctioneer(SWARM, tasks, config, robots, cancellations)
        self.now = 0.0
        self.timers: dict[str, float] = {}
        self.history: list[Action] = []
        self._ids = 0
        self.started = self._record(self.auctioneer.start(0.0))

    # ----------------------------------------------------------------- plumbing

    def _record(self, actions: list[Action]) -> list[Action]:
        checked: list[Action] = []
        for action in actions:
            if isinstance(action, Send):
                # what the auctioneer sends must survive the wire unchanged
                assert decode(encode(action.message)) == action.message
            elif isinstance(action, StartTimer):
                self.timers[action.name] = action.at
            elif isinstance(action, CancelTimer):
                self.timers.pop(action.name, None)
            checked.append(action)
        self.history.extend(checked)
        return checked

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
            self.timers.pop(event.name, None)  # a fired timer is gone, even one fired early
        return self._record(self.auctioneer.handle(event, self.now))

    def fire(self, name: str) -> list[Action]:
        """Fire an armed timer at its time (``name`` may be a prefix such as ``"deadline"``)."""
        matches = [n for n in self.timers if n == name or n.startswith(name + ":")]
        assert len(matches) == 1, f"timer {name!r}: armed {sorted(self.timers)}"
        at = self.timers.pop(matches[0])
        return self.event(TimerFired(name=matches[0]), at)

    def run_timers_until(self, t: float) -> list[Action]:
        """Fire every timer due by ``t`` in time order (as a driver would), then move to ``t``."""
        out: list[Action] = []
        while self.timers:
            name, at = min(self.timers.items(), key=lambda item: (item[1], item[0]))
            if at > t:
                break
            del self.timers[name]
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
    ) -> Bid:
        robots = tuple(team) if team is not None else (sender,)
        plan = PlanSummary(
            robots=robots,
            start_time=start,
            finish_time=price if finish is None else finish,
            meet_point=(3.0, 3.0) if len(robots) == 2 else None,
            meet_time=1.0 if len(robots) == 2 else None,
        )
        return Bid(
            swarm=SWARM,
            sender=sender,
            msg_id=self.msg_id(),
            auction_id=auction or self.auction,
            task_id=task,
            price=price,
            plan=plan,
        )

    def bid(self, sender: str, task: str, price: float, **kw: Any) -> list[Action]:
        at = kw.pop("at", None)
        return self.deliver(self.bid_message(sender, task, price, **kw), at)

    def reply(
        self, partner: str, inviter: str, task: str, consent: bool = True, auction: str | None = None
    ) -> list[Action]:
        return self.deliver(
            TeamReply(
                swarm=SWARM,
                sender=partner,
                msg_id=self.msg_id(),
                auction_id=auction or self.auction,
                task_id=task,
                inviter=inviter,
                consent=consent,
                position=(1.0, 1.0),
                speed=1.0,
                ready_at=0.0,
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

    def progress(
        self, robot: str, task: str, status: str, time: float | None = None, **kw: Any
    ) -> list[Action]:
        at = kw.pop("at", None)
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


# --------------------------------------------------------------------------- reading actions


def refusals(actions: Iterable[Action]) -> list[str]:
    return [a.detail["reason"] for a in actions if isinstance(a, Log) and a.event == "refused"]


def sends(actions: Iterable[Action], kind: str | None = None) -> list[Send]:
    return [a for a in actions if isinstance(a, Send) and (kind is None or a.message.kind == kind)]


def logs(actions: Iterable[Action], event: str) -> list[Log]:
    return [a for a in actions if isinstance(a, Log) and a.event == event]
