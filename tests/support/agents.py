"""Test support for the robot agents: an in-memory bus of encoded bytes, and a route checker.

The bus plays the simulator's part for a handful of :class:`~agents.robot.RobotAgent`: every
message goes through :func:`protocol.codec.encode`/:func:`~protocol.codec.decode`; actions go
through the driver kernel's interpreter and timer heap (:mod:`launch_scripts.drive.kernel`); at
one time all pending messages are delivered (first in, first out) before any timer fires (the
kernel's ordering rule); timers fire in time order.

The test itself plays the auctioneer: it reads what robots sent to ``"auctioneer"`` and
injects calls for bids, awards and cancellations.

The route checker is independent of :mod:`agents`: shapely for obstacles, plain arithmetic for
speeds, with the speed limit of each phase of a task given by the test.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from shapely.geometry import LineString, Polygon

from agents.robot import RobotAgent
from auctioneer.bid_book import BookedBid
from launch_scripts.drive.kernel import TimerHeap, perform
from meetpoint import World
from protocol.actions import BROADCAST, Action, Log, Send, TimerFired
from protocol.codec import decode, encode
from protocol.messages import AUCTIONEER_ID, Award, Bids, CallForBids, Message, TeamAnswer, TeamReply
from tests.support.oracle import rect

TimedPoint = tuple[float, float, float]


@dataclass
class Bus:
    """Deterministic driver for robots; the test is the auctioneer."""

    robots: dict[str, RobotAgent]
    now: float = 0.0
    to_auctioneer: list[Message] = field(default_factory=list)
    logs: list[tuple[str, Log]] = field(default_factory=list)
    sent: list[tuple[str, str, Message]] = field(default_factory=list)
    _queue: deque[tuple[str, bytes]] = field(default_factory=deque)
    _timers: TimerHeap = field(default_factory=TimerHeap)
    _seq: int = 0

    def start(self) -> None:
        for robot_id, robot in self.robots.items():
            self._perform(robot_id, robot.start(self.now))
        self.settle()

    def send(self, to: str, message: Message) -> None:
        """Inject a message (as the auctioneer would) and deliver everything pending."""
        self._queue.append((to, encode(message)))
        self.settle()

    def settle(self) -> None:
        """Deliver every pending message at the current time."""
        while self._queue:
            to, frame = self._queue.popleft()
            message = decode(frame)
            targets = list(self.robots) if to == BROADCAST else [to]
            for target in targets:
                if target in self.robots:
                    self._perform(target, self.robots[target].handle(message, self.now))

    def run_until(self, t: float) -> None:
        """Fire timers in time order up to ``t`` (messages at each instant first)."""
        while True:
            self.settle()
            due = self._timers.next_at()
            if due is None or due > t:
                break
            at, robot_id, name = self._timers.pop()
            self.now = max(self.now, at)
            self._perform(robot_id, self.robots[robot_id].handle(TimerFired(name=name), self.now))
        self.now = max(self.now, t)

    def timers_of(self, robot_id: str) -> dict[str, float]:
        return self._timers.armed(robot_id)

    def next_id(self) -> str:
        self._seq += 1
        return f"a{self._seq}"

    def _perform(self, robot_id: str, actions: Iterable[Action]) -> None:
        perform(robot_id, actions, self.now, self._timers, _BusEffects(self))

    def received(self, kind: str, **where: Any) -> list[Any]:
        """Messages sent to the auctioneer of ``kind`` whose fields equal ``where``."""
        return [
            m
            for m in self.to_auctioneer
            if m.kind == kind and all(getattr(m, k) == v for k, v in where.items())
        ]

    def answers(self, **where: Any) -> list[tuple[TeamReply, TeamAnswer]]:
        """Every (frame, answer) of the ``TeamReply`` frames sent to the auctioneer whose fields
        (of the answer, or of its frame: ``auction_id``, ``sender``, ``inviter``) equal ``where``."""
        return [
            (frame, answer)
            for frame in self.to_auctioneer
            if isinstance(frame, TeamReply)
            for answer in frame.answers
            if all(getattr(answer if hasattr(answer, k) else frame, k) == v for k, v in where.items())
        ]

    def bids(self, **where: Any) -> list[BookedBid]:
        """Every bid in the ``Bids`` frames sent to the auctioneer whose fields (of the bid, or
        of its frame: ``auction_id``, ``sender``) equal ``where``, in the order sent."""
        found = [
            BookedBid.of(frame, bid)
            for frame in self.to_auctioneer
            if isinstance(frame, Bids)
            for bid in frame.bids
        ]
        return [b for b in found if all(getattr(b, k) == v for k, v in where.items())]

    def frame_of(self, bid: BookedBid) -> int:
        """The position in ``to_auctioneer`` of the frame that carried ``bid``."""
        return next(
            i for i, m in enumerate(self.to_auctioneer) if isinstance(m, Bids) and m.msg_id == bid.msg_id
        )


def call_for_bids(
    bus: Bus, auction: str, tasks: Sequence[Any], window: float = 0.2, **kw: Any
) -> CallForBids:
    """The auctioneer's call ``auction`` for ``tasks`` at the bus's time (every robot of the bus
    listed unless ``robots=`` says otherwise); ``kw``: more fields of the call."""
    kw.setdefault("robots", tuple(sorted(bus.robots)))
    return CallForBids(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id=bus.next_id(),
        auction_id=auction,
        round=0,
        tasks=tuple(tasks),
        deadline=bus.now + window,
        **kw,
    )


def award_of(bus: Bus, bid: BookedBid, ack_within: float = 1.0, **kw: Any) -> Award:
    """The auctioneer's award of ``bid`` at the bus's time; ``kw``: more fields of the award."""
    return Award(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id=bus.next_id(),
        auction_id=bid.auction_id,
        task_id=bid.task_id,
        plan=bid.plan,
        ack_deadline=bus.now + ack_within,
        **kw,
    )


@dataclass
class _BusEffects:
    """Where the robots' messages and log lines go (the kernel's ``Effects``)."""

    bus: Bus

    def send(self, robot_id: str, action: Send) -> None:
        self.bus.sent.append((robot_id, action.to, action.message))
        if action.to == AUCTIONEER_ID:
            self.bus.to_auctioneer.append(decode(encode(action.message)))
        else:
            self.bus._queue.append((action.to, encode(action.message)))

    def log_action(self, robot_id: str, action: Log) -> None:
        self.bus.logs.append((robot_id, action))


# --------------------------------------------------------------------------- route checking


@dataclass(frozen=True)
class Phase:
    """From ``start`` (s) on, the mover may go at most ``speed`` (m/s)."""

    start: float
    speed: float


def route_problems(
    route: Sequence[TimedPoint],
    phases: Sequence[Phase],
    obstacles: Sequence[Sequence[tuple[float, float]]] = (),
    clearance: float = 0.0,
    rel_tol: float = 1e-6,
) -> list[str]:
    """Everything physically wrong with ``route``: time going back, a leg faster than the speed
    limit of its phase (the phase in force at the leg's midpoint), a leg through an obstacle
    (grown by 99 % of ``clearance``, round corners: inside the planner's mitred margin)."""
    problems: list[str] = []
    polys = [Polygon(o) for o in obstacles]
    grown = [p.buffer(0.99 * clearance) if clearance > 0 else p for p in polys]
    cores = [g.buffer(-1e-7) for g in grown]
    ordered = sorted(phases, key=lambda p: p.start)
    for i, ((t0, x0, y0), (t1, x1, y1)) in enumerate(itertools.pairwise(route)):
        if t1 < t0 - 1e-9:
            problems.append(f"leg {i}: time goes back from {t0} to {t1}")
            continue
        step = math.hypot(x1 - x0, y1 - y0)
        if step <= 1e-12:
            continue
        mid = 0.5 * (t0 + t1)
        limit = ordered[0].speed
        for phase in ordered:
            if phase.start <= mid + 1e-12:
                limit = phase.speed
        if t1 - t0 <= 0 or step / (t1 - t0) > limit * (1 + rel_tol):
            speed = math.inf if t1 <= t0 else step / (t1 - t0)
            problems.append(f"leg {i}: {speed:.6f} m/s > limit {limit} m/s at t={mid:.3f}")
        seg = LineString([(x0, y0), (x1, y1)])
        for j, core in enumerate(cores):
            if seg.intersects(core):
                problems.append(f"leg {i}: {seg.wkt} crosses obstacle {j}")
    return problems


def position_on(route: Sequence[TimedPoint], t: float) -> tuple[float, float]:
    """Where a mover on ``route`` is at ``t`` (linear between waypoints; clamped at the ends)."""
    if t <= route[0][0]:
        return route[0][1], route[0][2]
    for (t0, x0, y0), (t1, x1, y1) in itertools.pairwise(route):
        if t0 <= t <= t1:
            f = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
            return x0 + f * (x1 - x0), y0 + f * (y1 - y0)
    return route[-1][1], route[-1][2]


# --------------------------------------------------------------------------- the agent tests' world

# A 20 m x 20 m room with one 8 m x 6 m obstacle in the middle; three robots with their speeds
# (m/s) and start positions (metres).
SPEC: dict[str, Any] = {
    "obstacles": [rect(6.0, 6.0, 14.0, 12.0)],
    "bounds": (0.0, 0.0, 20.0, 20.0),
    "clearance": 0.25,
}
WORLD = World(**SPEC)
SPEEDS = {"r1": 1.0, "r2": 1.5, "r3": 1.0}
STARTS = {"r1": (2.0, 7.0), "r2": (10.0, 2.0), "r3": (18.0, 18.0)}
