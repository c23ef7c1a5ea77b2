"""The pricing caches change no price: each cached answer equals the one computed from scratch.

- an insertion only times its own leg and the legs after it (:func:`agents.schedule.leg_timing`);
  the legs :meth:`Schedule.commit` then builds (its own built on first use) end at exactly the
  times it priced; the cheap cost of every position is the plain re-timing of the legs after it;
- a schedule's memo of tail durations (:meth:`Schedule._follow`): after any sequence of
  commits, removals and completions, and after route improvement re-orders the legs (or a swap
  quote is priced on a trial copy), every insertion cost equals that of a schedule built fresh
  from the same legs (and the legs themselves are checked against the oracle in
  test_agents_schedule.py);
- the per-world path table of :class:`agents.routes.Geometry`: shared by every view of a world,
  never by two worlds, and equal to the world's own shortest path;
- :class:`agents.pair_quotes.PairQuotes`: the same quote (or the same refusal) as
  :func:`agents.pricing.quote_pair`, recomputed when an availability changes;
- a pair push solves only the order that can win (:func:`agents.tasks.push.best_push_order`):
  the same legs, or the same refusal, as solving both orders.
"""

from __future__ import annotations

import dataclasses
import itertools
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.kinds import KindPricing, pricing_for
from agents.pair_quotes import PairQuotes
from agents.pricing import Availability, NoBid, quote_pair
from agents.route_improvement import improve_route
from agents.routes import Geometry
from agents.schedule import Job, MissedMeeting, Schedule, build_leg, single_job
from agents.tasks.push import best_push_order, push_legs, solo_push_finish, solo_push_speed, team_push_speed
from agents.trading import value_with_swap
from meetpoint import GeometryError, World
from protocol.messages import PushTask, RendezvousTask, VisitTask
from tests.support.oracle import rect
from tests.support.plain_insertion import retimed

WALLED = {"obstacles": [rect(6.0, 6.0, 14.0, 12.0)], "bounds": (0.0, 0.0, 20.0, 20.0), "clearance": 0.25}


def _free_point(rng: random.Random, world: World) -> tuple[float, float]:
    while True:
        p = (round(rng.uniform(0.5, 19.5), 3), round(rng.uniform(0.5, 19.5), 3))
        if world.is_free(p):
            return p


def _task(rng: random.Random, world: World, task_id: str) -> VisitTask | PushTask:
    if rng.random() < 0.6:
        return VisitTask(id=task_id, location=_free_point(rng, world), service_time=rng.choice([0.0, 1.5]))
    return PushTask(
        id=task_id,
        box=_free_point(rng, world),
        goal=_free_point(rng, world),
        solo_speed=round(rng.uniform(0.2, 1.0), 3),
        joint_speed=1.0,
    )


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), steps=st.integers(4, 12))
def test_cached_insertion_costs_equal_a_fresh_schedules(seed: int, steps: int) -> None:
    rng = random.Random(seed)
    world = World(**WALLED)
    sched = Schedule(geometry=Geometry(world), speed=1.1, origin_position=_free_point(rng, world))
    now = 0.0
    for i in range(steps):
        probe = single_job(_task(rng, world, f"p{i}"), "r1", now)
        assert probe is not None
        fresh = dataclasses.replace(
            sched, legs=list(sched.legs), started=set(sched.started), _tail=[], _timed=None
        )
        for index in sched.insertion_positions(now):
            # Bit for bit: the memo must not change a price even in the last digit.
            assert sched._cheap_costs(probe, index) == fresh._cheap_costs(probe, index)
        for objective in ("makespan", "total-time"):
            a, b = sched.best_insertion(probe, objective, now), fresh.best_insertion(probe, objective, now)
            assert (a.index, a.makespan, a.added_finish_time) == (b.index, b.makespan, b.added_finish_time)
        action = rng.random()
        if action < 0.6 or not sched.legs:
            job = single_job(_task(rng, world, f"t{i}"), "r1", now)
            assert job is not None
            sched.commit(sched.best_insertion(job, rng.choice(["makespan", "total-time"]), now))
        elif action < 0.8:
            sched.remove(rng.choice(sched.legs).task_id, now)
        else:
            first = sched.legs[0]
            now = max(now, first.finish_time)
            sched.complete(first.task_id)


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    prev_time=st.sampled_from([0.0, 3.25, 1e6 / 3]),
    wait=st.sampled_from([-1.0, 0.0, 5e-13, 2e-12, 7.5]),
    service=st.sampled_from([0.0, 5e-13, 2e-12, 1.5]),
    same_place=st.booleans(),
)
def test_a_visit_timed_directly_ends_where_and_when_its_walk_does(
    seed: int, prev_time: float, wait: float, service: float, same_place: bool
) -> None:
    # the visit's own solo_clock against the default one (its walk on a RouteClock) and the
    # built leg: waits within float noise of the clock, a visit where the robot already is
    rng = random.Random(seed)
    world = World(**WALLED)
    geo = Geometry(world)
    start = _free_point(rng, world)
    task = VisitTask(id="v", location=start if same_place else _free_point(rng, world), service_time=service)
    job = single_job(task, "r1", prev_time + wait)
    assert job is not None
    speed = rng.choice([0.3, 1.1, 2.0])
    hook = pricing_for("visit")
    direct = hook.solo_clock(geo, job, speed, prev_time, start)
    walked = KindPricing.solo_clock(hook, geo, job, speed, prev_time, start)
    leg = build_leg(geo, job, speed, prev_time, start)
    assert direct == walked == (leg.finish_time, leg.end_position)


ROOM = {  # a closed room in the middle: no path between inside and outside
    "obstacles": [rect(7, 7, 13, 7.5), rect(7, 12.5, 13, 13), rect(7, 7, 7.5, 13), rect(12.5, 7, 13, 13)],
    "bounds": (0.0, 0.0, 20.0, 20.0),
}


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), walled=st.booleans())
def test_a_visits_durations_asked_together_are_each_one_asked_alone(seed: int, walled: bool) -> None:
    # from free places (some in a closed room, so unreachable), the visit's own place and a
    # blocked one: the visit's solo_durations against the default (solo_duration one by one)
    rng = random.Random(seed)
    world = World(**(WALLED if walled else ROOM))
    geo, alone = Geometry(world), Geometry(World(**(WALLED if walled else ROOM)))
    place = _free_point(rng, world)
    task = VisitTask(id="v", location=place, service_time=rng.choice([0.0, 1.5]))
    job = single_job(task, "r1", 0.0)
    assert job is not None
    starts = [_free_point(rng, world) for _ in range(6)] + [place, (10.0, 7.2), (10.0, 10.0)]
    rng.shuffle(starts)
    hook, speed = pricing_for("visit"), rng.choice([0.3, 1.1])
    together = hook.solo_durations(geo, job, speed, starts)
    one_by_one = KindPricing.solo_durations(hook, alone, job, speed, starts)
    assert together == one_by_one
    for start, found in zip(starts, together, strict=True):
        try:
            expected: tuple[float, tuple[float, float]] | None = hook.solo_duration(alone, job, speed, start)
        except GeometryError:
            expected = None
        assert found == expected, start
    assert any(found is None for found in together) and any(found is not None for found in together)
    # and from one start to several visits (the legs a new job delays)
    jobs = [
        single_job(VisitTask(id=f"v{i}", location=p, service_time=1.0), "r1", 0.0)
        for i, p in enumerate(starts)
    ]
    assert all(j is not None for j in jobs)
    later = [j for j in jobs if j is not None]
    from_one = hook.durations_from(geo, later, speed, place)
    assert from_one == KindPricing.durations_from(hook, alone, later, speed, place)
    assert any(found is None for found in from_one) and any(found is not None for found in from_one)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), legs=st.integers(1, 7), before_meetings=st.booleans())
def test_a_remembered_insertion_anchor_is_the_one_found_afresh(
    seed: int, legs: int, before_meetings: bool
) -> None:
    # asked again and again at a few times, while legs start, finish and are added: each answer
    # is that of a schedule that never remembered one
    rng = random.Random(seed)
    world = World(**WALLED)
    sched = Schedule(
        geometry=Geometry(world),
        speed=1.1,
        origin_position=_free_point(rng, world),
        before_meetings=before_meetings,
    )
    for i in range(legs):
        job = single_job(_task(rng, world, f"t{i}"), "r1", 0.0)
        assert job is not None
        sched.commit(sched.best_insertion(job, "makespan", 0.0))
    ends = [leg.start_time for leg in sched.legs]
    times = [0.0, *ends, *(t + 1e-7 for t in ends)]
    for step in range(30):
        now = rng.choice(times)
        fresh = dataclasses.replace(sched, legs=list(sched.legs), started=set(sched.started), _timed=None)
        assert sched.insertion_anchor(now) == fresh.insertion_anchor(now), (step, now)
        action = rng.random()
        if action < 0.3 and sched.legs:
            sched.mark_started(rng.choice(sched.legs).task_id)
        elif action < 0.4 and sched.legs:
            sched.complete(sched.legs[0].task_id)
        elif action < 0.5:
            job = single_job(_task(rng, world, f"n{step}"), "r1", 0.0)
            assert job is not None
            sched.commit(sched.best_insertion(job, "makespan", 0.0))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), legs=st.integers(2, 8), pair_at=st.integers(-1, 8))
def test_an_insertion_prices_exactly_the_legs_its_commit_builds(seed: int, legs: int, pair_at: int) -> None:
    rng = random.Random(seed)
    world = World(**WALLED)
    sched = Schedule(
        geometry=Geometry(world), speed=1.1, origin_position=_free_point(rng, world), before_meetings=True
    )
    for i in range(legs):
        if i == pair_at:  # a meeting far enough ahead that flexible legs may go before it
            meet = _free_point(rng, world)
            task = RendezvousTask(id=f"m{i}", region=None)
            job = Job(task=task, role="meet", team=("r1", "r2"), meet_point=meet, meet_time=500.0 + i)
            sched.append_pair(job)
            continue
        job = single_job(_task(rng, world, f"t{i}"), "r1", rng.choice([0.0, 40.0]))
        assert job is not None
        sched.commit(sched.insertion_at(job, rng.choice(list(sched.insertion_positions(0.0))), 0.0))
    probe = single_job(_task(rng, world, "p"), "r1", 0.0)
    assert probe is not None
    positions = list(sched.insertion_positions(0.0))
    # every position at once (its durations memoised together first), then one at a time
    together = dataclasses.replace(sched, legs=list(sched.legs), _durations={}, _tail=[], _timed=None)
    assert together._position_costs(probe, positions) == [retimed(sched, probe, i) for i in positions]
    for index in positions:
        assert sched._cheap_costs(probe, index) == retimed(sched, probe, index)
        trial = dataclasses.replace(sched, legs=list(sched.legs), started=set(sched.started))
        try:
            insertion = trial.insertion_at(probe, index, 0.0)
        except MissedMeeting:
            continue
        before = [leg.finish_time for leg in trial.legs[index:]]
        trial.commit(insertion)
        after = trial.legs[index:]
        assert after[0] == insertion.leg
        assert (insertion.start_time, insertion.finish_time) == (after[0].start_time, after[0].finish_time)
        # built legs: each starts where the one before ends, and they end at the priced times
        for prev, leg in itertools.pairwise([*trial.legs[: index + 1], *after[1:]]):
            assert leg.route[0][1:] == prev.route[-1][1:] and leg.route[0][0] == prev.finish_time
        assert trial.legs[-1].finish_time == insertion.makespan
        assert sum(leg.finish_time for leg in after) - sum(before) == insertion.added_finish_time


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), legs=st.integers(3, 9))
def test_cached_insertion_costs_survive_route_improvement_and_swap_trials(seed: int, legs: int) -> None:
    rng = random.Random(seed)
    world = World(**WALLED)
    sched = Schedule(geometry=Geometry(world), speed=1.1, origin_position=_free_point(rng, world))
    for i in range(legs):  # insertion order, not the best order: improvement has work to do
        job = single_job(_task(rng, world, f"t{i}"), "r1", 0.0)
        assert job is not None
        at = rng.choice(list(sched.insertion_positions(0.0)))
        sched.commit(sched.insertion_at(job, at, 0.0))
    probe = single_job(_task(rng, world, "p"), "r1", 0.0)
    assert probe is not None
    sched.best_insertion(probe, "makespan", 0.0)  # fill the memo for the old order
    # A swap quote is priced on a trial copy: the real schedule and its prices stay as they were.
    before = [sched._cheap_costs(probe, k) for k in sched.insertion_positions(0.0)]
    value_with_swap(sched, rng.choice(sched.legs).task_id, probe, "makespan", 0.0)
    assert [sched._cheap_costs(probe, k) for k in sched.insertion_positions(0.0)] == before
    improve_route(sched, rng.choice(["makespan", "total-time"]), 0.0)
    fresh = dataclasses.replace(
        sched, legs=list(sched.legs), started=set(sched.started), _tail=[], _timed=None
    )
    for index in sched.insertion_positions(0.0):
        assert sched._cheap_costs(probe, index) == fresh._cheap_costs(probe, index)


def test_views_of_one_world_share_paths_and_two_worlds_do_not() -> None:
    world, other = World(**WALLED), World(bounds=(0.0, 0.0, 20.0, 20.0))
    a, b, c = Geometry(world), Geometry(world), Geometry(other)
    start, end = (2.0, 9.0), (18.0, 9.0)  # the obstacle is in between
    assert a.path(start, end) == tuple(world.path(start, end))
    assert b._paths is a._paths and (start, end) in b._paths
    assert (start, end) not in c._paths
    assert c.distance(start, end) == pytest.approx(16.0)
    assert a.distance(start, end) > 16.0 + 1.0


def _robot(name: str, x: float, y: float, speed: float = 1.0, ready: float = 0.0) -> Availability:
    return Availability(robot=name, position=(x, y), speed=speed, ready_at=ready)


def test_pair_quotes_equal_quote_pair_and_follow_availability_changes() -> None:
    geo = Geometry(World(**WALLED))
    quotes = PairQuotes(Geometry(World(**WALLED)))
    push = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 5.0), solo_speed=0.2, joint_speed=1.0)
    meet = RendezvousTask(id="m")
    a, b = _robot("r1", 2.0, 4.0), _robot("r2", 16.0, 14.0, speed=1.4, ready=2.0)
    for task in (push, meet):
        first = quotes.quote(task, a, b, "makespan")
        assert first == quote_pair(geo, task, a, b, "makespan")
        assert quotes.quote(task, a, b, "makespan") is first
    assert (quotes.hits, quotes.misses) == (2, 2)
    later = dataclasses.replace(b, ready_at=9.0)
    moved = quotes.quote(push, a, later, "makespan")
    assert quotes.misses == 3
    assert moved == quote_pair(geo, push, a, later, "makespan")
    assert moved.finish_time > first.finish_time or moved.plan != first.plan


def test_pair_quotes_repeat_a_refusal_with_its_reason() -> None:
    quotes = PairQuotes(Geometry(World(**WALLED)))
    easy = PushTask(id="b", box=(2.0, 9.0), goal=(4.0, 9.0), solo_speed=1.0, joint_speed=1.0)
    a, b = _robot("r1", 2.0, 8.0), _robot("r2", 18.0, 18.0)
    with pytest.raises(NoBid) as first:
        quotes.quote(easy, a, b, "makespan")
    with pytest.raises(NoBid) as again:
        quotes.quote(easy, a, b, "makespan")
    assert str(again.value) == str(first.value) and "no pair push" in str(first.value)
    assert (quotes.hits, quotes.misses) == (1, 1)


def _both_orders_solved(
    geo: Geometry, task: PushTask, first: Availability, second: Availability
) -> tuple[object, ...] | str:
    """The oracle of :func:`agents.tasks.push.best_push_order`: both orders solved, compared in
    the order (first, second); the legs, or the refusal's text."""
    try:
        alone = min(solo_push_finish(geo, task, first), solo_push_finish(geo, task, second))
    except GeometryError as exc:
        return f"task {task.id!r}: the box is unreachable: {exc}"
    reasons: list[str] = []
    best: tuple[float, float, tuple[object, ...]] | None = None
    for pusher, helper in ((first, second), (second, first)):
        fastest = max(solo_push_speed(task, pusher.speed), team_push_speed(task, pusher.speed, helper.speed))
        try:
            walk = geo.distance(pusher.position, task.box) / pusher.speed
            bound = pusher.ready_at + walk + geo.distance(task.box, task.goal) / fastest
            if bound >= alone - 1e-9:
                reasons.append(f"{pusher.robot} first: cannot beat pushing alone ({alone:.3f} s)")
                continue
            legs = push_legs(geo, task, pusher, helper)
        except (GeometryError, MissedMeeting, NoBid) as exc:
            reasons.append(f"{pusher.robot} first: {exc}")
            continue
        finish = max(legs[0][1].finish_time, legs[1][1].finish_time)
        if finish >= alone - 1e-9:
            reasons.append(
                f"{pusher.robot} first: team finishes at {finish:.3f} s, pushing alone at {alone:.3f} s"
            )
            continue
        at_box = legs[0][1].box_route[0][0]
        if best is None or finish < best[0] - 1e-9 or (finish <= best[0] + 1e-9 and at_box < best[1]):
            best = (finish, at_box, legs)
    if best is None:
        return f"task {task.id!r}: no pair push worth bidding ({'; '.join(reasons)})"
    return best[2]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_a_pair_push_solves_only_the_order_that_can_win_and_gets_the_answer_of_both(seed: int) -> None:
    rng = random.Random(seed)
    world = World(**WALLED)
    geo = Geometry(world)
    task = PushTask(
        id="b",
        box=_free_point(rng, world),
        goal=_free_point(rng, world),
        # mostly boxes a pair pushes faster (both orders worth solving), some it does not
        solo_speed=rng.choice([0.0, round(rng.uniform(0.05, 0.4), 3), round(rng.uniform(0.4, 1.2), 3)]),
        joint_speed=round(rng.uniform(0.6, 1.2), 3),
    )
    pair = [
        _robot(name, *_free_point(rng, world), speed=rng.choice([1.0, 1.4]), ready=rng.choice([0.0, 3.0]))
        for name in ("r1", "r2")
    ]
    if rng.random() < 0.3:  # the same place and time: both orders tie
        pair[1] = dataclasses.replace(pair[0], robot="r2")
    expected = _both_orders_solved(Geometry(world), task, *pair)
    try:
        got: tuple[object, ...] | str = best_push_order(geo, task, *pair)
    except NoBid as exc:
        got = str(exc)
    assert got == expected


def test_a_jobs_pair_flag_is_its_kinds_team_roles_and_follows_a_replaced_role() -> None:
    push = PushTask(id="b", box=(1.0, 1.0), goal=(5.0, 5.0), solo_speed=0.5, joint_speed=1.0)
    jobs = [
        Job(task=VisitTask(id="v", location=(1.0, 1.0)), role="visit", team=("r1",)),
        Job(task=push, role="solo-push", team=("r1",)),
        Job(
            task=push, role="pusher", team=("r1", "r2"), meet_point=(2.0, 2.0), meet_time=3.0, team_speed=0.8
        ),
        Job(
            task=RendezvousTask(id="m", region=None),
            role="meet",
            team=("r1", "r2"),
            meet_point=(2.0, 2.0),
            meet_time=3.0,
        ),
    ]
    for job in jobs:
        assert job.is_pair == (job.role in pricing_for(job.task.kind).team_roles)
    assert [job.is_pair for job in jobs] == [False, False, True, True]
    helper = dataclasses.replace(jobs[2], role="helper")
    solo = dataclasses.replace(jobs[2], role="solo-push", team=("r1",), meet_point=None, meet_time=None)
    assert helper.is_pair and not solo.is_pair
    # not part of what a job is: equal jobs stay equal, with the same hash
    again = Job(
        task=push, role="pusher", team=("r1", "r2"), meet_point=(2.0, 2.0), meet_time=3.0, team_speed=0.8
    )
    assert again == jobs[2] and hash(again) == hash(jobs[2]) and "is_pair" not in repr(again)
