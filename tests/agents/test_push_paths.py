"""Pair pushes priced on the solver's own paths: the same quotes, to the bit, as on paths and
lengths the site table computes.

:meth:`agents.routes.Geometry.push_meeting` keeps the meet-point solver's paths to and from the
meeting point (``PushPlan.world_paths``), and the push legs read their lengths from them
(:meth:`Geometry.path_length`), so a meeting point never enters the site table.  Oracle: the
same questions on a twin world (another ``World`` object of the same obstacles, so no table is
shared) whose geometry keeps nothing the solver hands over.  A kept path that is not the
world's (teeth: the straight segment between its ends) must show in some quote.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence

from agents.pricing import Availability, NoBid, quote_pair
from agents.routes import Geometry, Point
from meetpoint import World
from protocol.messages import PushTask
from tests.support.oracle import WorldSpec, random_world, rect

SPECS = [
    random_world(31, size="medium"),
    random_world(32, kind="corridor"),
    random_world(33, clearance=0.15),
    WorldSpec("wall", [rect(4.0, 1.0, 5.0, 9.0)]),
]


def _free(rng: random.Random, world: World) -> tuple[float, float]:
    while True:
        p = (round(rng.uniform(0.3, 9.7), 3), round(rng.uniform(0.3, 9.7), 3))
        if world.is_free(p):
            return p


def _cases(spec: WorldSpec, world: World, count: int) -> list[tuple[PushTask, Availability, Availability]]:
    rng = random.Random(len(spec.obstacles) * 1000 + count)
    out = []
    for k in range(count):
        task = PushTask(
            id=f"b{k}",
            box=_free(rng, world),
            goal=_free(rng, world),
            solo_speed=rng.choice([0.0, round(rng.uniform(0.05, 0.4), 3), round(rng.uniform(0.4, 1.0), 3)]),
            joint_speed=round(rng.uniform(0.6, 1.2), 3),
        )
        first, second = (
            Availability(
                robot=name,
                position=_free(rng, world),
                speed=rng.choice([1.0, 1.4]),
                ready_at=rng.choice([0.0, 2.5, 7.0]),
            )
            for name in ("r1", "r2")
        )
        out.append((task, first, second))
    return out


def _answer(geo: Geometry, task: PushTask, first: Availability, second: Availability) -> str:
    try:
        return repr(quote_pair(geo, task, first, second, "makespan"))
    except NoBid as exc:
        return str(exc)


def _priced(spec: WorldSpec, adopt: Callable[[Geometry, Sequence[Point]], None] | None) -> list[str]:
    """Every case's quote (repr) or refusal, both orders of the pair, on a fresh world
    (``adopt``: what the geometry does with the solver's paths instead of keeping them)."""
    world = World(**spec.kwargs())
    geo = Geometry(world)
    if adopt is not None:
        geo._adopt = lambda path: adopt(geo, path)  # type: ignore[method-assign]
    answers = []
    for task, first, second in _cases(spec, world, 14):
        answers.append(_answer(geo, task, first, second))
        answers.append(_answer(geo, task, second, first))
    return answers


def _keep_nothing(geo: Geometry, path: Sequence[Point]) -> None:
    return None


def _keep_straight(geo: Geometry, path: Sequence[Point]) -> None:
    Geometry._adopt(geo, (path[0], path[-1]))


def test_pair_pushes_on_the_solvers_paths_quote_what_the_site_tables_paths_quote() -> None:
    for spec in SPECS:
        kept = _priced(spec, adopt=None)
        plain = _priced(spec, adopt=_keep_nothing)
        assert kept == plain, spec.kind
        assert sum("no pair push" not in a for a in kept) >= 6, spec.kind  # most cases bid


def test_the_solvers_paths_are_kept_and_the_meeting_point_stays_out_of_the_site_table() -> None:
    spec = SPECS[0]
    world = World(**spec.kwargs())
    geo = Geometry(world)
    twin = Geometry(World(**spec.kwargs()))
    met = 0
    for task, first, second in _cases(spec, world, 14):
        try:
            quote = quote_pair(geo, task, first, second, "makespan")
        except NoBid:
            continue
        meet = quote.plan.meet_point
        assert meet is not None
        if meet not in (task.box, task.goal, first.position, second.position):
            assert meet not in geo._sites._index  # never registered: no sight, no lengths
            met += 1
        helper = quote.plan.robots[1]
        start = first.position if helper == first.robot else second.position
        for a, b in ((task.box, meet), (start, meet), (meet, task.goal)):
            if a != b:
                assert (a, b) in geo._paths
                assert geo.path(a, b) == twin.path(a, b)
                assert geo.path_length(a, b) == twin.distance(a, b)
    assert met >= 3


def test_a_kept_path_that_is_not_the_worlds_shows_in_the_quotes() -> None:
    """Teeth: keeping the straight segment instead of the solver's path changes some quote."""
    differs = 0
    for spec in SPECS:
        honest = _priced(spec, adopt=None)
        wrong = _priced(spec, adopt=_keep_straight)
        differs += honest != wrong
    assert differs > 0
