"""Bids: single and pair prices, checked against hand-derived values and the geometry oracle."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import Polygon

from agents.pricing import (
    Availability,
    NoBid,
    Quote,
    quote_pair,
    quote_single,
    rank_partners,
)
from agents.routes import Geometry
from agents.schedule import Schedule, single_job
from agents.tasks.push import solo_push_finish
from meetpoint import World
from protocol.messages import PushTask, RendezvousTask, VisitTask
from tests.support.agents import Phase, position_on, route_problems
from tests.support.oracle import OMover, Oracle, brute_minimum, push_values, rect, rendezvous_values

FREE = {"obstacles": [], "bounds": (0.0, 0.0, 20.0, 20.0), "clearance": 0.0}
WALLED = {"obstacles": [rect(6.0, 6.0, 14.0, 12.0)], "bounds": (0.0, 0.0, 20.0, 20.0), "clearance": 0.25}


def robot(name: str, x: float, y: float, speed: float = 1.0, ready: float = 0.0) -> Availability:
    return Availability(robot=name, position=(x, y), speed=speed, ready_at=ready)


def check_push_quote(
    quote: Quote,
    task: PushTask,
    spec: dict,
    speeds: dict[str, float],
    solo: float | None = None,
    joint: float | None = None,
) -> None:
    """Both legs physically valid; they meet at the meet point at the meet time; the pusher moves
    with the box from the box's start; the box reaches the goal at the finish.  ``solo``/``joint``
    are the speed limits of the box alone and of the team (default: the task's)."""
    solo = task.solo_speed if solo is None else solo
    joint = task.joint_speed if joint is None else joint
    pusher, helper = quote.plan.robots
    meet, at = quote.plan.meet_point, quote.plan.meet_time
    assert meet is not None and at is not None
    a, b = quote.leg_of(pusher), quote.leg_of(helper)
    box = a.box_route
    assert box[0][1:] == task.box and box[-1][1:] == pytest.approx(task.goal)
    assert box[-1][0] == pytest.approx(quote.finish_time)
    assert not b.box_route
    phases_a = [
        Phase(-math.inf, speeds[pusher]),
        Phase(box[0][0], solo or 1e-12),
        Phase(at, joint),
    ]
    phases_b = [Phase(-math.inf, speeds[helper]), Phase(at, joint)]
    for route, phases in ((a.route, phases_a), (b.route, phases_b)):
        assert not route_problems(route, phases, spec["obstacles"], spec["clearance"])
        assert position_on(route, at) == pytest.approx(meet, abs=1e-9)
        assert route[-1][0] == pytest.approx(quote.finish_time)
    assert not route_problems(
        box,
        [Phase(-math.inf, solo or 1e-12), Phase(at, joint)],
        spec["obstacles"],
        spec["clearance"],
    )
    for t, x, y in box:  # the pusher is always with the box, the helper from the meeting on
        assert position_on(a.route, t) == pytest.approx((x, y), abs=1e-9)
        if t >= at:
            assert position_on(b.route, t) == pytest.approx((x, y), abs=1e-9)


@pytest.mark.parametrize("spec", [FREE, WALLED], ids=["free", "walled"])
def test_a_pair_push_beats_pushing_alone_and_matches_the_brute_force_optimum(spec: dict) -> None:
    geo = Geometry(World(**spec))
    task = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.2, joint_speed=1.0)
    a, b = robot("r1", 2.0, 7.0), robot("r2", 10.0, 2.0, speed=1.5, ready=1.0)
    quote = quote_pair(geo, task, a, b, "makespan")
    alone = min(solo_push_finish(geo, task, a), solo_push_finish(geo, task, b))
    assert quote.finish_time < 0.5 * alone, "the team is much faster than either alone"
    assert quote.plan.robots == ("r1", "r2"), "r1 reaches the box first and pushes first"
    assert quote.price == quote.finish_time  # makespan: both schedules end with this task
    check_push_quote(quote, task, spec, {"r1": 1.0, "r2": 1.5})
    # Independent optimum: min over m of max(T_box(m), T_helper(m)) + D(m, goal)/k_joint.
    oracle = Oracle(spec["obstacles"], spec["bounds"], spec["clearance"])
    at_box = a.ready_at + oracle.distance(a.position, task.box) / a.speed
    box_mover = OMover(task.box, task.solo_speed, at_box)
    helper = OMover(b.position, b.speed, b.ready_at)
    best = brute_minimum(oracle, lambda pts: push_values(oracle, box_mover, helper, task.goal, 1.0, pts), 41)
    assert quote.finish_time <= best.value + 1e-6
    assert quote.finish_time >= best.value - 1e-3


@pytest.mark.parametrize("spec", [FREE, WALLED], ids=["free", "walled"])
def test_a_team_pushes_no_faster_than_its_slower_member_and_alone_no_faster_than_itself(spec: dict) -> None:
    geo = Geometry(World(**spec))
    # joint 0.9 is faster than r1 (0.6 m/s): the team pushes at 0.6; a robot of 0.2 m/s pushes
    # alone at 0.2, not at the box's solo 0.3.
    task = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.3, joint_speed=0.9)
    a, b = robot("r1", 2.0, 7.0, speed=0.6), robot("r2", 10.0, 2.0, speed=1.5, ready=1.0)
    slow = robot("r3", 2.0, 7.0, speed=0.2)
    assert solo_push_finish(geo, task, slow) == pytest.approx(
        geo.distance(slow.position, task.box) / 0.2 + geo.distance(task.box, task.goal) / 0.2
    )
    quote = quote_pair(geo, task, a, b, "makespan")
    assert quote.plan.robots == ("r1", "r2")
    check_push_quote(quote, task, spec, {"r1": 0.6, "r2": 1.5}, joint=0.6)
    oracle = Oracle(spec["obstacles"], spec["bounds"], spec["clearance"])
    at_box = a.ready_at + oracle.distance(a.position, task.box) / a.speed
    box_mover = OMover(task.box, task.solo_speed, at_box)
    helper = OMover(b.position, b.speed, b.ready_at)
    best = brute_minimum(oracle, lambda pts: push_values(oracle, box_mover, helper, task.goal, 0.6, pts), 41)
    assert quote.finish_time <= best.value + 1e-6
    assert quote.finish_time >= best.value - 1e-3


def test_a_pair_push_tries_both_orders() -> None:
    geo = Geometry(World(**FREE))
    task = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.2, joint_speed=1.0)
    a, b = robot("r1", 2.0, 7.0), robot("r2", 10.0, 2.0)
    forward = quote_pair(geo, task, a, b, "makespan")
    backward = quote_pair(geo, task, b, a, "makespan")
    assert backward.plan.robots == forward.plan.robots == ("r1", "r2")
    assert backward.finish_time == pytest.approx(forward.finish_time)


def test_no_pair_bid_when_pushing_alone_is_as_fast() -> None:
    geo = Geometry(World(**FREE))
    task = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=1.0, joint_speed=1.0)
    with pytest.raises(NoBid, match="pushing alone"):
        quote_pair(geo, task, robot("r1", 2.0, 7.0), robot("r2", 10.0, 2.0), "makespan")


def test_a_box_that_needs_two_waits_for_the_helper_at_the_box() -> None:
    geo = Geometry(World(bounds=(-50, -50, 50, 50)))
    task = PushTask(id="b", box=(5.0, 0.0), goal=(15.0, 0.0), solo_speed=0.0, joint_speed=0.5)
    # r1 is at the box at t=5; r2 (speed 1) at t=10; together 10 m at 0.5 m/s.
    quote = quote_pair(geo, task, robot("r2", 5.0, 10.0), robot("r1", 0.0, 0.0), "total-time")
    assert quote.plan.robots == ("r1", "r2"), "the robot at the box first is listed first"
    assert quote.plan.meet_point == (5.0, 0.0) and quote.plan.meet_time == pytest.approx(10.0)
    assert quote.finish_time == pytest.approx(30.0) and quote.price == pytest.approx(30.0)
    pusher = quote.leg_of("r1")
    assert pusher.route[-3:-1] == ((5.0, 5.0, 0.0), (10.0, 5.0, 0.0)), "waits at the box"
    check_push_quote(quote, task, {"obstacles": [], "clearance": 0.0}, {"r1": 1.0, "r2": 1.0})


def test_a_rendezvous_is_priced_at_the_closed_form_meeting_time() -> None:
    geo = Geometry(World(bounds=(-50, -50, 50, 50)))
    a, b = robot("r1", 0.0, 0.0), robot("r2", 10.0, 0.0, speed=2.0, ready=1.0)
    quote = quote_pair(geo, RendezvousTask(id="m"), a, b, "total-time")
    # ERRATA: T* = max(s1, s2, (L + k1 s1 + k2 s2)/(k1 + k2)) = (10 + 0 + 2)/3 = 4, at 4 m from r1.
    assert quote.finish_time == pytest.approx(4.0) and quote.price == pytest.approx(4.0)
    assert quote.plan.meet_point == pytest.approx((4.0, 0.0))
    assert quote.plan.robots == ("r1", "r2")
    for who, speed in (("r1", 1.0), ("r2", 2.0)):
        leg = quote.leg_of(who)
        assert leg.route[-1] == pytest.approx((4.0, 4.0, 0.0))
        assert not route_problems(leg.route, [Phase(-math.inf, speed)])


def test_a_rendezvous_in_a_region_meets_inside_it_at_the_brute_force_time() -> None:
    geo = Geometry(World(**WALLED))
    region = ((15.0, 14.0), (19.0, 14.0), (19.0, 19.0), (15.0, 19.0))
    a, b = robot("r1", 1.0, 1.0), robot("r2", 18.0, 2.0, speed=0.5)
    quote = quote_pair(geo, RendezvousTask(id="m", region=region), a, b, "makespan")
    meet = quote.plan.meet_point
    assert meet is not None and 15 - 1e-9 <= meet[0] <= 19 + 1e-9 and 14 - 1e-9 <= meet[1] <= 19
    oracle = Oracle(WALLED["obstacles"], WALLED["bounds"], WALLED["clearance"])
    best = brute_minimum(
        oracle,
        lambda pts: rendezvous_values(oracle, OMover((1.0, 1.0), 1.0), OMover((18.0, 2.0), 0.5), pts),
        41,
        region=Polygon(region),
    )
    assert best.value - 1e-3 <= quote.finish_time <= best.value + 1e-6


def test_single_bids_price_the_best_insertion_under_the_objective() -> None:
    geo = Geometry(World(bounds=(-50, -50, 50, 50)))
    sched = Schedule(geometry=geo, speed=1.0, origin_position=(0.0, 0.0))
    for i in range(3):
        job = single_job(VisitTask(id=f"a{i}", location=(10.0, 0.0)), "r1", 1.0)
        assert job is not None
        sched.commit(sched.insertion_at(job, i, 0.0))
    task = VisitTask(id="b", location=(-5.0, 0.0))
    mm = quote_single(sched, task, "r1", "makespan", now=0.0, earliest_start=0.0)
    ts = quote_single(sched, task, "r1", "total-time", now=0.0, earliest_start=0.0)
    assert (mm.price, mm.finish_time) == (pytest.approx(20.0), pytest.approx(5.0))
    assert (ts.price, ts.finish_time) == (pytest.approx(26.0), pytest.approx(26.0))
    assert ts.plan.robots == ("r1",) and ts.plan.meet_point is None
    assert ts.insertion is not None and ts.insertion.index == 3


def test_a_single_bids_plan_and_finish_are_its_legs_to_the_bit() -> None:
    """A single quote's plan times come from its insertion, its leg built only when asked
    (:meth:`Quote.leg_of`): the leg has those times exactly, round obstacles and with waits."""
    geo = Geometry(World(**WALLED))
    sched = Schedule(geometry=geo, speed=0.7, origin_position=(1.0, 1.0))
    places = [(17.3, 15.1), (2.2, 18.4), (15.9, 2.6), (3.3, 9.1), (18.6, 8.8), (9.7, 16.2)]
    for i, place in enumerate(places):
        task = VisitTask(id=f"v{i}", location=place, service_time=0.3 * i, release_at=2.0 * i)
        for objective in ("makespan", "total-time"):
            quote = quote_single(sched, task, "r1", objective, now=0.5, earliest_start=0.5 + i)
            leg = quote.leg_of("r1")
            assert (quote.plan.start_time, quote.plan.finish_time) == (leg.start_time, leg.finish_time)
            assert quote.finish_time == leg.finish_time
            with pytest.raises(KeyError):
                quote.leg_of("r2")
        assert quote.insertion is not None
        sched.commit(quote.insertion)


def test_no_single_bid_for_work_one_robot_cannot_do() -> None:
    geo = Geometry(World(**WALLED))
    sched = Schedule(geometry=geo, speed=1.0, origin_position=(1.0, 1.0))
    cases = [
        (RendezvousTask(id="m"), "needs two robots"),
        (PushTask(id="b", box=(2, 2), goal=(3, 3), solo_speed=0.0, joint_speed=1.0), "two"),
        (VisitTask(id="v", location=(10.0, 9.0)), "unreachable"),  # inside the obstacle
    ]
    for task, why in cases:
        with pytest.raises(NoBid, match=why):
            quote_single(sched, task, "r1", "makespan", now=0.0, earliest_start=0.0)


def test_partners_are_ranked_by_a_cheap_estimate_unknown_ones_last() -> None:
    task = PushTask(id="b", box=(0.0, 0.0), goal=(5.0, 0.0), solo_speed=0.0, joint_speed=1.0)
    me = robot("r1", 1.0, 0.0)
    peers = {"r2": robot("r2", 9.0, 0.0), "r3": None, "r4": robot("r4", 2.0, 0.0), "r5": None}
    assert rank_partners(task, me, peers, 3) == ["r4", "r2", "r3"]
    assert rank_partners(task, me, peers, 0) == []
    assert rank_partners(RendezvousTask(id="m"), me, peers, 9) == ["r4", "r2", "r3", "r5"]
