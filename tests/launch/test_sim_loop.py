"""The simulator's bus, clock and timers, driven by tiny fake state machines.

These pin the driver's own rules (docs/CONTRACTS.md "Drivers"), independently of the real
auctioneer and agents: encoded bytes on the bus, messages before timers at equal times, stable
order, timer replacement and cancellation, broadcasts, undecodable bytes, dead robots.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from launch_scripts.drive.sim import EventLoop
from protocol.actions import (
    BROADCAST,
    CancelTimer,
    Log,
    PeerJoined,
    PeerLost,
    Rejected,
    Send,
    StartTimer,
    TimerFired,
)
from protocol.codec import decode, encode
from protocol.messages import (
    AUCTIONEER_ID,
    Bid,
    Bids,
    CallForBids,
    Message,
    PlanSummary,
    RobotState,
    VisitTask,
)

SWARM = "test"


def _cfb(deadline: float, n: int) -> CallForBids:
    return CallForBids(
        swarm=SWARM,
        sender=AUCTIONEER_ID,
        msg_id=f"a{n}",
        auction_id=f"auc{n}",
        round=n,
        tasks=(VisitTask(id="v1", location=(1.0, 2.0)),),
        deadline=deadline,
    )


@dataclass
class FakeAuctioneer:
    """Announces one round at start with a deadline ``window`` later; clears at the deadline."""

    window: float
    seen: list[tuple[float, str]] = field(default_factory=list)
    bids_at_clear: list[str] = field(default_factory=list)
    cleared_at: float | None = None
    events: list[object] = field(default_factory=list)

    def start(self, now: float) -> list[object]:
        return [
            Send(to=BROADCAST, message=_cfb(now + self.window, 0)),
            StartTimer(name="close", at=now + self.window),
        ]

    def handle(self, event: object, now: float) -> list[object]:
        self.events.append(event)
        if isinstance(event, Bids):
            self.seen.append((now, event.sender))
        elif isinstance(event, TimerFired) and event.name == "close":
            self.cleared_at = now
            self.bids_at_clear = [s for _, s in self.seen]
            return [Log(level="info", event="cleared", detail={"bids": len(self.seen)})]
        return []

    @property
    def finished(self) -> bool:
        return self.cleared_at is not None


@dataclass
class FakeRobot:
    """Bids on every call for bids; counts what it received."""

    rid: str
    received: list[Message | object] = field(default_factory=list)

    def start(self, now: float) -> list[object]:
        state = RobotState(
            swarm=SWARM,
            sender=self.rid,
            msg_id=f"{self.rid}-0",
            robot=self.rid,
            position=(0.0, 0.0),
            speed=1.0,
            ready_at=now,
        )
        return [Send(to=AUCTIONEER_ID, message=state)]

    def handle(self, event: object, now: float) -> list[object]:
        self.received.append(event)
        if isinstance(event, CallForBids):
            bid = Bid(
                task_id="v1",
                price=1.0,
                plan=PlanSummary(robots=(self.rid,), start_time=now, finish_time=now + 1.0),
            )
            frame = Bids(
                swarm=SWARM,
                sender=self.rid,
                msg_id=f"{self.rid}-bid",
                auction_id=event.auction_id,
                bids=(bid,),
                total=1,
            )
            return [Send(to=AUCTIONEER_ID, message=frame)]
        return []


def _swarm(window: float = 0.0, robots: int = 3) -> tuple[FakeAuctioneer, dict[str, FakeRobot]]:
    return FakeAuctioneer(window=window), {f"r{i}": FakeRobot(f"r{i}") for i in range(robots)}


def _loop(auct: FakeAuctioneer, robots: dict[str, FakeRobot], **kwargs: object) -> EventLoop:
    return EventLoop({AUCTIONEER_ID: auct, **robots}, **kwargs)  # type: ignore[arg-type]


def test_every_bid_sent_at_the_deadline_time_arrives_before_the_timer_fires() -> None:
    auct, robots = _swarm(window=0.0)
    loop = _loop(auct, robots)
    loop.start()
    assert loop.run(until=lambda: auct.finished)
    assert auct.cleared_at == 0.0
    assert auct.bids_at_clear == ["r0", "r1", "r2"]


def test_the_bus_carries_encoded_bytes_and_the_recipient_gets_a_decoded_copy() -> None:
    frames: list[bytes] = []

    def recording_encode(msg: Message) -> bytes:
        data = encode(msg)
        frames.append(data)
        return data

    auct, robots = _swarm()
    loop = _loop(auct, robots, encode=recording_encode)
    loop.start()
    loop.run(until=lambda: auct.finished)
    # 3 robot states + 1 broadcast + 3 bids, each encoded once.
    assert len(frames) == 7
    assert all(isinstance(f, bytes) for f in frames)
    cfb = next(e for e in robots["r0"].received if isinstance(e, CallForBids))
    assert cfb == decode(frames[0])
    assert cfb is not next(e for e in robots["r1"].received if isinstance(e, CallForBids))


def test_broadcast_reaches_every_robot_but_not_the_auctioneer_or_the_sender() -> None:
    @dataclass
    class Shouter(FakeRobot):
        def start(self, now: float) -> list[object]:
            return [Send(to=BROADCAST, message=_cfb(0.0, 9))]

    auct = FakeAuctioneer(window=0.0)
    robots: dict[str, FakeRobot] = {"r0": Shouter("r0"), "r1": FakeRobot("r1")}
    loop = _loop(auct, robots)
    loop.start()
    loop.run(until=lambda: False)
    r0_calls = [e for e in robots["r0"].received if isinstance(e, CallForBids)]
    r1_calls = [e for e in robots["r1"].received if isinstance(e, CallForBids)]
    assert [c.msg_id for c in r0_calls] == ["a0"]  # not its own broadcast
    assert sorted(c.msg_id for c in r1_calls) == ["a0", "a9"]
    assert not any(isinstance(e, CallForBids) for e in auct.events)


def test_auctioneer_sees_each_robot_join_before_its_first_message() -> None:
    auct, robots = _swarm()
    loop = _loop(auct, robots)
    loop.start()
    loop.run(until=lambda: auct.finished)
    kinds = [
        e.robot if isinstance(e, PeerJoined) else f"state:{e.robot}"
        for e in auct.events
        if isinstance(e, PeerJoined | RobotState)
    ]
    for rid in robots:
        assert kinds.index(rid) < kinds.index(f"state:{rid}")


@dataclass
class TimerMachine:
    """Starts, restarts and cancels timers; records when each fires."""

    fired: list[tuple[float, str]] = field(default_factory=list)

    def start(self, now: float) -> list[object]:
        return [
            StartTimer(name="a", at=5.0),
            StartTimer(name="b", at=2.0),
            StartTimer(name="c", at=3.0),
            StartTimer(name="a", at=1.0),  # replaces a@5
            CancelTimer(name="c"),
            StartTimer(name="past", at=-4.0),  # in the past: fires now
            StartTimer(name="tie1", at=2.0),
            StartTimer(name="tie2", at=2.0),
        ]

    def handle(self, event: object, now: float) -> list[object]:
        assert isinstance(event, TimerFired)
        self.fired.append((now, event.name))
        if event.name == "a":
            return [StartTimer(name="again", at=now)]
        return []


def test_timers_fire_in_time_order_replaced_and_cancelled_ones_do_not() -> None:
    m = TimerMachine()
    loop = EventLoop({"r1": m})  # type: ignore[dict-item]
    loop.start()
    loop.run(until=lambda: False)
    assert m.fired == [
        (0.0, "past"),
        (1.0, "a"),
        (1.0, "again"),
        (2.0, "b"),
        (2.0, "tie1"),
        (2.0, "tie2"),
    ]
    assert loop.now == 2.0


def test_undecodable_bytes_reach_the_recipient_as_rejected_with_a_reason() -> None:
    def corrupt_bids(msg: Message) -> bytes:
        return b'{"kind": "bids", "v": 5' if isinstance(msg, Bids) else encode(msg)

    auct, robots = _swarm(robots=2)
    loop = _loop(auct, robots, encode=corrupt_bids)
    loop.start()
    loop.run(until=lambda: auct.finished)
    rejected = [e for e in auct.events if isinstance(e, Rejected)]
    assert [r.sender_hint for r in rejected] == ["r0", "r1"]
    assert all(r.reason for r in rejected)
    assert auct.bids_at_clear == []
    assert loop.stats.rejected == 2
    assert any(json.loads(line)["type"] == "rejected" for line in loop.log)


def test_a_dead_robot_gets_no_messages_fires_no_timers_and_the_auctioneer_hears_of_it() -> None:
    auct, robots = _swarm(window=1.0)
    loop = _loop(auct, robots)
    loop.schedule_peer("r1", at=0.0)
    loop.start()
    loop.run(until=lambda: auct.finished)
    # r1 died at t=0 after every message of t=0 was delivered (peer events follow messages),
    # so it did bid; but it hears nothing after its death.
    lost = [e for e in auct.events if isinstance(e, PeerLost)]
    assert [e.robot for e in lost] == ["r1"]
    count = len(robots["r1"].received)
    loop.schedule_peer("r2", at=0.5)
    loop.run(until=lambda: False)
    assert len(robots["r1"].received) == count


def test_the_event_log_is_the_same_on_every_run_and_is_json_lines() -> None:
    logs = []
    for _ in range(2):
        auct, robots = _swarm(window=0.25)
        loop = _loop(auct, robots)
        loop.schedule_peer("r2", at=0.1)
        loop.start()
        loop.run(until=lambda: auct.finished)  # noqa: B023 - evaluated inside the iteration
        logs.append("\n".join(loop.log))
    assert logs[0] == logs[1]
    entries = [json.loads(line) for line in logs[0].splitlines()]
    types = {e["type"] for e in entries}
    assert {"msg", "timer", "peer", "log"} <= types
    assert [e["t"] for e in entries] == sorted(e["t"] for e in entries)
    bid = next(e for e in entries if e["type"] == "msg" and e["kind"] == "bids")
    assert bid["msg"]["sender"] == bid["from"]
