"""Teams of three or more robots: which partners, and the team's bid.

A robot that invited peers for a task whose kind takes teams of ``k >= 3`` (a ``gather``, a push
only a team can move) assembles, from the peers that consented, the best team it can lead:

- **a fixed meeting point** (a heavy box: the team gathers at the box, then pushes at the speed
  of its size): the team finishes at ``max_r a_r + D(box, goal) / v_k`` with ``a_r`` each
  member's arrival at the box, so the inviter plus the ``k - 1`` earliest arrivals is exactly
  the best team of size ``k`` (any other choice has a later last arrival);
- **a meeting point that depends on the team** (a gathering anywhere, or in a region): every
  ``(k - 1)``-subset of the consenting peers is priced with :func:`meetpoint.gather` when there
  are at most :data:`EXACT_SUBSETS` of them (exact among the consenting peers); beyond that, the
  heuristic keeps the ``k - 1`` peers whose straight-line pair estimate with the inviter is
  earliest (``KindPricing.partner_estimate``) and prices that one team.

The price is the team's finish time, as for a pair (:mod:`agents.pricing`): the task is appended
after every member's committed work, so it delays none of their tasks.  Units: metres, seconds.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

from agents.kinds import pricing_for
from agents.pricing import Availability, NoBid, Quote
from agents.routes import Geometry
from agents.schedule import Task
from meetpoint import GeometryError
from protocol.messages import PlanSummary

EXACT_SUBSETS = 20
"""The most partner subsets priced exactly per team size; more fall back to the heuristic."""


def coalition_sizes(task: Task) -> tuple[int, ...]:
    """The team sizes of three or more ``task`` allows, smallest first."""
    return tuple(sorted(k for k in task.team_sizes() if k >= 3))


def quote_team(geo: Geometry, task: Task, members: tuple[Availability, ...]) -> Quote:
    """The bid of ``members`` (plan order, three or more) for ``task``; raises :class:`NoBid`."""
    if len({m.robot for m in members}) != len(members):
        raise NoBid(f"a team names a robot twice: {[m.robot for m in members]}")
    if len(members) not in task.team_sizes():
        raise NoBid(f"task {task.id!r} ({task.kind}) does not take a team of {len(members)}")
    try:
        legs = pricing_for(task.kind).coalition_legs(geo, task, members)
    except GeometryError as exc:
        raise NoBid(f"task {task.id!r}: no team plan: {exc}") from None
    finish = max(leg.finish_time for _, leg in legs)
    lead = legs[0][1].job
    plan = PlanSummary(
        robots=tuple(robot for robot, _ in legs),
        start_time=min(leg.start_time for _, leg in legs),
        finish_time=finish,
        meet_point=lead.meet_point,
        meet_time=lead.meet_time,
    )
    return Quote(task_id=task.id, price=finish, finish_time=finish, plan=plan, legs=legs)


def best_team(
    geo: Geometry, task: Task, me: Availability, partners: Mapping[str, Availability], size: int
) -> Quote:
    """The best team of ``size`` led by ``me`` from the consenting ``partners`` (module
    docstring says how it is chosen); raises :class:`NoBid` when none can be priced."""
    if len(partners) < size - 1:
        raise NoBid(
            f"task {task.id!r}: {len(partners)} partner(s) consented, a team of {size} needs {size - 1}"
        )
    hook = pricing_for(task.kind)
    place = hook.meeting_place(task)
    peers = sorted(partners.values(), key=lambda a: a.robot)
    if place is not None:
        reachable: list[tuple[float, Availability]] = []
        for peer in peers:
            try:
                reachable.append((peer.ready_at + geo.distance(peer.position, place) / peer.speed, peer))
            except GeometryError:
                continue
        reachable.sort(key=lambda item: (item[0], item[1].robot))
        teams: list[tuple[Availability, ...]] = [tuple(p for _, p in reachable[: size - 1])]
    elif math.comb(len(peers), size - 1) <= EXACT_SUBSETS:
        teams = list(itertools.combinations(peers, size - 1))
    else:
        ranked = sorted(peers, key=lambda p: (hook.partner_estimate(task, me, p), p.robot))
        teams = [tuple(ranked[: size - 1])]
    best: Quote | None = None
    reasons: list[str] = []
    for others in teams:
        if len(others) < size - 1:
            reasons.append(f"only {len(others)} consenting partner(s) can reach the meeting")
            continue
        try:
            quote = quote_team(geo, task, (me, *others))
        except NoBid as exc:
            reasons.append(str(exc))
            continue
        if best is None or quote.price < best.price - 1e-9:
            best = quote
    if best is None:
        raise NoBid(f"task {task.id!r}: no team of {size} ({'; '.join(reasons)})")
    return best
