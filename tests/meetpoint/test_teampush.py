"""``team_push``: a heavy box with a team-size speed table, against the brute-force oracle.

For teams gathered at the box the oracle tries every subset of every size in the table (its own
geodesics); en-route pairs are checked with the oracle's box-push objective at the plan's own
meeting point, and against its grid minimum over every ordered pair on a small case.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from meetpoint import GeometryError, Mover, UnreachableError, World
from meetpoint.teampush import team_push
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    at_most,
    brute_minimum,
    check_polyline,
    push_values,
    random_world,
    rect,
    rel_close,
)

WORLDS = [random_world(900 + s, size=("small", "medium")[s % 2]) for s in range(6)]
TABLES = [{1: 0.0, 2: 0.4, 3: 0.9}, {1: 0.3, 2: 0.8, 3: 1.1}, {2: 0.6, 4: 1.4}]


def _gathered_brute(
    oracle: Oracle,
    box: tuple[float, float],
    goal: tuple[float, float],
    robots: list[OMover],
    table: dict[int, float],
) -> dict[int, float]:
    dist = oracle.geodesic([r.position for r in robots], [box])[:, 0]
    arrival = [r.ready_at + d / r.speed for r, d in zip(robots, dist, strict=True)]
    length = oracle.distance(box, goal)
    out = {}
    for k, v in table.items():
        best = math.inf
        if v > 0:
            for team in itertools.combinations(range(len(robots)), k):
                speed = min(v, *(robots[i].speed for i in team))
                best = min(best, max(arrival[i] for i in team) + length / speed)
        out[k] = best
    return out


@pytest.mark.parametrize("spec", WORLDS, ids=[f"{i}-{w.kind}" for i, w in enumerate(WORLDS)])
def test_team_plan_matches_every_subset_and_checks_out(spec: WorldSpec) -> None:
    oracle, world = spec.oracle(), World(**spec.kwargs())
    rng = np.random.default_rng(len(spec.obstacles) + 11)
    for table in TABLES:
        n = int(rng.integers(3, 6))
        pts = oracle.random_free_points(rng, n + 2, 1e-3)
        box, goal = (tuple(float(c) for c in pts[0]), tuple(float(c) for c in pts[1]))
        robots = [
            OMover((float(p[0]), float(p[1])), float(rng.uniform(0.3, 2.0)), float(rng.uniform(0, 2)))
            for p in pts[2:]
        ]
        if not all(oracle.connected(box, x) for x in [goal, *(r.position for r in robots)]):
            continue
        plan = team_push(world, box, goal, [Mover(r.position, r.speed, r.ready_at) for r in robots], table)
        brute = _gathered_brute(oracle, box, goal, robots, table)
        for k, v in brute.items():
            assert rel_close(plan.finish_by_size[k], v), (k, plan.finish_by_size[k], v)
        gathered = min(brute.values())
        assert at_most(plan.finish_time, gathered)
        assert plan.team_size == len(plan.members) == len(set(plan.members))
        if plan.en_route:
            assert plan.finish_time < gathered and plan.pair_plan is not None
            first, second = plan.members
            meet = plan.pair_plan.meet
            assert meet is not None
            d_first = oracle.distance(robots[first].position, box)
            box_mover = OMover(
                box,
                min(table[1], robots[first].speed),
                robots[first].ready_at + d_first / robots[first].speed,
            )
            joint = min(table[2], robots[first].speed, robots[second].speed)
            own = float(push_values(oracle, box_mover, robots[second], goal, joint, [meet.point], True)[0])
            assert rel_close(plan.finish_time, own), (plan.finish_time, own)
        else:
            assert rel_close(plan.finish_time, gathered)
            k = plan.team_size
            length = oracle.distance(box, goal)
            dist = oracle.geodesic([robots[i].position for i in plan.members], [box])[:, 0]
            start = max(
                robots[i].ready_at + d / robots[i].speed for i, d in zip(plan.members, dist, strict=True)
            )
            speed = min(table[k], *(robots[i].speed for i in plan.members))
            assert rel_close(plan.finish_time, start + length / speed)
            assert rel_close(plan.push_speed, speed) and rel_close(plan.start_time, start)
            assert not check_polyline(oracle, plan.box_route, box, goal, length)
            for i, path in zip(plan.members, plan.paths, strict=True):
                assert not check_polyline(oracle, path, robots[i].position, box)
        assert str(plan.team_size) in plan.reason


def test_en_route_pair_is_the_oracle_optimum_over_ordered_pairs() -> None:
    spec = WorldSpec("wall", [rect(4.0, 1.0, 6.0, 9.0)])
    oracle, world = spec.oracle(), World(**spec.kwargs())
    box, goal = (2.0, 2.0), (9.0, 8.0)
    robots = [OMover((1.0, 1.0), 1.0), OMover((8.0, 2.0), 1.5, 0.5), OMover((1.0, 9.0), 0.7)]
    table = {1: 0.35, 2: 0.9}
    plan = team_push(world, box, goal, [Mover(r.position, r.speed, r.ready_at) for r in robots], table)
    best = min(_gathered_brute(oracle, box, goal, robots, table).values())
    for first, second in itertools.permutations(range(3), 2):
        r1 = robots[first]
        box_mover = OMover(
            box, min(table[1], r1.speed), r1.ready_at + oracle.distance(r1.position, box) / r1.speed
        )
        joint = min(table[2], r1.speed, robots[second].speed)
        opt = brute_minimum(
            oracle,
            lambda m, b=box_mover, h=robots[second], j=joint: push_values(oracle, b, h, goal, j, m),
            24,
        )
        best = min(best, opt.value)
    assert at_most(plan.finish_time, best), (plan.finish_time, best)
    assert plan.en_route, plan.reason


def test_heavy_box_waits_for_its_smallest_movable_team() -> None:
    world = World(obstacles=[rect(4, 1, 6, 9)], bounds=(0, 0, 10, 10))
    robots = [Mover((1, 1), 1.0), Mover((1, 2), 1.0), Mover((9, 9), 2.0, 4.0)]
    plan = team_push(world, (2, 1), (2, 9), robots, {1: 0.0, 2: 0.0, 3: 0.5})
    assert plan.team_size == 3 and plan.members == (0, 1, 2)
    assert math.isinf(plan.finish_by_size[1]) and math.isinf(plan.finish_by_size[2])
    assert "fewer than 3 robots cannot move the box" in plan.reason
    # the slow member caps the push: a faster pair beats a trio held back by a slow robot
    slow = [Mover((1, 1), 0.1), Mover((2, 2), 1.0), Mover((3, 3), 1.0)]
    plan = team_push(world, (2, 1), (2, 9), slow, {2: 0.5, 3: 0.9})
    assert plan.members == (1, 2), plan.reason


def test_bad_tables_and_robots_get_clear_errors() -> None:
    world = World(obstacles=[rect(4, 1, 6, 9)], bounds=(0, 0, 10, 10))
    robots = [Mover((1, 1), 1.0), Mover((1, 2), 1.0)]
    with pytest.raises(GeometryError, match="non-empty mapping"):
        team_push(world, (2, 1), (2, 9), robots, {})
    with pytest.raises(GeometryError, match="integers >= 1"):
        team_push(world, (2, 1), (2, 9), robots, {0: 1.0})
    with pytest.raises(GeometryError, match=r"speeds\[2\]"):
        team_push(world, (2, 1), (2, 9), robots, {2: -1.0})
    with pytest.raises(GeometryError, match="no team of at most 2 robots"):
        team_push(world, (2, 1), (2, 9), robots, {1: 0.0, 3: 1.0})
    with pytest.raises(GeometryError, match="at least one"):
        team_push(world, (2, 1), (2, 9), [], {1: 1.0})
    walls = [rect(3, 3, 7, 3.5), rect(3, 6.5, 7, 7), rect(3, 3, 3.5, 7), rect(6.5, 3, 7, 7)]
    pocket = World(obstacles=walls, bounds=(0, 0, 10, 10))
    with pytest.raises(UnreachableError, match="goal"):
        team_push(pocket, (1, 1), (5, 5), robots, {1: 1.0})
