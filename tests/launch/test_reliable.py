"""Receipted delivery (launch_scripts/drive/reliable.py) between two toy machines on the
simulator's bus, with real gates and injected faults: every frame once, the ordered ones in order."""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from launch_scripts.drive.faults import FaultInjector, FaultPlan
from launch_scripts.drive.reliable import DELIVERY, Delivery, ReceiptedDelivery
from launch_scripts.drive.sim import SIM_MAX_ATTEMPTS, EventLoop
from protocol.actions import Action, Event, Log, Rejected, Send
from protocol.authority import Gate
from protocol.codec import MESSAGE_KINDS
from protocol.messages import AUCTIONEER_ID, Bids, Receipt, TaskProgress

SWARM = "s1"


class Sender:
    """Robot r1: at start, ``count`` progress reports (ordered) and empty last ``bids`` frames
    (unordered)."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.msg_prefix = "m"
        self._seq = 0

    def _env(self) -> dict[str, Any]:
        self._seq += 1
        return {"swarm": SWARM, "sender": "r1", "msg_id": f"{self.msg_prefix}{self._seq}"}

    def start(self, now: float) -> list[Action]:
        out: list[Action] = []
        for i in range(self.count):
            report = TaskProgress(**self._env(), task_id=f"t{i}", status="started", time=0.0, auction_id="a1")
            out.append(Send(to=AUCTIONEER_ID, message=report))
            out.append(Send(to=AUCTIONEER_ID, message=Bids(**self._env(), auction_id=f"a{i}")))
        return out

    def handle(self, event: Event, now: float) -> list[Action]:
        return []


class Recorder:
    """The auctioneer's seat: records what its machine is handed."""

    def __init__(self) -> None:
        self.seen: list[Event] = []

    def start(self, now: float) -> list[Action]:
        return []

    def handle(self, event: Event, now: float) -> list[Action]:
        self.seen.append(event)
        return []


def run(plan: FaultPlan | None, count: int = 20) -> tuple[Recorder, ReceiptedDelivery, EventLoop]:
    recorder = Recorder()
    # As the simulator wraps its machines: re-sends within the instant of a loss, so a frame
    # whose copies are all delayed is sent many times at once (30, the live default, gives up
    # about once in a hundred frames at 40 % loss plus 25 % delay).
    sender = ReceiptedDelivery(Sender(count), "r1", SWARM, resend_after=0.0, max_attempts=SIM_MAX_ATTEMPTS)
    receiver = ReceiptedDelivery(
        recorder, AUCTIONEER_ID, SWARM, resend_after=0.0, max_attempts=SIM_MAX_ATTEMPTS
    )
    gates = {name: Gate(SWARM, name, roster=["r1"]) for name in ("r1", AUCTIONEER_ID)}
    faults = None if plan is None else FaultInjector(plan, "test")
    loop = EventLoop({AUCTIONEER_ID: receiver, "r1": sender}, gates=gates, swarm=SWARM, faults=faults)
    loop.start()
    loop.run(until=lambda: False)
    return recorder, sender, loop


def test_every_kind_is_classified() -> None:
    assert set(DELIVERY) == set(MESSAGE_KINDS)
    assert DELIVERY["receipt"] is Delivery.RECEIPT
    for kind in ("award", "award_ack", "task_progress", "cancel", "release", "release_ack"):
        assert DELIVERY[kind] is Delivery.ORDERED, kind


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10**6),
    drop=st.floats(0.0, 0.4),
    duplicate=st.floats(0.0, 0.3),
    delay=st.floats(0.0, 0.3),
)
def test_every_frame_arrives_once_and_the_ordered_ones_in_order(
    seed: int, drop: float, duplicate: float, delay: float
) -> None:
    plan = FaultPlan(drop=drop, duplicate=duplicate, delay=delay, delay_bound=0.5, seed=seed)
    recorder, sender, _ = run(plan)
    reports = [e.task_id for e in recorder.seen if isinstance(e, TaskProgress)]
    assert reports == [f"t{i}" for i in range(20)]  # every one, once, in the order sent
    dones = sorted(e.auction_id for e in recorder.seen if isinstance(e, Bids))
    assert dones == sorted(f"a{i}" for i in range(20))  # every one, once, in any order
    assert not [e for e in recorder.seen if isinstance(e, Rejected | Receipt)]  # copies stay below
    assert sender.stats.abandoned == 0


def test_without_faults_nothing_is_sent_twice() -> None:
    recorder, sender, loop = run(None)
    assert len([e for e in recorder.seen if isinstance(e, TaskProgress | Bids)]) == 40
    assert sender.stats.resent == 0
    assert loop.stats.by_kind["receipt"] == 40 and loop.stats.rejected == 0


def test_a_copy_is_confirmed_again_and_never_handed_over() -> None:
    recorder = Recorder()
    receiver = ReceiptedDelivery(recorder, AUCTIONEER_ID, SWARM, resend_after=0.0)
    copy = Rejected(sender_hint="r1", reason="a second copy", code="duplicate", msg_id="m7", kind="award_ack")
    (receipt,) = receiver.handle(copy, 1.0)
    assert isinstance(receipt, Send) and receipt.to == "r1"
    assert isinstance(receipt.message, Receipt) and receipt.message.msg_ids == ("m7",)
    assert recorder.seen == [] and receiver.stats.duplicates == 1
    # a copy of a best-effort kind is dropped quietly
    assert (
        receiver.handle(
            Rejected(sender_hint="r1", reason="", code="duplicate", msg_id="r3", kind="receipt"), 1.0
        )
        == []
    )


def test_a_frame_nobody_confirms_is_given_up_with_a_log_line() -> None:
    sender = ReceiptedDelivery(Sender(1), "r1", SWARM, resend_after=1.0, max_attempts=3)
    actions = sender.start(0.0)
    sends = [a for a in actions if isinstance(a, Send)]
    assert [s.message.kind for s in sends] == ["task_progress"]  # the bids frame waits behind it
    logs: list[Log] = []
    for t in range(1, 10):
        out = sender.handle(next_timer(actions), float(t))
        actions = out
        logs += [a for a in out if isinstance(a, Log)]
        if logs:
            break
    assert logs and logs[0].event == "delivery_abandoned" and logs[0].detail["attempts"] == 3
    # the frame behind it goes out once the stuck one is given up
    assert any(isinstance(a, Send) and a.message.kind == "bids" for a in actions)


def next_timer(actions: list[Action]) -> Any:
    from protocol.actions import StartTimer, TimerFired

    (timer,) = [a for a in actions if isinstance(a, StartTimer)]
    return TimerFired(name=timer.name)
