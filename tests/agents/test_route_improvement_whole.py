"""``improve_route`` as a robot calls it: on a tail of at most ``EXACT_LEGS`` legs the order it
leaves is the best of every order, by times worked out here by hand (a free plane: straight legs
at the robot's speed plus each visit's stay), and it never leaves a worse one; and ``_better``,
the comparison every search of the module shares, is lexicographic up to its noise.

The module's own tests check its searches piece by piece against references that share
``_better`` and never call ``improve_route``: a route improvement that used the local search at
every size, or compared makespans only, passed them.
"""

from __future__ import annotations

import itertools
import math
import random

from hypothesis import example, given, settings
from hypothesis import strategies as st

from agents import route_improvement
from agents.route_improvement import _better, improve_route
from agents.routes import Geometry
from agents.schedule import Schedule, single_job
from meetpoint import World
from protocol.messages import Objective, VisitTask

SIDE = 20.0
SPEED = 1.0


def _cost(
    start: tuple[float, float], t0: float, visits: list[VisitTask], objective: Objective
) -> tuple[float, float]:
    """(makespan, sum of finish times) of ``visits`` done in order from ``start`` at ``t0`` s,
    ordered as the objective compares them."""
    t, here, total = t0, start, 0.0
    for visit in visits:
        t += math.dist(here, visit.location) / SPEED + visit.service_time
        here, total = visit.location, total + t
    return (t, total) if objective == "makespan" else (total, t)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    tail=st.integers(2, route_improvement.EXACT_LEGS),
    objective=st.sampled_from(["makespan", "total-time"]),
)
@example(seed=4, tail=6, objective="makespan")  # the local search alone ends 8 % above the best order
def test_a_short_tail_is_left_in_its_best_order_and_never_worse(
    seed: int, tail: int, objective: Objective
) -> None:
    rng = random.Random(seed)
    world = World(bounds=(0.0, 0.0, SIDE, SIDE))
    origin = (rng.uniform(0, SIDE), rng.uniform(0, SIDE))
    schedule = Schedule(geometry=Geometry(world), speed=SPEED, origin_position=origin)
    visits = [
        VisitTask(
            id=f"t{i}",
            location=(rng.uniform(0, SIDE), rng.uniform(0, SIDE)),
            service_time=rng.choice([0.0, 1.0, 3.0]),
        )
        for i in range(tail + 1)  # the first leg departs at 0 s: it stays where it is
    ]
    for visit in visits:  # in the drawn order, not the best one
        job = single_job(visit, "r1", 0.0)
        assert job is not None
        schedule.commit(schedule.insertion_at(job, len(schedule.legs), 0.0))
    first, rest = visits[0], visits[1:]
    t0 = math.dist(origin, first.location) / SPEED + first.service_time
    before = _cost(first.location, t0, rest, objective)
    best = min(_cost(first.location, t0, list(order), objective) for order in itertools.permutations(rest))

    changed = improve_route(schedule, objective, 0.0)

    by_id = {v.id: v for v in visits}
    assert schedule.legs[0].job.task.id == first.id
    assert sorted(leg.job.task.id for leg in schedule.legs) == sorted(by_id)
    done = [by_id[leg.job.task.id] for leg in schedule.legs[1:]]
    after = _cost(first.location, t0, done, objective)
    assert math.isclose(after[0], best[0], rel_tol=1e-9), (after, best)
    assert after[0] <= before[0] + 1e-9
    assert changed == (done != rest)
    # the legs were rebuilt in that order: the schedule ends when the order does
    makespan = _cost(first.location, t0, done, "makespan")[0]
    assert math.isclose(schedule.legs[-1].finish_time, makespan, rel_tol=1e-9)


def test_better_is_lexicographic_up_to_its_noise() -> None:
    noise = route_improvement._NOISE
    assert _better((1.0, 9.0), (2.0, 0.0))  # the first part decides
    assert not _better((2.0, 0.0), (1.0, 9.0))
    assert _better((1.0, 5.0), (1.0, 6.0))  # a tie on the first part: the second decides
    assert _better((1.0 + noise / 2, 5.0), (1.0, 6.0))  # within the noise, still a tie
    assert not _better((1.0, 6.0), (1.0, 6.0))  # equal is not better
    assert not _better((1.0, 6.0 - noise / 2), (1.0, 6.0))  # nor is a gain within the noise
