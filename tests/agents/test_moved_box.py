"""A push offered again with its box moved (same id, another ``box``) is priced as a new site:
no robot's cache keyed by task id serves the prices of the box where it was
(auctioneer/box_moves.py offers a withdrawn push from where its box was left)."""

from __future__ import annotations

from agents.robot import RobotAgent
from protocol.actions import BROADCAST
from protocol.messages import PushTask, VisitTask
from tests.support.agents import SPEEDS, STARTS, WORLD, Bus, call_for_bids

PUSH = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.2, joint_speed=1.0)
MOVED = PUSH.model_copy(update={"box": (4.0, 9.0)})
NEAR = VisitTask(id="v", location=(3.0, 3.0))


def _bus() -> Bus:
    bus = Bus(robots={n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in ("r1", "r2")})
    bus.start()
    return bus


def _prices(bus: Bus, auction: str) -> list[tuple[str, tuple[str, ...], float, float]]:
    return sorted(
        (b.sender, b.plan.robots, round(b.price, 9), round(b.plan.finish_time - bus.now, 9))
        for b in bus.bids(auction_id=auction, task_id="b")
    )


def test_robots_that_priced_the_box_where_it_was_price_the_moved_box_as_a_robot_new_to_it() -> None:
    seasoned = _bus()
    first = seasoned.next_id()
    seasoned.send(BROADCAST, call_for_bids(seasoned, first, (PUSH, NEAR)))
    seasoned.run_until(0.5)
    again = seasoned.next_id()
    seasoned.send(BROADCAST, call_for_bids(seasoned, again, (MOVED, NEAR)))

    fresh = _bus()
    fresh.run_until(0.5)
    only = fresh.next_id()
    fresh.send(BROADCAST, call_for_bids(fresh, only, (MOVED, NEAR)))

    moved, new = _prices(seasoned, again), _prices(fresh, only)
    assert moved and moved == new
    assert [p[2] for p in moved] != [p[2] for p in _prices(seasoned, first)]
