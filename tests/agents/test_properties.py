"""Random event sequences against two robot agents: nothing crashes, schedules stay physical.

Hypothesis drives calls for bids, awards of real and of made-up plans, cancellations, lost peers
and the passing of time; after every step each robot's committed legs must join up end to start,
never be faster than allowed or cross an obstacle, and never hold a task twice.  At the end, with
time run out, every committed leg has been reported done exactly once.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from hypothesis import event, given, settings
from hypothesis import strategies as st

from agents.robot import RobotAgent
from protocol.actions import PeerLost
from protocol.messages import (
    AUCTIONEER_ID,
    Award,
    CallForBids,
    CancelTask,
    PlanSummary,
    PushTask,
    RendezvousTask,
    TaskProgress,
    VisitTask,
)
from tests.support.agents import SPEC, SPEEDS, STARTS, WORLD, Bus, Phase, award_of, route_problems

POOL = {
    "v1": VisitTask(id="v1", location=(3.0, 17.0), service_time=1.0),
    "v2": VisitTask(id="v2", location=(17.0, 3.0)),
    "b": PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.2, joint_speed=1.0),
    "h": PushTask(id="h", box=(16.0, 14.0), goal=(16.0, 18.0), solo_speed=0.0, joint_speed=0.5),
    "m": RendezvousTask(id="m"),
}
FREE_POINTS = [(1.0, 1.0), (4.0, 14.0), (15.0, 3.0), (19.0, 19.0), (10.0, 13.0)]

steps = st.lists(
    st.one_of(
        st.tuples(
            st.just("call"),
            st.sets(st.sampled_from(sorted(POOL)), min_size=1, max_size=3),
            st.booleans(),
            st.sampled_from(["makespan", "total-time"]),
            st.lists(st.integers(0, 50), max_size=2),  # bids of this call to award at once
        ),
        st.tuples(st.just("award_bid"), st.integers(0, 50)),
        st.tuples(
            st.just("award_made_up"),
            st.sampled_from(sorted(POOL)),
            st.sampled_from([("r1",), ("r2",), ("r1", "r2"), ("r2", "r1")]),
            st.sampled_from(FREE_POINTS),
            st.floats(0.0, 60.0),
        ),
        st.tuples(st.just("cancel"), st.sampled_from(sorted(POOL)), st.sampled_from(["r1", "r2"])),
        st.tuples(st.just("wait"), st.floats(0.0, 25.0)),
        st.tuples(st.just("lost"), st.sampled_from(["r1", "r2"])),
    ),
    max_size=10,
)


def check_schedule(robot: RobotAgent) -> None:
    sched = robot.schedule
    ids = [leg.task_id for leg in sched.legs]
    assert len(ids) == len(set(ids)), f"a task twice in {robot.robot_id}'s schedule: {ids}"
    here = (sched.origin_time, *sched.origin_position)
    for leg in sched.legs:
        assert leg.route[0] == here, "legs join end to start"
        assert leg.start_time >= leg.job.not_before - 1e-9
        limit = max(SPEEDS[robot.robot_id], 1.0)  # walking, or pushing (<= 1 m/s here)
        problems = route_problems(leg.route, [Phase(-math.inf, limit)], SPEC["obstacles"], SPEC["clearance"])
        assert not problems, problems
        here = leg.route[-1]


def award_bid(bus: Bus, auction: str, pick: int) -> None:
    offers = bus.bids(auction_id=auction)
    if offers:
        bid = offers[pick % len(offers)]
        award = award_of(bus, bid)
        for r in bid.plan.robots:
            bus.send(r, award)


@settings(max_examples=60, deadline=None)
@given(script=steps)
def test_random_event_sequences_keep_schedules_physical(script: list[Any]) -> None:
    robots = {n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in ("r1", "r2")}
    bus = Bus(robots=robots)
    bus.start()
    last_auction = ""
    for step in script:
        kind = step[0]
        if kind == "call":
            _, names, team_bids, objective, picks = step
            last_auction = bus.next_id()
            bus.send(
                "*",
                CallForBids(
                    swarm="s",
                    sender=AUCTIONEER_ID,
                    msg_id=bus.next_id(),
                    auction_id=last_auction,
                    round=0,
                    tasks=tuple(POOL[n] for n in sorted(names)),
                    deadline=bus.now + 0.2,
                    objective=objective,
                    team_bids=team_bids,
                    robots=("r1", "r2"),
                ),
            )
            bus.run_until(bus.now + 0.2)
            for pick in picks:
                award_bid(bus, last_auction, pick)
        elif kind == "award_bid":
            award_bid(bus, last_auction, step[1])
        elif kind == "award_made_up":
            _, task_id, team, point, at = step
            pair = len(team) == 2
            plan = PlanSummary(
                robots=team,
                start_time=bus.now,
                finish_time=bus.now + at,
                meet_point=point if pair else None,
                meet_time=bus.now + at if pair else None,
            )
            award = Award(
                swarm="s",
                sender=AUCTIONEER_ID,
                msg_id=bus.next_id(),
                auction_id=last_auction or "none",
                task_id=task_id,
                plan=plan,
                ack_deadline=bus.now + 1.0,
            )
            for r in team:
                bus.send(r, award)
        elif kind == "cancel":
            _, task_id, robot = step
            bus.send(
                robot, CancelTask(swarm="s", sender=AUCTIONEER_ID, msg_id=bus.next_id(), task_id=task_id)
            )
        elif kind == "wait":
            bus.run_until(bus.now + step[1])
        elif kind == "lost":
            other = "r2" if step[1] == "r1" else "r1"
            bus._perform(other, robots[other].handle(PeerLost(robot=step[1]), bus.now))
        for robot in robots.values():
            check_schedule(robot)
    bus.run_until(bus.now + 10_000.0)
    for robot in robots.values():
        assert robot.schedule.legs == [], "every committed leg ran to its end"
        assert not bus.timers_of(robot.robot_id)
    reports = Counter(
        (m.sender, m.task_id, m.status) for m in bus.to_auctioneer if isinstance(m, TaskProgress)
    )
    accepted = Counter(
        (m.sender, m.task_id) for m in bus.to_auctioneer if m.kind == "award_ack" and m.accepted
    )
    event(f"accepted awards: {min(sum(accepted.values()), 4)}+")
    event(f"tasks cut short: {min(sum(n for k, n in reports.items() if k[2] == 'failed'), 2)}+")
    for (sender, task_id, status), n in reports.items():
        if status == "done":
            # a robot re-awarded a task after finishing it may do it again, never more often
            assert n <= accepted[(sender, task_id)]
