"""Scripted fake robots speaking raw protocol bytes against a real auctioneer process.

The fakes (the plugin's ``robot_client``: separate processes with their own zenoh sessions) are
robots ``r1`` and ``r2`` of a two-visit market (single-robot bids, time scale 1) and misbehave in
every way they can — malformed bytes, bids for unknown tasks, a bid from a robot outside the
roster, duplicate bids, a bid put on another robot's key, a replayed frame, an award ack from the
wrong robot, a late bid — between the honest messages that let the auction complete.  The market
runs ``--insecure`` (the fakes have no credentials): only the application's own checks stand.
Each misdeed must be
refused with its reason (the auctioneer's ``refused`` log lines and ``results["refusals"]``), the
auctioneer must not crash, and both tasks must end ``done`` by the robot they were awarded to.
"""

from __future__ import annotations

import itertools
import json
import time
from typing import Any

import pytest

from launch_scripts.testing.handles import AuctioneerHandle
from launch_scripts.testing.raw_client import RobotClient
from protocol import keys
from protocol.authority import message_id
from protocol.codec import encode
from protocol.messages import (
    PROTOCOL_VERSION,
    Award,
    AwardAck,
    Bid,
    Bids,
    CallForBids,
    PlanSummary,
    RobotState,
    TaskProgress,
)
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

SWARM = "protocol-test"
SCENARIO = f"""
name = "protocol-test"
seed = 3
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0), ("r2", (9, 9), 1.0))}
{visits(("v1", (2, 1)), ("v2", (9, 8)))}
[market]
team_bids = false
bid_window = 1.0
ack_timeout = 3.0
# the scripted peer below plays one award per round and re-bids every round
standing_bids = false
multi_award = false
trading = false
"""
POSITIONS = {"r1": (1.0, 1.0), "r2": (9.0, 9.0)}

_ids = itertools.count(1)
INCARNATION = [0]
"""Set once the market clock is known: our frames must be of this run (the gate's freshness)."""


def envelope(sender: str) -> dict[str, Any]:
    return {"swarm": SWARM, "sender": sender, "msg_id": message_id(INCARNATION[0], next(_ids))}


def bid(sender: str, auction: str, task: str, price: float, start: float) -> Bids:
    """A ``Bids`` frame of ``sender`` with one bid, more to come (so it ends nothing)."""
    plan = PlanSummary(robots=(sender,), start_time=start, finish_time=start + price)
    one = Bid(task_id=task, price=start + price, plan=plan)
    return Bids(**envelope(sender), auction_id=auction, bids=(one,), more=True)


@pytest.mark.timeout(120)
def test_every_misbehaviour_is_refused_with_a_reason_and_the_auction_completes(
    robot_client: Any, start_auctioneer: Any
) -> None:
    # r1's client sends every message (r2's too, and the strangers'), so they arrive in order.
    r1: RobotClient = robot_client("r1", SCENARIO)
    r2: RobotClient = robot_client("r2", SCENARIO)
    auctioneer: AuctioneerHandle = start_auctioneer(SCENARIO, time_scale=1, wait_robots=30)

    clock = r1.clock()
    INCARNATION[0] = int(time.time() * 1000)
    for robot, position in POSITIONS.items():
        r1.send(RobotState(**envelope(robot), robot=robot, position=position, speed=1.0, ready_at=0.0))

    # Round 1: both tasks on offer.
    call = r1.expect(CallForBids)
    assert {t.id for t in call.tasks} == {"v1", "v2"}
    a1, start = call.auction_id, call.deadline + 1.0
    r1.put(keys.auctioneer_inbox_key(SWARM, "r1"), b"\x00 this is not a frame")
    r1.put(keys.bid_key(SWARM, a1, "r1"), b'{"v": 2, "kind": "bid", "swarm": ')
    # a v4 robot's single bid: refused by its version, naming both
    v4 = dict(json.loads(encode(bid("r1", a1, "v1", 0.1, start))), v=4, kind="bid")
    v4.update(v4.pop("bids")[0])
    del v4["more"], v4["total"]
    r1.put(keys.bid_key(SWARM, a1, "r1"), json.dumps(v4).encode())
    r1.send(bid("r1", a1, "no-such-task", 3.0, start))
    r1.send(bid("ghost", a1, "v1", 0.5, start))  # not in the roster
    # A robot outside the roster that announces itself is refused all the same.
    r1.send(
        RobotState(**envelope("phantom"), robot="phantom", position=(5.0, 5.0), speed=1.0, ready_at=0.0),
    )
    r1.send(bid("phantom", a1, "v1", 0.4, start))
    honest = bid("r1", a1, "v1", 1.0, start)
    r1.send(honest)  # the honest, winning bid
    r1.send(honest)  # the same frame again: a duplicate, not an attack
    r1.send(bid("r1", a1, "v1", 0.9, start))  # duplicate
    r1.send(bid("r2", a1, "v2", 1.0, start + 5), key=keys.bid_key(SWARM, a1, "r1"))  # on r1's key
    r1.send(bid("r2", a1, "v2", 1.0, start + 5))

    award = r1.expect(Award, task_id="v1")
    assert award.plan.robots == ("r1",)
    r1.send(AwardAck(**envelope("r2"), auction_id=a1, task_id="v1", accepted=True))
    r1.send(AwardAck(**envelope("r1"), auction_id=a1, task_id="v1", accepted=True))
    r1.send(bid("r2", a1, "v2", 0.5, start))  # round 1 is closed: late

    # Round 2: only v2 is left.
    call2 = r1.expect(CallForBids, tasks=(call.tasks[1],))
    a2, start2 = call2.auction_id, call2.deadline + 1.0
    r1.send(bid("r2", a2, "v2", 1.0, start2))
    award2 = r2.expect(Award, task_id="v2")
    assert award2.plan.robots == ("r2",)
    r1.send(AwardAck(**envelope("r2"), auction_id=a2, task_id="v2", accepted=True))

    now = clock.now()
    for robot, auction, task, (x, y), goal in (
        ("r1", a1, "v1", POSITIONS["r1"], (2.0, 1.0)),
        ("r2", a2, "v2", POSITIONS["r2"], (9.0, 8.0)),
    ):
        route = ((now, x, y), (now + 1.0, goal[0], goal[1]))
        progress = {"auction_id": auction, "task_id": task}
        r1.send(TaskProgress(**envelope(robot), **progress, status="started", time=now, route=()))
        r1.send(
            TaskProgress(**envelope(robot), **progress, status="done", time=now + 1.0, route=route),
        )

    assert auctioneer.wait(timeout=30) == 0, auctioneer.log()
    results = auctioneer.results()
    status = {t["id"]: (t["status"], t["team"]) for t in results["tasks"]}
    assert status == {"v1": ("done", ["r1"]), "v2": ("done", ["r2"])}

    logged = auctioneer.refusals()
    reasons = [line["reason"] for line in logged]
    assert all(line["detail"] for line in logged), "every refusal explains itself"
    assert reasons.count("bad_json") == 2  # the two bad frames
    assert "unknown_task" in reasons or "task_not_in_auction" in reasons
    assert "duplicate_bid" in reasons
    assert reasons.count("duplicate") == 1
    (old,) = [line for line in logged if line["reason"] == "unsupported_version"]
    assert "v=4" in old["detail"] and f"v={PROTOCOL_VERSION}" in old["detail"]
    assert "ack_not_awarded" in reasons
    assert "late_bid" in reasons or "closed_auction" in reasons
    assert results["refusals"] == _count(reasons)  # counted as logged
    # The driver's gate refuses on arrival what comes from outside the roster (the ghost's
    # bid, the phantom's state and bid) or disagrees with its key, and hands the state machine
    # a Rejected event with the reason, which it logs and counts.
    on_arrival = [line for line in auctioneer.log_lines() if line.get("event") == "refused_on_arrival"]
    outsiders = [line for line in on_arrival if line["reason"] == "not_in_roster"]
    assert sorted(line["sender"] for line in outsiders) == ["ghost", "phantom", "phantom"]
    wrong_key = [line for line in on_arrival if line["reason"] == "sender_mismatch"]
    assert len(wrong_key) == 1 and wrong_key[0]["sender"] == "r1"  # the key's sender
    assert wrong_key[0]["key"] == keys.bid_key(SWARM, a1, "r1")
    assert len(on_arrival) == 2 + 1 + 3 + 1 + 1  # bad bytes, the v4 bid, outsiders, mismatch, replay
    print("refusals:", json.dumps([(r["reason"], r["detail"]) for r in logged], indent=1))
    assert not [
        line for line in auctioneer.log_lines() if line.get("event") in ("handler_error", "worker_crashed")
    ]


def _count(items: list[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for item in items:
        counts[item] = counts.get(item, 0) + 1
    return counts
