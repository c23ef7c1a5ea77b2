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

from launch_scripts.runtime.live import LiveDriver, MarketClock, TimerHeap, configure_logging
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


class Harness:
    def __init__(self, machine: Recorder, time_scale: float = 100.0) -> None:
        self.machine = machine
        self.published: list[tuple[str, bytes]] = []
        self.log = io.StringIO()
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
        )
        self.clock = MarketClock(epoch=time.time(), time_scale=time_scale)
        self.thread = threading.Thread(target=lambda: self.driver.run_worker(self.clock))

    def _publish(self, key: str, payload: bytes) -> None:
        self.published.append((key, payload))

    def __enter__(self) -> Harness:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.driver.stop()
        self.thread.join(timeout=5)
        assert not self.thread.is_alive()

    def wait_for(self, condition: Any, timeout: float = 5.0) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, "timed out"
            time.sleep(0.005)

    def log_lines(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in self.log.getvalue().splitlines()]


def test_start_actions_are_published_with_the_key_for_their_address() -> None:
    machine = Recorder(on_start=[Send(to="r2", message=cancel("me", "t1"))])
    with Harness(machine) as h:
        h.wait_for(lambda: h.published)
    key, payload = h.published[0]
    assert key == "test/s1/r2"
    assert decode(payload) == cancel("me", "t1")
    assert h.driver.stats.sent["cancel"] == 1


def test_decoded_messages_reach_handle_with_market_time() -> None:
    machine = Recorder()
    with Harness(machine, time_scale=10.0) as h:
        time.sleep(0.05)
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
        h.wait_for(lambda: machine.seen)
    event, now = machine.seen[0]
    assert event == cancel("r1", "t1")
    assert 0.4 < now < 5.0  # 10 x wall seconds since the epoch


def test_malformed_bytes_become_a_rejected_event_and_a_log_line() -> None:
    machine = Recorder()
    with Harness(machine) as h:
        h.driver.on_bytes("test/s1/bad", b"\xff not json")
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
        h.wait_for(lambda: len(machine.seen) == 2)
    rejected, _ = machine.seen[0]
    assert isinstance(rejected, Rejected)
    assert rejected.sender_hint == "test/s1/bad"
    assert rejected.reason
    assert machine.seen[1][0] == cancel("r1", "t1")  # the worker carried on
    assert h.driver.stats.rejected == 1
    assert any(line["event"] == "decode_failed" for line in h.log_lines())


def test_a_message_for_another_swarm_is_rejected() -> None:
    machine = Recorder()
    with Harness(machine) as h:
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1", swarm="other")))
        h.wait_for(lambda: machine.seen)
    event, _ = machine.seen[0]
    assert isinstance(event, Rejected) and "other" in event.reason


def test_own_echoed_broadcasts_are_not_handled() -> None:
    machine = Recorder()
    with Harness(machine) as h:
        h.driver.on_bytes("test/s1/*", encode(cancel("me", "t1")))
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t2")))
        h.wait_for(lambda: machine.seen)
        time.sleep(0.05)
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
    with Harness(machine, time_scale=200.0) as h:
        h.wait_for(lambda: len(machine.seen) == 3)
        time.sleep(0.05)
    fired = [(e.name, now) for e, now in machine.seen if isinstance(e, TimerFired)]
    assert [name for name, _ in fired] == ["early", "moved", "late"]
    for (_, now), at in zip(fired, (10.0, 20.0, 30.0), strict=True):
        # never early; late only by the worker's wake-up delay (< 0.2 wall s x 200)
        assert at <= now < at + 40.0


def test_a_message_handled_before_a_due_timer_is_not_dated_after_it() -> None:
    """A bid that arrived in time stays in time even when the worker was busy."""
    machine = Recorder()
    machine.slow = 0.15
    with Harness(machine, time_scale=1.0) as h:
        h.wait_for(lambda: h.driver.clock is not None)
        due = h.clock.now() + 0.08
        machine.replies["arm"] = [StartTimer(name="deadline", at=due)]
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "arm")))
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "slow")))  # keeps the worker busy
        time.sleep(0.02)
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "in-time")))  # before the deadline
        h.wait_for(lambda: len(machine.seen) == 4)
    names = [getattr(e, "task_id", getattr(e, "name", "")) for e, _ in machine.seen]
    assert names == ["arm", "slow", "in-time", "deadline"]
    in_time_now, timer_now = machine.seen[2][1], machine.seen[3][1]
    assert in_time_now <= due  # handled after the due time, dated no later than it
    assert timer_now >= due + 0.05  # the timer itself fired late, at the present


def test_a_message_that_arrived_before_a_due_timer_is_handled_first() -> None:
    machine = Recorder()
    h = Harness(machine, time_scale=1.0)
    # Queued before the worker runs, so both are pending when it starts: the timer at market
    # time 0 is due, but the message arrived earlier still.
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    machine.on_start = [StartTimer(name="deadline", at=0.0)]
    time.sleep(0.01)
    h.clock = MarketClock(epoch=time.time(), time_scale=1.0)  # timer due after the arrival
    with h:
        h.wait_for(lambda: len(machine.seen) == 2)
    assert isinstance(machine.seen[0][0], CancelTask)
    assert machine.seen[1][0] == TimerFired(name="deadline")


def test_handler_exceptions_are_logged_and_the_worker_keeps_going() -> None:
    machine = Recorder()
    with Harness(machine) as h:
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "boom")))
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t2")))
        h.wait_for(lambda: len(machine.seen) == 2)
    assert h.driver.stats.handler_errors == 1
    errors = [line for line in h.log_lines() if line["event"] == "handler_error"]
    assert errors and "bug in the state machine" in errors[0]["error"]
    assert "Traceback" in errors[0]["traceback"]


def test_log_actions_become_json_lines_with_their_detail() -> None:
    machine = Recorder(on_start=[Log(level="warning", event="late_bid", detail={"robot": "r3"})])
    with Harness(machine) as h:
        h.wait_for(lambda: "late_bid" in h.log.getvalue())
    line = next(x for x in h.log_lines() if x["event"] == "late_bid")
    assert line["level"] == "warning" and line["robot"] == "r3" and line["node"] == "me"


def test_local_events_are_handled_in_arrival_order() -> None:
    machine = Recorder()
    with Harness(machine) as h:
        h.driver.on_local(PeerJoined(robot="r1"))
        h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
        h.wait_for(lambda: len(machine.seen) == 2)
    assert machine.seen[0][0] == PeerJoined(robot="r1")


def test_the_worker_stops_by_itself_when_the_machine_is_finished() -> None:
    machine = Recorder()
    machine.finish_after = 1
    h = Harness(machine)
    h.thread.start()
    h.driver.on_bytes("test/s1/me", encode(cancel("r1", "t1")))
    h.thread.join(timeout=5)
    assert not h.thread.is_alive() and h.driver.done.is_set()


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


def test_timer_heap_replaces_and_cancels_by_name() -> None:
    heap = TimerHeap()
    heap.start("a", 3.0)
    heap.start("b", 1.0)
    heap.start("a", 0.5)
    heap.start("c", 2.0)
    heap.cancel("c")
    assert len(heap) == 2
    assert heap.pop() == (0.5, "a")
    assert heap.pop() == (1.0, "b")
    assert heap.next_at() is None
