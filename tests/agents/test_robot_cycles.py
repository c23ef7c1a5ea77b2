"""A robot holds no reference cycle: dropping it frees all its state at once.

Its parts that send messages hold the robot's message envelope, not a bound method of the robot
(:mod:`agents.envelope`).  With a cycle, everything a robot remembers (schedule memos, price
books, auctions) waits for the cyclic garbage collector, whose pass after a large simulation
took most of a second.
"""

from __future__ import annotations

import gc
import weakref

from agents.robot import RobotAgent
from meetpoint import World
from protocol.messages import CallForBids, VisitTask


def test_a_robot_that_priced_a_call_is_freed_without_the_cyclic_collector() -> None:
    tasks = tuple(VisitTask(id=f"v{i}", location=(2.0 + 3.0 * i, 5.0)) for i in range(4))
    robot = RobotAgent("r1", "s", World(bounds=(0, 0, 20, 10)), (1, 1), 1.0, share_state=False)
    robot.start(0.0)
    call = CallForBids(
        swarm="s",
        sender="auctioneer",
        msg_id="c1",
        auction_id="a1",
        round=1,
        tasks=tasks,
        deadline=0.5,
        team_bids=False,
        robots=("r1", "r2"),
    )
    sent = robot.handle(call, 0.0)
    assert sent, "the robot answered the call"
    gone = weakref.ref(robot)
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        del robot
        assert gone() is None, "the robot is still referenced after its last name went: a cycle"
    finally:
        if was_enabled:
            gc.enable()
