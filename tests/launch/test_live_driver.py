"""The live driver's worker, without a network: bytes in through the callback entry points,
``publish`` captured.  (The tests in ``tests/integration/`` run it over real zenoh.)"""

from __future__ import annotations

import io
import json
import threading
import time
from typing import Any

import pydantic
import pytest

from launch_scripts.drive.kernel import TimerHeap
from launch_scripts.runtime.live import LiveDriver, MarketClock, configure_logging
from protocol import keys
from protocol.actions import (
    Action,
    CancelTimer,
    Event,
    Log,
    PeerJoined,
    Rejected,
    Send,
    StartTimer,
    TimerFired,
)
from protocol.authority import Gate, Limits
from protocol.codec import RemoteProtocolError
from protocol.messages import MESSAGE_ADAPTER, CancelTask

SWARM = "s1"


def encode(message: Any) -> bytes:
    return MESSAGE_ADAPTER.dump_json(message)


def decode(data: bytes) -> Any:
    return MESSAGE_ADAPTER.validate_json(data)


def cancel(sender: str, task: str, msg_id: str = "m1", swarm: str = SWARM) -> CancelTask:
    return CancelTask(swarm=swarm, sender=sender, msg_id=msg_id, task_id=task)


class Recorder:
    """A tiny state machine: records what it handles and replays scripted actions."""

    def __init__(self, on_start: list[Action] | None = None) -> None:
        self.on_start = on_start or []
        self.seen: list[tuple[Event, float]] = []
        self.replies: dict[str, list[Action]] = {}
        self.finish_after: int | None = None
        self.slow = 0.0

    def start(self, now: float) -> list[Action]:
        return list(self.on_start)

    def handle(self, event: Event, now: float) -> list[Action]:
        self.seen.append((event, now))
        if isinstance(event, CancelTask) and event.task_id == "boom":
            raise RuntimeError("bug in the state machine")
        if isinstance(event, CancelTask) and event.task_id == "slow":
            time.sleep(self.slow)
        key = event.name if isinstance(event, TimerFired) else getattr(event, "task_id", "")
        return list(self.replies.get(key, []))

    @property
    def finished(self) -> bool:
        return self.finish_after is not None and len(self.seen) >= self.finish_after


class FakeWall:
    """The driver's wall clock (Unix seconds), moved by the test."""

    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


EPOCH = 1000.0


class Harness:
    """A driver on a fake wall clock; the test calls :meth:`LiveDriver.handle_due` itself (no
    worker thread), so every market time it sees is exact."""

    def __init__(self, machine: Recorder, time_scale: float = 100.0, gate: Gate | None = None) -> None:
        self.machine = machine
        self.published: list[tuple[str, bytes]] = []
        self.log = io.StringIO()
        self.wall = FakeWall(EPOCH)
        self.driver = LiveDriver(
            machine=machine,
            node_id="me",
            swarm=SWARM,
            publish=self._publish,
            key_for_send=lambda swarm, send: f"test/{swarm}/{send.to}",
            decode=decode,
            encode=encode,
            decode_errors=(pydantic.ValidationError,),
            logger=configure_logging("me", "debug", self.log),
            finished=lambda: machine.finished,
            wall=self.wall,
            gate=gate,
        )
        self.clock = MarketClock(epoch=EPOCH, time_scale=time_scale)

    def _publish(self, key: str, payload: bytes) -> None:
        self.published.append((key, payload))

    def begin(self) -> Harness:
        self.driver.begin(self.clock)
        return self

    def at(self, wall: float) -> None:
        """Move the wall clock to ``wall`` and handle everything due."""
        self.wall.t = wall
        self.driver.handle_due()

    def log_lines(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in self.log.getvalue().splitlines()]


def test_start_actions_are_published_with_the_key_for_their_address() -> None:
    machine = Recorder(on_start=[Send(to="r2", message=cancel("me", "t1"))])
    h = Harness(machine).begin()
    assert len(h.published) == 1
    key, payload = h.published[0]
    assert key == "test/s1/r2"
    assert decode(payload) == cancel("me", "t1")
    assert h.driver.stats.sent["cancel"] == 1


def test_decoded_messages_reach_handle_with_market_time() -> None:
    machine = Recorder()
    h = Harness(machine, time_scale=10.0).begin()
    h.wall.t = EPOCH + 0.5
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.at(EPOCH + 0.75)
    # handled at the present: 10 x 0.75 wall seconds since the epoch
    assert machine.seen == [(cancel("r1", "t1"), 7.5)]


def test_malformed_bytes_become_a_rejected_event_and_a_log_line() -> None:
    machine = Recorder()
    h = Harness(machine).begin()
    h.driver.on_bytes("test/s1/bad", b"\xff not json")
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.at(EPOCH)
    assert len(machine.seen) == 2
    rejected, _ = machine.seen[0]
    assert isinstance(rejected, Rejected)
    assert rejected.sender_hint == "test/s1/bad"
    assert rejected.reason
    assert machine.seen[1][0] == cancel("r1", "t1")  # the worker carried on
    assert h.driver.stats.rejected == 1
    assert [line["event"] for line in h.log_lines()].count("decode_failed") == 1


def test_a_message_for_another_swarm_is_rejected() -> None:
    machine = Recorder()
    h = Harness(machine).begin()
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1", swarm="other")))
    h.at(EPOCH)
    [(event, _)] = machine.seen
    assert isinstance(event, Rejected) and "other" in event.reason


def test_own_echoed_broadcasts_are_not_handled() -> None:
    machine = Recorder()
    h = Harness(machine).begin()
    h.driver.on_bytes("test/s1/*", encode(cancel("me", "t1")))
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t2")))
    h.at(EPOCH)
    assert [e for e, _ in machine.seen] == [cancel("r1", "t2")]


def test_timers_fire_in_order_at_their_market_time_and_restarting_replaces() -> None:
    machine = Recorder(
        on_start=[
            StartTimer(name="late", at=30.0),
            StartTimer(name="early", at=10.0),
            StartTimer(name="moved", at=5.0),
            StartTimer(name="moved", at=20.0),
            StartTimer(name="cancelled", at=15.0),
            CancelTimer(name="cancelled"),
        ]
    )
    h = Harness(machine, time_scale=160.0).begin()
    h.at(EPOCH + 0.05)  # market 8: nothing due yet
    assert machine.seen == []
    h.at(EPOCH + 0.0625)  # market 10: "early", at its time
    h.at(EPOCH + 0.125)  # market 20: "moved", the replacement (not the one at 5)
    h.at(EPOCH + 0.3125)  # market 50: the worker is late for "late": it fires at the present
    fired = [(e.name, now) for e, now in machine.seen if isinstance(e, TimerFired)]
    assert fired == [("early", 10.0), ("moved", 20.0), ("late", 50.0)]
    assert len(h.driver.timers) == 0


def test_a_message_handled_before_a_due_timer_is_not_dated_after_it() -> None:
    """A bid that arrived in time stays in time even when the worker was busy."""
    machine = Recorder()
    h = Harness(machine, time_scale=1.0).begin()
    machine.replies["arm"] = [StartTimer(name="deadline", at=0.5)]
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "arm")))
    h.at(EPOCH + 0.25)
    h.wall.t = EPOCH + 0.375
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "in-time")))  # before the deadline
    h.at(EPOCH + 0.75)  # the worker comes back after the deadline
    names = [getattr(e, "task_id", getattr(e, "name", "")) for e, _ in machine.seen]
    assert names == ["arm", "in-time", "deadline"]
    # handled after the due time, dated at it; the timer itself fired late, at the present
    assert [now for _, now in machine.seen] == [0.25, 0.5, 0.75]


def test_a_message_that_arrived_after_a_due_timer_is_handled_after_it() -> None:
    machine = Recorder()
    h = Harness(machine, time_scale=1.0).begin()
    machine.replies["arm"] = [StartTimer(name="deadline", at=0.5)]
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "arm")))
    h.at(EPOCH + 0.25)
    h.wall.t = EPOCH + 0.625
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "late")))
    h.at(EPOCH + 0.75)
    assert [(getattr(e, "task_id", getattr(e, "name", "")), now) for e, now in machine.seen] == [
        ("arm", 0.25),
        ("deadline", 0.75),
        ("late", 0.75),
    ]


def test_a_message_that_arrived_before_a_due_timer_is_handled_first() -> None:
    machine = Recorder(on_start=[StartTimer(name="deadline", at=0.0)])
    h = Harness(machine, time_scale=1.0)
    # Queued before the machine starts: the timer at market time 0 is due at once, but the
    # message arrived earlier still (before the epoch).
    h.wall.t = EPOCH - 0.5
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.wall.t = EPOCH
    h.begin()
    h.at(EPOCH)
    assert machine.seen == [(cancel("r1", "t1"), 0.0), (TimerFired(name="deadline"), 0.0)]


def test_at_the_same_instant_a_message_comes_before_a_timer() -> None:
    machine = Recorder(on_start=[StartTimer(name="deadline", at=2.0)])
    h = Harness(machine, time_scale=4.0).begin()
    h.wall.t = EPOCH + 0.5  # market 2.0: the timer's own instant
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.at(EPOCH + 0.5)
    assert machine.seen == [(cancel("r1", "t1"), 2.0), (TimerFired(name="deadline"), 2.0)]


def test_handler_exceptions_are_logged_and_the_worker_keeps_going() -> None:
    machine = Recorder()
    h = Harness(machine).begin()
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "boom")))
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t2")))
    h.at(EPOCH)
    assert len(machine.seen) == 2
    assert h.driver.stats.handler_errors == 1
    errors = [line for line in h.log_lines() if line["event"] == "handler_error"]
    assert len(errors) == 1 and "bug in the state machine" in errors[0]["error"]
    assert "Traceback" in errors[0]["traceback"]


def test_log_actions_become_json_lines_with_their_detail() -> None:
    machine = Recorder(on_start=[Log(level="warning", event="late_bid", detail={"robot": "r3"})])
    h = Harness(machine, time_scale=10.0)
    h.wall.t = EPOCH + 0.25
    h.begin()
    [line] = [x for x in h.log_lines() if x["event"] == "late_bid"]
    assert line["level"] == "warning" and line["robot"] == "r3" and line["node"] == "me"
    assert line["market_time"] == 2.5


def test_local_events_are_handled_in_arrival_order() -> None:
    machine = Recorder()
    h = Harness(machine).begin()
    h.driver.on_local(PeerJoined(robot="r1"))
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.at(EPOCH)
    assert [e for e, _ in machine.seen] == [PeerJoined(robot="r1"), cancel("r1", "t1")]


def test_the_last_frames_of_a_flood_are_reported_a_second_later_though_no_frame_follows() -> None:
    # a bucket of 2 frames that never refills: of 5 frames at once, 3 are over the rate
    gate = Gate(SWARM, "me", roster=["r1"], limits=Limits(rate=1e-9, burst=2.0))
    h = Harness(Recorder(), gate=gate).begin()
    for _ in range(5):
        h.driver.on_bytes(keys.robot_inbox_key(SWARM, "me", "r1"), b"{}")
    h.at(EPOCH)

    def reported() -> list[int]:
        return [
            line["count"]
            for line in h.log_lines()
            if line.get("event") == "refused_on_arrival" and line.get("reason") == "rate_limited"
        ]

    assert reported() == [1]  # the first at once, the next two held for a second
    h.at(EPOCH + 0.5)
    assert reported() == [1]
    h.at(EPOCH + 1.0)  # nothing arrived since: the two are reported all the same
    assert reported() == [1, 2]
    counts = [e.count for e, _ in h.machine.seen if isinstance(e, Rejected) and e.code == "rate_limited"]
    assert counts == [1, 2]


def test_the_worker_thread_stops_by_itself_when_the_machine_is_finished() -> None:
    machine = Recorder()
    machine.finish_after = 1
    h = Harness(machine)
    thread = threading.Thread(target=lambda: h.driver.run_worker(h.clock))
    thread.start()
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    thread.join(timeout=5)
    assert not thread.is_alive() and h.driver.done.is_set()
    assert h.driver.failure is None and [e for e, _ in machine.seen] == [cancel("r1", "t1")]


def test_the_worker_thread_stops_when_asked() -> None:
    machine = Recorder()
    h = Harness(machine)
    thread = threading.Thread(target=lambda: h.driver.run_worker(h.clock))
    thread.start()
    h.driver.stop()
    thread.join(timeout=5)
    assert not thread.is_alive() and h.driver.done.is_set() and h.driver.failure is None


def test_market_clock_maps_wall_to_market_time_and_back() -> None:
    clock = MarketClock(epoch=1000.0, time_scale=4.0)
    assert clock.market_time(1002.5) == 10.0
    assert clock.wall_time(10.0) == 1002.5
    assert clock.market_time(999.0) == 0.0  # never negative
    assert MarketClock.from_bytes(clock.to_bytes("s1"), "s1") == clock
    with pytest.raises(ValueError, match="swarm"):
        MarketClock.from_bytes(clock.to_bytes("s1"), "s2")
    with pytest.raises(ValueError, match="epoch: Field required"):
        MarketClock.from_bytes(b"{}", "s1")


@pytest.mark.parametrize(
    ("frame", "reason"),
    [
        (b'{"swarm":"s1","epoch":NaN,"time_scale":1}', "non_finite_number"),
        (b'{"swarm":"s1","epoch":1e999,"time_scale":1}', "non_finite_number"),
        (b'{"swarm":"s1","epoch":-1,"time_scale":1}', "invalid_clock"),
        (b'{"swarm":"s1","epoch":"5","time_scale":1}', "invalid_clock"),
        (b'{"swarm":"s1","epoch":5,"time_scale":1,"extra":0}', "invalid_clock"),
        (b'{"swarm":"s1","epoch":5,"epoch":6,"time_scale":1}', "duplicate_key"),
        (b"[" * 2000 + b"]" * 2000, "too_deep"),
        (b"[" * 200_000, "oversize_frame"),
        (b"\xff\xfe", "bad_json"),
        (b"[]", "not_an_object"),
    ],
)
def test_a_hostile_clock_frame_is_a_protocol_error_never_a_crash(frame: bytes, reason: str) -> None:
    """The clock key goes through the same strict decoder as messages (a NaN epoch failed every
    task, deep JSON raised RecursionError in every robot's callback)."""
    with pytest.raises(RemoteProtocolError) as caught:
        MarketClock.from_bytes(frame, "s1")
    assert caught.value.reason == reason
    with pytest.raises(ValueError, match="time_scale"):
        MarketClock(epoch=0.0, time_scale=0.0)


def test_timer_heap_replaces_and_cancels_by_owner_and_name() -> None:
    heap = TimerHeap()
    heap.start("me", "a", 3.0)
    heap.start("me", "b", 1.0)
    heap.start("me", "a", 0.5)
    heap.start("me", "c", 2.0)
    heap.start("you", "a", 0.75)
    heap.cancel("me", "c")
    assert len(heap) == 3
    assert heap.armed("me") == {"a": 0.5, "b": 1.0}
    assert heap.pop() == (0.5, "me", "a")
    heap.cancel_all("you")
    assert heap.pop() == (1.0, "me", "b")
    assert heap.next_at() is None


def test_a_clock_names_the_auctioneer_life_that_put_it_and_the_higher_life_wins() -> None:
    from launch_scripts.runtime.live import _incarnation_of, _rank_against
    from protocol.clock import decode_clock

    clock = MarketClock(epoch=1700000000.25, time_scale=10.0)
    mine = (1, 1700000000300)
    heard = decode_clock(clock.to_bytes("s1", *mine), "s1")
    assert (heard.term, heard.life, heard.epoch) == (1, 1700000000300, 1700000000.25)
    assert _rank_against(mine, heard) == "same"
    restarted = decode_clock(clock.to_bytes("s1", 2, 1700000000300), "s1")
    assert _rank_against(mine, restarted) == "outranked"  # a newer term: we stand down
    rival = decode_clock(clock.to_bytes("s1", 1, 1700000009999), "s1")
    assert _rank_against(mine, rival) == "outranks"  # same term, started later: it stands down
    assert _incarnation_of("i1700000000300.m") == 1700000000300 and _incarnation_of("m") == 0


def test_a_steps_frames_for_robots_are_put_before_its_frames_for_the_auctioneer() -> None:
    """Each group keeps its order; what is no ``Send`` keeps its place in the rest."""
    from protocol.actions import BROADCAST
    from protocol.messages import AUCTIONEER_ID

    step: list[Action] = [
        Send(to=AUCTIONEER_ID, message=cancel("me", "ack", "m1")),
        Log(level="info", event="committed"),
        Send(to=AUCTIONEER_ID, message=cancel("me", "state", "m2")),
        Send(to=BROADCAST, message=cancel("me", "state", "m3")),
        Send(to="r2", message=cancel("me", "reply", "m4")),
    ]
    h = Harness(Recorder(on_start=step)).begin()
    assert [(key, decode(payload).msg_id) for key, payload in h.published] == [
        ("test/s1/*", "m3"),
        ("test/s1/r2", "m4"),
        ("test/s1/auctioneer", "m1"),
        ("test/s1/auctioneer", "m2"),
    ]
    assert [line["event"] for line in h.log_lines()] == ["committed"]


def test_frames_for_robots_alone_are_put_in_the_order_the_machine_gave() -> None:
    """An auctioneer's step (an award to one robot, then a call to all) keeps its order."""
    from protocol.actions import BROADCAST

    step: list[Action] = [
        Send(to="r1", message=cancel("me", "award", "m1")),
        Send(to=BROADCAST, message=cancel("me", "call", "m2")),
        Send(to="r2", message=cancel("me", "award", "m3")),
    ]
    h = Harness(Recorder(on_start=step)).begin()
    assert [decode(payload).msg_id for _key, payload in h.published] == ["m1", "m2", "m3"]


def test_a_winner_puts_its_new_state_for_its_peers_before_the_ack_that_opens_the_next_round() -> None:
    """A real robot's award step: the machine acks first and broadcasts its new state after (the
    simulator delivers both before the next call); live, the ack opens the next round at once,
    so the state must be on the wire first, or a peer prices that call on the old state."""
    from agents.robot import RobotAgent
    from protocol.actions import BROADCAST
    from protocol.messages import AUCTIONEER_ID, VisitTask
    from tests.support.agents import SPEEDS, STARTS, WORLD, Bus, award_of, call_for_bids

    bus = Bus(robots={n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in ("r1", "r2")})
    bus.start()
    auction = bus.next_id()
    bus.send(BROADCAST, call_for_bids(bus, auction, [VisitTask(id="v", location=(5.0, 5.0))]))
    (bid,) = bus.bids(auction_id=auction, sender="r1")
    step = bus.robots["r1"].handle(award_of(bus, bid), bus.now)
    given = [(a.to, a.message.kind) for a in step if isinstance(a, Send)]
    assert given.index((AUCTIONEER_ID, "award_ack")) < given.index((BROADCAST, "robot_state"))

    h = Harness(Recorder(on_start=step)).begin()
    put = [(key, decode(payload).kind) for key, payload in h.published]
    assert put.index(("test/s1/*", "robot_state")) < put.index(("test/s1/auctioneer", "award_ack"))
