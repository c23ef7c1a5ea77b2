"""The launcher's view of the swarm: who counts as lost at the end of a market."""

from __future__ import annotations

from launch_scripts.swarm.launcher import SwarmWatch
from protocol import keys

SWARM = "watch"


def watch_with_robots(*robots: str) -> SwarmWatch:
    watch = SwarmWatch(swarm=SWARM, tasks=("v1",))
    watch.on_token(keys.auctioneer_alive_key(SWARM), True)
    for robot in robots:
        watch.on_token(keys.robot_alive_key(SWARM, robot), True)
    watch.drain()
    return watch


def test_robots_that_leave_on_the_market_closed_frame_are_not_lost() -> None:
    # Robots leave as soon as they hear the market is closed, so their tokens can go before the
    # auctioneer's own does.
    watch = watch_with_robots("r1", "r2")
    watch.on_message(keys.market_closed_key(SWARM), b"{}")
    watch.on_token(keys.robot_alive_key(SWARM, "r1"), False)
    watch.on_token(keys.robot_alive_key(SWARM, "r2"), False)
    watch.on_token(keys.auctioneer_alive_key(SWARM), False)
    watch.drain()
    assert watch.lost == {}
    assert watch.alive == set()


def test_a_robot_that_leaves_while_the_market_runs_is_lost() -> None:
    watch = watch_with_robots("r1", "r2")
    watch.on_token(keys.robot_alive_key(SWARM, "r1"), False)
    watch.drain()
    assert set(watch.lost) == {"r1"}
    # and a restarted auctioneer reopens the market: a robot leaving then is lost again
    watch.on_message(keys.market_closed_key(SWARM), b"{}")
    watch.on_token(keys.auctioneer_alive_key(SWARM), False)
    watch.on_token(keys.auctioneer_alive_key(SWARM), True)
    watch.on_token(keys.robot_alive_key(SWARM, "r2"), False)
    watch.drain()
    assert set(watch.lost) == {"r1", "r2"}
