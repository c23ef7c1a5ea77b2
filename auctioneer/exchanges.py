"""Exchanges of a recreation's plan: the neighbours a local search over its placements replays.

A recreation's plan is a sequence of placements, each a task and the team that does it,
appended in order to its members' schedules.  Its rollouts and detours re-decide every step
after a discrepancy by SSI's cheapest next bid, which on two pairs' chains puts back the
choice that made the plan long.  An exchange changes one or two placements and keeps every
other one as it was, in its order:

- **team swap**: two tasks trade their teams (a push goes to the other pair's chain and the
  other pair's push comes back);
- **re-pairing**: two pair tasks with four distinct robots are done by the two other pairings
  of those robots (r1 + r2 / r3 + r4 -> r1 + r3 / r2 + r4 or r1 + r4 / r2 + r3), either task
  with either pair;
- **team change**: one task done by another team that bid for it (a member replaced, a pair
  broken up, a single task given a partner);
- **reorder**: one task placed earlier or later in the sequence, so its team does it before or
  after another task one of its members does.

The wide neighbourhood (``wide``: tried once the four above find nothing better) adds:

- **member swap**: two tasks of different teams trade one member each (a push's robot does the
  other task's visit and that task's robot joins the push: a push and a visit swapped between
  two robots; for two singles it is the team swap, for two pairs a re-pairing);
- **segment swap**: two robots trade their parts of a stretch of consecutive placements (each
  task of it done by one of them goes to the other: from some step on, two pairs re-formed for
  every push, or two robots' tails of work exchanged);
- **relocation**: one task given to another team that bid for it *and* placed at another
  position (a push moved into the other pair's chain where it fits there, not where it was).

A **relabelling** (:func:`relabellings`) is not a neighbour but a kick: the same plan with its
tail (from some step on) handed to other robots, each robot's part of it done by another robot
(a permutation of the robots applied to every team of the tail: every pair of the tail
re-formed, each chain given to other robots).  It is usually worse than the plan, and a local
search that goes on from it reaches local optima the plan's own neighbourhood does not.

This module is pure and sees only task ids and robot ids: the bids that price a replayed plan
come from the robots (:class:`auctioneer.recreate.Recreation`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping, Sequence

Step = tuple[str, tuple[str, ...]]
"""A placement: a task id and its team (sorted robot ids)."""
Script = tuple[Step, ...]
"""A whole plan: the placements in order."""


def routes(script: Script) -> frozenset[tuple[str, tuple[str, ...]]]:
    """For each robot, its tasks in the order ``script`` places them: two scripts with the
    same routes leave every schedule the same (a robot appends its placements in order)."""
    mine: dict[str, list[str]] = {}
    for task, team in script:
        for robot in team:
            mine.setdefault(robot, []).append(task)
    return frozenset((robot, tuple(tasks)) for robot, tasks in mine.items())


def _moves(plan: Script, teams: Mapping[str, Sequence[tuple[str, ...]]], wide: bool) -> Iterator[Script]:
    """Every exchange of ``plan`` (some may leave it as it was, or repeat another); the last three
    kinds of the module docstring only if ``wide``."""
    n = len(plan)
    for i in range(n):
        for j in range(i + 1, n):
            (a, ta), (b, tb) = plan[i], plan[j]
            if ta != tb:  # team swap
                yield _with(plan, {i: (a, tb), j: (b, ta)})
            if len(ta) == 2 and len(tb) == 2 and not set(ta) & set(tb):  # re-pairing
                (p, q), (r, s) = ta, tb
                for one, two in (((p, r), (q, s)), ((p, s), (q, r))):
                    x, y = tuple(sorted(one)), tuple(sorted(two))
                    yield _with(plan, {i: (a, x), j: (b, y)})
                    yield _with(plan, {i: (a, y), j: (b, x)})
    for i, (task, team) in enumerate(plan):  # team change
        for other in teams.get(task, ()):
            if other != team:
                yield _with(plan, {i: (task, other)})
    for i in range(n):  # reorder: one placement moved to another position
        for j in range(n):
            if i != j:
                rest = plan[:i] + plan[i + 1 :]
                yield (*rest[:j], plan[i], *rest[j:])
    if not wide:
        return
    for i in range(n):  # member swap: one robot of each of two teams trades places
        for j in range(i + 1, n):
            (a, ta), (b, tb) = plan[i], plan[j]
            for u in ta:
                for w in tb:
                    if u not in tb and w not in ta:
                        yield _with(plan, {i: (a, _swapped(ta, u, w)), j: (b, _swapped(tb, w, u))})
    robots = sorted({r for _, team in plan for r in team})
    for i in range(n):  # segment swap: two robots trade their parts of a stretch of the plan
        for j in range(i + 1, n + 1):
            for u, w in itertools.combinations(robots, 2):
                yield _with(plan, {k: (plan[k][0], _traded(plan[k][1], u, w)) for k in range(i, j)})
    for i, (task, team) in enumerate(plan):  # relocation: another team at another position
        rest = plan[:i] + plan[i + 1 :]
        for other in teams.get(task, ()):
            if other != team:
                for j in range(n):
                    if j != i:
                        yield (*rest[:j], (task, other), *rest[j:])


def _swapped(team: tuple[str, ...], out: str, into: str) -> tuple[str, ...]:
    """``team`` with robot ``out`` replaced by ``into`` (sorted)."""
    return tuple(sorted(into if r == out else r for r in team))


def _traded(team: tuple[str, ...], u: str, w: str) -> tuple[str, ...]:
    """``team`` with robots ``u`` and ``w`` exchanged (sorted; the same if it has both or neither)."""
    return tuple(sorted(w if r == u else u if r == w else r for r in team))


def _with(plan: Script, changes: Mapping[int, Step]) -> Script:
    return tuple(changes.get(k, step) for k, step in enumerate(plan))


def relabellings(plan: Script, start: int, limit: int) -> list[Script]:
    """At most ``limit`` relabellings of ``plan`` from step ``start`` on: the robots of the
    tail permuted (every permutation but the identity, in lexicographic order of the sorted
    robot ids), each changing some robot's route, each once up to equal routes (a permutation
    that swaps the two members of every pair of the tail changes nothing)."""
    robots = sorted({r for _, team in plan[start:] for r in team})
    seen = {routes(plan)}
    found: list[Script] = []
    for image in itertools.permutations(robots):
        if len(found) >= limit:
            break
        rename = dict(zip(robots, image, strict=True))
        tail = tuple((task, tuple(sorted(rename[r] for r in team))) for task, team in plan[start:])
        script = (*plan[:start], *tail)
        key = routes(script)
        if key not in seen:
            seen.add(key)
            found.append(script)
    return found


def neighbours(
    plan: Script, teams: Mapping[str, Sequence[tuple[str, ...]]], *, wide: bool = False
) -> list[tuple[int, Script]]:
    """The exchanges of ``plan`` that change some robot's route, each once, with the first
    position they change; the latest first change first (a replay re-prices only the steps
    from there on), then in the order of the list in the module docstring.  ``teams``: per
    task, the teams that may do it (sorted robot ids, in a fixed order).  ``wide``: with the
    member swaps, segment swaps and relocations too (many more neighbours, the first four kinds
    among them)."""
    own = routes(plan)
    seen = {own}
    found: list[tuple[int, int, Script]] = []
    for rank, script in enumerate(_moves(plan, teams, wide)):
        key = routes(script)
        if key in seen:
            continue
        seen.add(key)
        first = next(k for k, (old, new) in enumerate(zip(plan, script, strict=True)) if old != new)
        found.append((-first, rank, script))
    found.sort()
    return [(-neg, script) for neg, _, script in found]
