"""The market clock that stands still while the market deliberates: its wire frame, its arithmetic,
and the live driver following it (a driver on a fake wall clock, no network; the integration test
``test_a_run_on_the_held_clock_is_the_simulated_market`` runs it over real zenoh)."""

from __future__ import annotations

import io
import json
from typing import Any

import pytest

from launch_scripts.runtime.clock_hold import ClockHold
from launch_scripts.runtime.live import LiveDriver, MarketClock, configure_logging
from protocol.actions import Action, Event, Send, StartTimer, TimerFired
from protocol.clock import encode_clock
from protocol.codec import RemoteProtocolError, decode, encode
from protocol.messages import AUCTIONEER_ID, CallForBids, CancelTask
from protocol.tasks.visit import VisitTask

SWARM = "s1"
EPOCH = 1000.0


class Wall:
    def __init__(self) -> None:
        self.t = EPOCH

    def __call__(self) -> float:
        return self.t


class Machine:
    """Records what it handles; ``busy`` is its deliberation; scripted replies by event name."""

    def __init__(self) -> None:
        self.seen: list[tuple[str, float]] = []
        self.busy: str | None = None
        self.replies: dict[str, list[Action]] = {}
        self.busy_after: dict[str, str | None] = {}

    def start(self, now: float) -> list[Action]:
        return []

    def handle(self, event: Event, now: float) -> list[Action]:
        name = event.name if isinstance(event, TimerFired) else getattr(event, "task_id", event.kind)
        self.seen.append((name, now))
        if name in self.busy_after:
            self.busy = self.busy_after[name]
        return list(self.replies.get(name, []))


def cancel(task: str, sender: str = AUCTIONEER_ID, msg_id: str = "m1") -> CancelTask:
    return CancelTask(swarm=SWARM, sender=sender, msg_id=msg_id, task_id=task)


def call(deadline: float, msg_id: str = "m9") -> CallForBids:
    task = VisitTask(id="v1", location=(1.0, 1.0))
    return CallForBids(
        swarm=SWARM,
        sender=AUCTIONEER_ID,
        msg_id=msg_id,
        auction_id="a1",
        round=1,
        tasks=(task,),
        deadline=deadline,
    )


class Rig:
    """One driver on a fake wall clock; ``out`` lists publishes and clock announcements in order."""

    def __init__(self, node: str = "r1", hold_limit: float | None = None, time_scale: float = 10.0) -> None:
        self.machine = Machine()
        self.wall = Wall()
        self.out: list[tuple[str, Any]] = []
        self.hold = None
        if hold_limit is not None:
            self.hold = ClockHold(lambda: self.machine.busy, self._announce, hold_limit, wall=self.wall)
        self.driver = LiveDriver(
            machine=self.machine,
            node_id=node,
            swarm=SWARM,
            publish=lambda key, data: self.out.append(("send", decode(data).kind)),
            key_for_send=lambda swarm, send: f"test/{send.to}",
            logger=configure_logging(node, "debug", io.StringIO()),
            wall=self.wall,
            after_step=self.hold,
        )
        self.clock = MarketClock(epoch=EPOCH, time_scale=time_scale, holds=True)

    def _announce(self, clock: MarketClock) -> None:
        self.out.append(("clock", clock.held_at))

    def at(self, wall: float) -> None:
        self.wall.t = wall
        self.driver.handle_due()

    def message(self, message: Any) -> None:
        self.driver.on_bytes(f"test/{SWARM}", encode(message))


def test_a_running_clock_without_holds_is_the_original_frame_and_a_held_one_round_trips() -> None:
    assert encode_clock(SWARM, 5.0, 2.0) == b'{"swarm": "s1", "epoch": 5.0, "time_scale": 2.0}'
    held = MarketClock(epoch=5.0, time_scale=2.0, holds=True, held_at=3.5)
    assert json.loads(held.to_bytes(SWARM)) == {
        "swarm": SWARM,
        "epoch": 5.0,
        "time_scale": 2.0,
        "holds": True,
        "held_at": 3.5,
    }
    assert MarketClock.from_bytes(held.to_bytes(SWARM), SWARM) == held


@pytest.mark.parametrize(
    "extra",
    [b'"held_at": -1', b'"held_at": "3"', b'"held_at": NaN', b'"holds": 1', b'"holds": "yes"'],
)
def test_a_hostile_hold_in_a_clock_frame_is_refused(extra: bytes) -> None:
    frame = b'{"swarm": "s1", "epoch": 5.0, "time_scale": 2.0, ' + extra + b"}"
    with pytest.raises(RemoteProtocolError):
        MarketClock.from_bytes(frame, SWARM)


def test_a_held_clock_stands_still_and_runs_on_from_where_it_stood() -> None:
    clock = MarketClock(epoch=EPOCH, time_scale=10.0, holds=True)
    held = clock.held(20.0)  # at wall 1002
    assert held.market_time(1002.0) == held.market_time(1050.0) == 20.0
    assert held.wall_time(19.0) == 1001.9  # what was due before the hold still is
    assert held.wall_time(20.0) == held.wall_time(25.0) == float("inf")  # nothing later is due
    running = held.resumed(1010.0)  # eight wall seconds later
    assert running.market_time(1010.0) == pytest.approx(20.0)
    assert running.market_time(1011.0) == pytest.approx(30.0)
    assert running.held_at is None and running.holds
    assert clock.resumed(1010.0) is clock  # a running clock runs on as it was


def test_while_the_clock_is_held_timers_wait_and_messages_come_at_the_held_instant() -> None:
    rig = Rig()
    rig.machine.replies["t"] = [StartTimer(name="later", at=25.0)]
    rig.driver.begin(rig.clock)
    rig.message(cancel("t"))
    rig.at(EPOCH + 1.0)  # market 10
    rig.driver.on_clock(rig.clock.held(20.0))
    rig.at(EPOCH + 2.0)  # market 20: the clock stops
    rig.at(EPOCH + 9.0)  # the wall clock went on, the market's did not
    rig.message(cancel("u", msg_id="m2"))
    rig.at(EPOCH + 9.5)
    assert rig.machine.seen[-1] == ("u", 20.0)
    assert ("later", 25.0) not in rig.machine.seen
    rig.driver.on_clock(rig.clock.held(20.0).resumed(EPOCH + 10.0))
    rig.at(EPOCH + 10.0)
    rig.at(EPOCH + 10.4)
    assert ("later", 25.0) not in rig.machine.seen  # market 24 only
    rig.at(EPOCH + 10.6)
    assert rig.machine.seen[-1] == ("later", 25.0)


def test_a_hold_that_arrives_late_sets_a_robot_back_to_the_held_instant() -> None:
    rig = Rig()
    rig.driver.begin(rig.clock)
    rig.message(cancel("t"))
    rig.at(EPOCH + 2.05)  # market 20.5
    rig.driver.on_clock(rig.clock.held(20.0))
    rig.message(cancel("u", msg_id="m2"))
    rig.at(EPOCH + 2.1)
    assert rig.machine.seen == [("t", pytest.approx(20.5)), ("u", 20.0)]


def test_a_call_stops_a_holding_clock_at_its_deadline_before_the_clock_frame_arrives() -> None:
    rig = Rig()
    rig.driver.begin(rig.clock)
    rig.at(EPOCH + 2.05)  # market 20.5: the call left at 20.0, its clock frame is still on its way
    rig.message(call(deadline=20.0))
    rig.at(EPOCH + 2.06)
    assert rig.machine.seen == [("call_for_bids", 20.0)]
    assert rig.driver.clock is not None and rig.driver.clock.held_at == 20.0
    rig.driver.on_clock(rig.clock.held(20.0))  # the frame, late: nothing changes
    rig.driver.on_clock(rig.clock.held(20.0).resumed(EPOCH + 3.0))
    rig.at(EPOCH + 3.5)  # market 25
    rig.message(call(deadline=20.0, msg_id="m10"))  # that call again, after the round: it holds nothing
    rig.at(EPOCH + 3.6)
    assert rig.driver.clock.held_at is None
    assert rig.machine.seen[-1] == ("call_for_bids", pytest.approx(26.0))


def test_the_clock_stops_before_the_sends_of_the_event_that_opens_a_round_and_runs_when_settled() -> None:
    rig = Rig(node=AUCTIONEER_ID, hold_limit=5.0)
    rig.machine.busy_after = {"open": "a1", "settled": None}
    rig.machine.replies["open"] = [Send(to="r1", message=cancel("x", msg_id="m5"))]
    rig.driver.begin(rig.clock)
    rig.message(cancel("open", sender="r1"))
    rig.at(EPOCH + 0.5)  # market 5
    assert rig.out == [("clock", 5.0), ("send", "cancel")]
    rig.at(EPOCH + 3.0)
    rig.message(cancel("settled", sender="r1", msg_id="m2"))
    rig.at(EPOCH + 3.5)
    assert rig.machine.seen == [("open", 5.0), ("settled", 5.0)]
    assert rig.out[-1] == ("clock", None)  # running again, from 5 s
    assert rig.driver.clock is not None and rig.driver.clock.market_time(EPOCH + 4.5) == pytest.approx(15.0)
    assert rig.hold is not None and rig.hold.summary() == {"holds": 1, "held_wall_s": 3.0, "overruns": 0}


def test_an_unchanged_clock_is_announced_again_every_second() -> None:
    """A frame lost in a hub outage must not leave a robot standing still (or running)."""
    rig = Rig(node=AUCTIONEER_ID, hold_limit=5.0)
    rig.machine.busy_after = {"open": "a1"}
    rig.driver.begin(rig.clock)
    for tenth in range(1, 26):
        rig.at(EPOCH + tenth / 10)
    assert rig.out == [("clock", None), ("clock", None)]  # at 1.0 and 2.0 s
    rig.message(cancel("open", sender="r1"))
    rig.at(EPOCH + 2.6)
    rig.at(EPOCH + 3.7)
    assert rig.out[2:] == [("clock", pytest.approx(26.0))] * 2


def test_a_round_that_holds_the_clock_past_the_limit_lets_it_run() -> None:
    rig = Rig(node=AUCTIONEER_ID, hold_limit=2.0)
    rig.machine.busy_after = {"open": "a1", "next": "a2"}
    rig.driver.begin(rig.clock)
    rig.message(cancel("open", sender="r1"))
    rig.at(EPOCH + 1.0)
    rig.at(EPOCH + 2.9)
    assert rig.driver.clock is not None and rig.driver.clock.held_at == 10.0
    rig.at(EPOCH + 3.1)  # 2.1 wall s into round a1
    assert rig.driver.clock.held_at is None and rig.out[-1] == ("clock", None)
    rig.message(cancel("next", sender="r1", msg_id="m2"))  # a new round holds again
    rig.at(EPOCH + 3.2)
    assert rig.driver.clock.held_at == pytest.approx(11.0)
    assert rig.hold is not None and rig.hold.overruns == 1


def test_a_clock_that_starts_while_the_market_is_busy_starts_held_at_zero() -> None:
    busy: list[str | None] = ["joining"]
    hold = ClockHold(lambda: busy[0], lambda clock: None, 1.0)
    clock = hold.start(MarketClock(epoch=EPOCH, time_scale=10.0, holds=True))
    assert clock.held_at == 0.0
    busy[0] = None
    assert ClockHold(lambda: None, lambda c: None, 1.0).start(clock.resumed(EPOCH)).held_at is None
    with pytest.raises(ValueError, match="limit"):
        ClockHold(lambda: None, lambda c: None, 0.0)


@pytest.mark.parametrize("name", ["warehouse", "small"])
def test_in_the_simulator_market_time_passes_only_while_the_market_deliberates_nothing(name: str) -> None:
    """What a held clock reproduces live: the simulator's bidding takes no market time, so its
    clock moves on only when ``Auctioneer.deliberation`` is ``None``."""
    from launch_scripts.drive.build import build_machines
    from launch_scripts.drive.sim import EventLoop
    from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path

    scenario = load_scenario(resolve_scenario_path(name))
    built = build_machines(scenario)
    auctioneer = built.auctioneer
    assert auctioneer.deliberation == "joining"
    loop = EventLoop({AUCTIONEER_ID: auctioneer, **built.robots}, swarm=scenario.name)
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    seen: set[str] = set()
    while not auctioneer.finished:
        before, busy = loop.now, auctioneer.deliberation
        assert loop.step()
        if busy is not None:
            seen.add(busy)
            assert loop.now == before, (busy, before, loop.now)
    assert {"joining", "a1", "t1"} <= seen


def test_a_round_that_keeps_hearing_from_robots_holds_the_clock_past_the_limit() -> None:
    rig = Rig(node=AUCTIONEER_ID, hold_limit=2.0)
    rig.machine.busy_after = {"open": "a1"}
    rig.driver.begin(rig.clock)
    rig.message(cancel("open", sender="r1"))
    rig.at(EPOCH + 1.0)
    for i in range(8):  # a message every 1.5 wall s: slow robots, still pricing
        rig.message(cancel("bid", sender="r1", msg_id=f"m{i + 2}"))
        rig.at(EPOCH + 2.5 + 1.5 * i)
    assert rig.driver.clock is not None and rig.driver.clock.held_at == 10.0
    rig.at(EPOCH + 15.0 + 2.1)  # then silence
    assert rig.driver.clock.held_at is None
