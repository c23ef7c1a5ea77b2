"""``box_push``'s paths are the world's: where a plan says ``world_paths``, the meeting's
``path_a`` (box to meeting), ``path_b`` (helper to meeting) and ``goal_path`` (meeting to goal)
are, point for point, what :meth:`World.path` gives between the same ends, so the agents keep
them instead of asking the site table again (``agents.routes.Geometry.push_meeting``).  And the
solver's memo of the box's and the helper's paths to the box and the goal changes no bit of any
plan.

Worlds: seeded random ones with and without clearance, boxes and helpers on obstacle corners and
edges (meetings on the boundary), a box that cannot move alone, and the unbounded plane with far
points, where the plan promises nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from meetpoint import Mover, World, box_push
from meetpoint.boxpush import _CONNECTS, _REACHES
from meetpoint.types import PushPlan
from tests.support.oracle import OMover, WorldSpec, random_push, random_world, rect

WORLDS = [random_world(700 + s, size=("small", "medium", "large")[s % 3]) for s in range(6)] + [
    random_world(800 + s, clearance=0.2) for s in range(3)
]


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def _corner_cases(spec: WorldSpec, world: World, rng: np.random.Generator) -> list[tuple[OMover, OMover]]:
    """A box on an obstacle corner and a helper on an edge's midpoint (free ones only)."""
    corners = [(float(x), float(y)) for poly in spec.obstacles for x, y in poly]
    mids = [
        ((x0 + x1) / 2, (y0 + y1) / 2)
        for poly in spec.obstacles
        for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1], strict=True)
    ]
    corners = [p for p in corners if world.is_free(p)]
    mids = [p for p in mids if world.is_free(p)]
    if not corners or not mids:
        return []
    out = []
    for _ in range(3):
        p = corners[int(rng.integers(len(corners)))]
        q = mids[int(rng.integers(len(mids)))]
        out.append((OMover(p, float(rng.uniform(0.2, 1.5)), 0.0), OMover(q, 1.0, float(rng.uniform(0, 3)))))
    return out


def _paths_of(plan: PushPlan) -> list[tuple[tuple[float, float], ...]]:
    assert plan.meet is not None
    return [plan.meet.path_a, plan.meet.path_b, plan.goal_path]


@pytest.mark.parametrize("spec", WORLDS, ids=[f"{i}-{w.kind}-c{w.clearance:g}" for i, w in enumerate(WORLDS)])
def test_a_plans_paths_are_the_worlds_paths_point_for_point(spec: WorldSpec) -> None:
    world = World(**spec.kwargs())
    oracle = spec.oracle()
    rng = np.random.default_rng(len(spec.obstacles))
    cases = [random_push(oracle, rng)[:3] for _ in range(12)]
    for box, helper in _corner_cases(spec, world, rng):
        goal = random_push(oracle, rng)[2]
        if oracle.connected(box.position, goal) and oracle.connected(box.position, helper.position):
            cases.append((box, helper, goal))
    checked = bent = 0
    for box, helper, goal in cases:
        plan = box_push(world, _mover(box), _mover(helper), goal, 1.5)
        if plan.meet is None:
            continue
        assert plan.world_paths  # bounded worlds: always
        meet = plan.meet.point
        ends = [(box.position, meet), (helper.position, meet), (meet, goal)]
        for path, (a, b) in zip(_paths_of(plan), ends, strict=True):
            assert path == tuple(world.path(a, b)), (box, helper, goal, a, b)
            bent += len(path) > 2
        checked += 1
    assert checked >= 8
    assert bent > 0 or len(spec.obstacles) < 2


def test_a_box_that_cannot_move_alone_meets_at_the_box_on_the_worlds_paths() -> None:
    world = World(obstacles=[rect(4, 2, 5, 8)], bounds=(0.0, 0.0, 10.0, 10.0))
    box, helper, goal = Mover((2.0, 5.0), 0.0, 1.0), Mover((8.0, 5.0), 1.0, 0.0), (9.0, 1.0)
    plan = box_push(world, box, helper, goal, 1.0)
    assert plan.meet is not None and plan.meet.point == (2.0, 5.0) and plan.world_paths
    assert plan.meet.path_b == tuple(world.path(helper.position, box.position))
    assert len(plan.meet.path_b) > 2  # around the wall
    assert plan.goal_path == tuple(world.path(box.position, goal))


def test_far_points_on_the_unbounded_plane_promise_nothing() -> None:
    """Beyond 100 x the world's scale a segment test's tolerance depends on its batch, so a
    point's reach may see other nodes than its sight: the plan does not claim World.path's."""
    world = World(obstacles=[rect(-1, -1, 1, 1), rect(3, -2, 4, 2)], bounds=None)
    near = box_push(world, Mover((-5.0, 0.5), 0.5, 0.0), Mover((10.0, 0.5), 1.0, 0.0), (6.0, 0.5), 1.0)
    far = box_push(world, Mover((-5.0, 0.5), 0.5, 0.0), Mover((4e5, 0.5), 1.0, 0.0), (6.0, 0.5), 1.0)
    assert near.meet is not None and near.world_paths
    assert far.meet is not None and not far.world_paths


def _bits(plan: PushPlan) -> str:
    stats = sorted((k, v) for k, v in plan.stats.items() if k != "seconds")
    return repr(
        (plan.solo_finish_time, plan.team_finish_time, plan.meet, plan.box_route, plan.goal_path, stats)
    )


def test_the_solvers_memo_of_paths_changes_no_bit_of_a_plan() -> None:
    """Ask each question on a warm memo (the box's and helpers' paths asked before, in another
    order and with other ready times) and on a fresh world: the same plans to the bit."""
    spec = random_world(901, size="medium")
    oracle, rng = spec.oracle(), np.random.default_rng(901)
    questions = []
    for _ in range(6):
        box, helper, goal, joint = random_push(oracle, rng)
        for lag in (0.0, 1.25, -2.5):
            questions.append((box, OMover(helper.position, helper.speed, helper.ready_at + lag), goal, joint))
    warm = World(**spec.kwargs())
    for box, helper, goal, joint in reversed(questions):
        box_push(warm, _mover(box), _mover(helper), goal, joint)
    assert len(_CONNECTS[warm]) > 0
    for box, helper, goal, joint in questions:
        fresh = World(**spec.kwargs())
        assert fresh not in _CONNECTS and fresh not in _REACHES
        expected = box_push(fresh, _mover(box), _mover(helper), goal, joint)
        assert _bits(box_push(warm, _mover(box), _mover(helper), goal, joint)) == _bits(expected)
