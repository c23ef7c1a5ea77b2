"""A visit's leg timed from remembered steps ends where and when walking its path does.

:meth:`agents.routes.Geometry.steps` keeps, per (from, to, speed), the seconds of each step
:func:`agents.routes.clock_along` takes; the visit's ``solo_clock`` adds them to its clock.  The
clock must be the walk's to the bit whatever time it starts from (the memo is asked again and
again from other clocks), and a visit where the robot already is must end at the very point it
started from (its own bits, ``-0.0`` included).
"""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.kinds import pricing_for
from agents.routes import Geometry, clock_along, clock_steps
from agents.schedule import build_leg, single_job
from meetpoint import World
from protocol.messages import VisitTask
from tests.support.oracle import rect

WORLD = {
    "obstacles": [rect(6.0, 6.0, 14.0, 12.0), rect(2.0, 14.0, 9.0, 15.0)],
    "bounds": (0.0, 0.0, 20.0, 20.0),
    "clearance": 0.25,
}


def _free_point(rng: random.Random, world: World) -> tuple[float, float]:
    while True:
        p = (rng.uniform(0.5, 19.5), rng.uniform(0.5, 19.5))
        if world.is_free(p):
            return p


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    clocks=st.lists(st.floats(0.0, 1e5, allow_nan=False), min_size=1, max_size=6),
    speed=st.sampled_from([0.3, 0.7, 1.1, 2.0, 3.3]),
)
def test_remembered_steps_give_the_walks_clock_from_any_start(
    seed: int, clocks: list[float], speed: float
) -> None:
    rng = random.Random(seed)
    world = World(**WORLD)
    geo = Geometry(world)
    a, b = _free_point(rng, world), _free_point(rng, world)
    path = geo.path(a, b)
    for t in clocks:  # the first asks the path, the others find the steps remembered
        steps, end = geo.steps(a, b, speed)
        clock = t
        for seconds in steps:
            clock += seconds
        assert (clock, end if steps else a) == clock_along(t, a, path, speed)
    assert geo.steps(a, b, speed) == clock_steps(a, path, speed)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    prev_time=st.floats(0.0, 500.0, allow_nan=False),
    wait=st.sampled_from([0.0, 1e-13, 0.5, 30.0]),
    service=st.sampled_from([0.0, 1e-13, 2.5]),
    here=st.sampled_from(["elsewhere", "there", "there, -0.0"]),
)
def test_a_visit_timed_from_remembered_steps_is_its_built_leg(
    seed: int, prev_time: float, wait: float, service: float, here: str
) -> None:
    # asked twice from different clocks (the second from the memo), each against the leg built
    rng = random.Random(seed)
    world = World(
        **{**WORLD, "bounds": (-20.0, -20.0, 20.0, 20.0), "obstacles": [rect(6.0, 6.0, 14.0, 12.0)]}
    )
    geo = Geometry(world)
    place = (0.0, rng.uniform(-19.0, 5.0))
    start = _free_point(rng, world) if here == "elsewhere" else place
    if here == "there, -0.0":
        start = (-0.0, place[1])  # the same key as the place: the memo answers for both
        geo.steps(place, place, 1.1)
    task = VisitTask(id="v", location=place, service_time=service)
    hook = pricing_for("visit")
    for clock in (prev_time, prev_time * 1.5 + 3.0):
        job = single_job(task, "r1", clock + wait)
        assert job is not None
        timed = hook.solo_clock(geo, job, 1.1, clock, start)
        leg = build_leg(geo, job, 1.1, clock, start)
        assert timed == (leg.finish_time, leg.end_position)
        assert str(timed[1]) == str(leg.end_position)  # the same bits of a zero's sign
