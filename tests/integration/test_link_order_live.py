"""One sender's frames on two keys reach a subscriber of both in the order they were put, as
the market's processes subscribe (a robot must handle a cancel on its inbox before the call for
bids the auctioneer broadcast after it, as in the simulator)."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable

import pytest

from launch_scripts.testing.processes import Proc
from launch_scripts.testing.raw_client import RawPeer

pytestmark = pytest.mark.integration

FRAMES = 300


def raw_peer(procs: Callable[..., Proc], name: str, hub: str) -> RawPeer:
    argv = [sys.executable, "-m", "launch_scripts.runtime.raw_peer", hub]
    return RawPeer(procs(name, argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE))


@pytest.mark.timeout(120)
def test_frames_on_two_keys_arrive_in_the_order_they_were_put(
    hub: str, meetmarket_procs: Callable[..., Proc]
) -> None:
    receiver = raw_peer(meetmarket_procs, "receiver", hub)
    sender = raw_peer(meetmarket_procs, "sender", hub)
    inbox, broadcast = "order/robot/r1/inbox/auctioneer", "order/broadcast"
    receiver.subscribe(inbox, in_link_order=True)
    receiver.subscribe(broadcast, in_link_order=True)
    time.sleep(0.5)  # the hub learns of the subscriptions
    frames = [(inbox if n % 3 else broadcast, str(n).encode()) for n in range(FRAMES)]
    sender.put_all(frames)
    deadline = time.monotonic() + 60
    while len(receiver.drain()) < FRAMES and time.monotonic() < deadline:
        time.sleep(0.05)
    assert receiver.drain() == frames
