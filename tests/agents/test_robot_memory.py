"""A robot's memory does not grow with every round that repeats the same open tasks.

Each call for bids repeats every open task and the swarm's robot ids; a robot remembers the last
few hundred auctions (to answer late invitations and awards).  It keeps one copy of each task,
so 100 rounds of 50 open tasks cost it about a MB, not one copy per round (6 MB before).
"""

from __future__ import annotations

import tracemalloc

from agents.robot import RobotAgent
from meetpoint import World
from protocol import codec
from protocol.messages import CallForBids, VisitTask


def test_a_hundred_rounds_of_fifty_open_tasks_keep_one_copy_of_each_task() -> None:
    tasks = tuple(VisitTask(id=f"v{i}", location=(1 + (0.7 * i) % 38, 1 + (1.3 * i) % 28)) for i in range(50))
    robots = tuple(f"r{j}" for j in range(50))
    frames = [
        codec.encode(
            CallForBids(
                swarm="s",
                sender="auctioneer",
                msg_id=f"c{k}",
                auction_id=f"a{k}",
                round=k,
                tasks=tasks,
                deadline=k + 0.5,
                team_bids=False,
                robots=robots,
            )
        )
        for k in range(100)
    ]
    robot = RobotAgent("r1", "s", World(bounds=(0, 0, 40, 30)), (1, 1), 1.0, share_state=False)
    robot.start(0.0)
    robot.handle(codec.decode(frames[0]), 0.0)  # first-use caches (paths) before measuring
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for k, frame in enumerate(frames[1:], 1):
            robot.handle(codec.decode(frame), float(k))
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert grown < 2.5e6, f"{grown / 1e6:.1f} MB retained"
