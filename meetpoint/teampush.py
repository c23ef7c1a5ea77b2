"""A heavy box pushed by a team whose push speed depends on its size.

``speeds`` maps a team size k to the box's speed (m/s) when k robots push it, e.g.
``{1: 0.0, 2: 0.4, 3: 0.9}``: one robot cannot move it, two push at 0.4 m/s, three at 0.9 m/s.
The box never moves with fewer robots than its smallest size of positive speed.

*Gathered at the box.*  A team of k robots walks to the box (robot r arrives at
``a_r = s_r + D(p_r, box)/k_r``, waiting allowed), then pushes along the geodesic to the goal
(length L) at ``min(speeds[k], slowest member's own speed)``; it finishes at
``max_r a_r + L / min(speeds[k], min_r k_r)``.  The meeting point is fixed (the box), so for a given
slowest admissible speed sigma the best team is the k earliest arrivals among the robots at least
that fast: trying every robot's speed as sigma gives the exact best team of size k.

*Meeting en route.*  When one robot can already move the box (``speeds[1] > 0``) and two push
faster, a first robot may start pushing alone and a second join it on the way: that is
:func:`meetpoint.box_push` (exact, Section IV search) with the box ready when the first robot
reaches it, the pair's joint speed capped by both robots' speeds.  Every ordered pair of robots
is tried.

The plan is the smallest finish over all of these; it reports the team, and the best finish per
team size (the reason for its size).  Units: metres, seconds, m/s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from meetpoint.boxpush import box_push
from meetpoint.errors import GeometryError, UnreachableError
from meetpoint.types import Mover, Point, PushPlan, as_point, check_speed
from meetpoint.world import World


@dataclass(frozen=True, slots=True)
class TeamPushPlan:
    """The fastest way to get a heavy box to its goal with a team (times absolute, s).

    ``members`` index the ``robots`` argument; ``team_size = len(members)``.  ``en_route`` is
    True when the second member joins a box the first is already pushing (then ``pair_plan`` is
    that :class:`PushPlan`; its ``meet`` says where).  ``start_time`` is when the team starts
    pushing together (the last member's arrival at the box, or the en-route meeting);
    ``push_speed`` (m/s) the team's speed from there.  ``finish_by_size[k]`` is the best finish
    of any team of k gathered at the box (inf: that size cannot move it or has too few robots);
    ``en_route_finish`` the best en-route pair (inf if none).  ``reason`` says why this size.
    """

    members: tuple[int, ...]
    finish_time: float
    start_time: float
    push_speed: float
    en_route: bool
    box_route: tuple[Point, ...]
    paths: tuple[tuple[Point, ...], ...]
    finish_by_size: dict[int, float]
    en_route_finish: float
    reason: str
    pair_plan: PushPlan | None = None
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def team_size(self) -> int:
        return len(self.members)


def team_push(
    world: World,
    box: Sequence[float],
    goal: Sequence[float],
    robots: Sequence[Mover],
    speeds: Mapping[int, float],
) -> TeamPushPlan:
    """The fastest team plan for the box at ``box`` to reach ``goal`` (see the module docstring).

    Raises :class:`GeometryError` for an empty robot list or a bad ``speeds`` table (sizes must
    be integers >= 1, speeds finite and >= 0, at least one size the robots can field must move
    the box), :class:`PointBlockedError` for a box, goal or robot that is not free and
    :class:`UnreachableError` when no team can reach the box and then the goal.
    """
    table = _check_table(speeds)
    robots = list(robots)
    if not robots:
        raise GeometryError("robots must hold at least one meetpoint.Mover")
    for i, r in enumerate(robots):
        if not isinstance(r, Mover):
            raise GeometryError(f"robots[{i}] must be a meetpoint.Mover, got {type(r).__name__}")
        check_speed(r.speed, f"robots[{i}].speed")
    movable = [k for k, v in table.items() if v > 0 and k <= len(robots)]
    if not movable:
        raise GeometryError(
            f"speeds {dict(speeds)!r}: no team of at most {len(robots)} robots can move the box"
        )
    reach_box = world.reach(as_point(box, "box"), "box")
    reach_goal = world.reach(as_point(goal, "goal"), "goal")
    try:
        length, route = world.connect(reach_box, reach_goal)
    except UnreachableError:
        raise UnreachableError(
            f"goal {reach_goal.point} cannot be reached from box {reach_box.point}"
        ) from None
    arrival: list[float] = []
    walk: list[tuple[Point, ...]] = []
    for i, r in enumerate(robots):
        reach_r = world.reach(r.position, f"robots[{i}].position")
        try:
            d, path = world.connect(reach_r, reach_box)
        except UnreachableError:
            arrival.append(math.inf)
            walk.append((r.position,))
            continue
        arrival.append(r.ready_at + d / r.speed)
        walk.append(tuple(path))

    finish_by_size: dict[int, float] = {}
    best: tuple[float, tuple[int, ...], float] | None = None
    for k in sorted(table):
        value, team, speed = _best_team(arrival, [r.speed for r in robots], k, table[k], length)
        finish_by_size[k] = value
        if team and math.isfinite(value) and (best is None or value < best[0]):
            best = (value, team, speed)

    en_route, en_plan, en_pair = math.inf, None, None
    if table.get(1, 0.0) > 0 and table.get(2, 0.0) > 0 and len(robots) >= 2 and length > 0:
        for first, second in itertools.permutations(range(len(robots)), 2):
            if not math.isfinite(arrival[first]):
                continue
            r1, r2 = robots[first], robots[second]
            pushed = Mover(reach_box.point, min(table[1], r1.speed), arrival[first])
            helper = Mover(r2.position, r2.speed, r2.ready_at)
            joint = min(table[2], r1.speed, r2.speed)
            plan = box_push(world, pushed, helper, reach_goal.point, joint)
            if plan.uses_team and plan.team_finish_time < en_route:
                en_route, en_plan, en_pair = plan.team_finish_time, plan, (first, second)

    if best is None and en_plan is None:
        raise UnreachableError("no team of robots can reach the box and push it to the goal")
    sizes = ", ".join(
        f"{k}: {v:.6g} s" if math.isfinite(v) else f"{k}: cannot" for k, v in finish_by_size.items()
    )
    if en_plan is not None and en_pair is not None and (best is None or en_route < best[0]):
        assert en_plan.meet is not None
        meet = en_plan.meet
        first, second = en_pair
        paths = (walk[first] + meet.path_a[1:], meet.path_b)
        reason = (
            f"a pair meeting en route finishes at {en_route:.6g} s, before any team gathered at the "
            f"box (best finish by team size: {sizes})"
        )
        return TeamPushPlan(
            members=en_pair,
            finish_time=en_route,
            start_time=meet.time,
            push_speed=min(table[2], robots[first].speed, robots[second].speed),
            en_route=True,
            box_route=en_plan.box_route,
            paths=paths,
            finish_by_size=finish_by_size,
            en_route_finish=en_route,
            reason=reason,
            pair_plan=en_plan,
        )
    assert best is not None
    value, team, speed = best
    smaller = [k for k in finish_by_size if k < len(team)]
    why = f"team of {len(team)} finishes first at {value:.6g} s (best finish by team size: {sizes}"
    if math.isfinite(en_route):
        why += f"; en-route pair: {en_route:.6g} s"
    why += ")"
    if smaller and all(not math.isfinite(finish_by_size[k]) for k in smaller):
        why += f"; fewer than {len(team)} robots cannot move the box"
    return TeamPushPlan(
        members=team,
        finish_time=value,
        start_time=max(arrival[i] for i in team),
        push_speed=speed,
        en_route=False,
        box_route=tuple(route),
        paths=tuple(walk[i] for i in team),
        finish_by_size=finish_by_size,
        en_route_finish=en_route,
        reason=why,
    )


def _best_team(
    arrival: list[float], own: list[float], k: int, table_speed: float, length: float
) -> tuple[float, tuple[int, ...], float]:
    """Best team of exactly k gathered at the box: (finish s, members, push speed m/s).

    For each candidate slowest speed sigma (every robot's own speed), the k earliest arrivals
    among robots at least that fast; exact because the finish depends only on the team's latest
    arrival and slowest speed.
    """
    n = len(arrival)
    if k > n or table_speed <= 0:
        return math.inf, (), 0.0
    best: tuple[float, tuple[int, ...], float] = (math.inf, (), 0.0)
    for sigma in sorted(set(own)):
        eligible = sorted((i for i in range(n) if own[i] >= sigma), key=lambda i: (arrival[i], i))
        if len(eligible) < k:
            break
        team = tuple(sorted(eligible[:k]))
        speed = min(table_speed, min(own[i] for i in team))
        start = max(arrival[i] for i in team)
        value = start + (length / speed if length > 0 else 0.0)
        if value < best[0]:
            best = (value, team, speed)
    return best


def _check_table(speeds: Mapping[int, float]) -> dict[int, float]:
    if not isinstance(speeds, Mapping) or not speeds:
        raise GeometryError(f"speeds must be a non-empty mapping team size -> m/s, got {speeds!r}")
    out: dict[int, float] = {}
    for key, value in speeds.items():
        if isinstance(key, bool) or not isinstance(key, int) or key < 1:
            raise GeometryError(f"speeds: team sizes must be integers >= 1, got {key!r}")
        out[key] = check_speed(value, f"speeds[{key}]", allow_zero=True)
    return dict(sorted(out.items()))


__all__ = ["TeamPushPlan", "team_push"]
