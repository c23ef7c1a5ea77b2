"""An iterated local search over offline plans: a stronger upper bound where branch and bound stops.

The branch and bound of :func:`launch_scripts.evaluation.offline.exhaustive_optimum` explores
plans in order of finish time and, on 4 robots x 8 push-heavy tasks, stops at its node limit
long before it has seen the plans that differ from its first ones in their early steps.  This
search starts from given plans (a market's, the branch and bound's) and moves through the same
physical model (:class:`~launch_scripts.evaluation.offline.TaskTimer`: pairs priced by the
robots' own :func:`agents.pricing.quote_pair`).

A plan is a sequence of (task, team); each step starts as soon as its team is free, in order
(:func:`decode`).  The local search takes the first neighbour that lowers (makespan, total
time), lexicographically, until none does; its neighbours are every **team change** (a task
given to any other team that may do it: a robot alone, another pair), every **relocation** (one
step moved to another position) and every **team swap** (two tasks trade teams).  Once it stops,
a **kick** of two to four random such moves at once starts it again (Lourenço, Martin and
Stützle, "Iterated local search", 2003): the walk goes on from the kicked plan's local optimum
when that is no longer than the current one (and, rarely, when it is), so it leaves the plateaus
of the makespan objective.  A budget of evaluated plans bounds it; with the same seed it visits
the same plans (deterministic).  It is an upper bound on the optimum, never a proof.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Iterator, Sequence

from launch_scripts.evaluation.offline import OfflinePlan, Step, TaskTimer, _apply, initial_avails
from launch_scripts.scenario.schema import Scenario

Plan = tuple[tuple[str, tuple[str, ...]], ...]
"""A plan to decode: (task id, team) in order."""

Value = tuple[float, float]
"""(makespan, total time), s: compared lexicographically."""

_EPS = 1e-9
_WORSE_ACCEPTED = 0.05
"""How often the walk goes on from a kicked plan longer than the current one."""


def decode(scenario: Scenario, timer: TaskTimer, plan: Plan) -> tuple[Value, tuple[Step, ...]] | None:
    """The plan's steps, each started as soon as its team is free, and its (makespan, total
    time) in s; ``None`` if some team cannot do its task."""
    index = {r: i for i, r in enumerate(scenario.robot_ids)}
    avails = initial_avails(scenario)
    steps: list[Step] = []
    for task_id, team in plan:
        at = [avails[index[r]] for r in team]
        if len(team) == 1:
            step = timer.single(task_id, team[0], at[0])
        elif len(team) == 2:
            step = timer.pair(task_id, team[0], team[1], at[0], at[1])
        else:
            step = timer.team(task_id, tuple(team), tuple(at))
        if step is None:
            return None
        avails = _apply(step, index, avails)
        steps.append(step)
    finishes = [s.finish_time for s in steps]
    return (max(finishes, default=0.0), math.fsum(finishes)), tuple(steps)


def teams_for(scenario: Scenario, timer: TaskTimer) -> dict[str, list[tuple[str, ...]]]:
    """Per task, every team of a size it allows (sorted robot ids, in a fixed order)."""
    robots = sorted(scenario.robot_ids)
    out: dict[str, list[tuple[str, ...]]] = {}
    for task_id, task in timer.tasks.items():
        out[task_id] = [
            team for size in sorted(task.team_sizes()) for team in itertools.combinations(robots, size)
        ]
    return out


def moves(plan: Plan, teams: dict[str, list[tuple[str, ...]]]) -> Iterator[Plan]:
    """Every team change, relocation and team swap of ``plan`` (some may repeat it)."""
    n = len(plan)
    for k, (task_id, team) in enumerate(plan):
        for other in teams[task_id]:
            if set(other) != set(team):
                yield (*plan[:k], (task_id, other), *plan[k + 1 :])
    for k in range(n):
        rest = plan[:k] + plan[k + 1 :]
        for j in range(n):
            if j != k:
                yield (*rest[:j], plan[k], *rest[j:])
    for k, j in itertools.combinations(range(n), 2):
        (a, ta), (b, tb) = plan[k], plan[j]
        if set(ta) != set(tb) and tb in teams[a] and ta in teams[b]:
            swapped = list(plan)
            swapped[k], swapped[j] = (a, tb), (b, ta)
            yield tuple(swapped)


class _Search:
    """The walk's state: the budget left, the best plan found."""

    def __init__(self, scenario: Scenario, timer: TaskTimer, evaluations: int) -> None:
        self.scenario, self.timer, self.left = scenario, timer, evaluations
        self.teams = teams_for(scenario, timer)
        self.best: tuple[Value, tuple[Step, ...]] | None = None
        self.best_at = (0, 0)
        """(plans decoded, pairs and singles priced) when the best was found: what it cost."""
        self.evaluations = evaluations

    def value(self, plan: Plan) -> Value | None:
        """The plan's value (``None``: infeasible, or the budget is spent); keeps the best."""
        if self.left <= 0:
            return None
        self.left -= 1
        found = decode(self.scenario, self.timer, plan)
        if found is None:
            return None
        if self.best is None or found[0] < self.best[0]:
            self.best = found
            self.best_at = (self.evaluations - self.left, self.timer.calls)
        return found[0]

    def descend(self, plan: Plan, value: Value) -> tuple[Plan, Value]:
        """First-improvement local search from ``plan`` until no move lowers its value."""
        improved = True
        while improved and self.left > 0:
            improved = False
            for neighbour in moves(plan, self.teams):
                found = self.value(neighbour)
                if found is not None and found < value:
                    plan, value, improved = neighbour, found, True
                    break
        return plan, value

    def kick(self, plan: Plan, rng: random.Random) -> Plan:
        """Two to four random team changes, relocations or team swaps at once."""
        out = list(plan)
        for _ in range(rng.randint(2, 4)):
            kind = rng.random()
            k = rng.randrange(len(out))
            if kind < 0.4:
                out[k] = (out[k][0], rng.choice(self.teams[out[k][0]]))
            elif kind < 0.7:
                out.insert(rng.randrange(len(out)), out.pop(k))
            else:
                j = rng.randrange(len(out))
                (a, ta), (b, tb) = out[k], out[j]
                if tb in self.teams[a] and ta in self.teams[b]:
                    out[k], out[j] = (a, tb), (b, ta)
        return tuple(out)


def iterated_local_search(
    scenario: Scenario,
    starts: Sequence[Plan],
    *,
    timer: TaskTimer | None = None,
    evaluations: int = 20_000,
    seed: int = 0,
) -> OfflinePlan:
    """The best plan an iterated local search finds from ``starts`` (each a complete plan),
    within ``evaluations`` decoded plans; the walk goes on from the best start.  ``exact`` is
    always False: this is an upper bound on the optimum."""
    timer = timer or TaskTimer(scenario)
    search = _Search(scenario, timer, evaluations)
    valued = [(v, s) for s in starts if (v := search.value(tuple(s))) is not None]
    if not valued:
        return OfflinePlan(method="local search", objective="makespan", steps=(), exact=False)
    value, plan = min(valued)
    plan, value = search.descend(plan, value)
    rng = random.Random(seed)
    kicks = 0
    while search.left > 0 and len(plan) > 1:
        kicks += 1
        trial = search.kick(plan, rng)
        start = search.value(trial)
        if start is None:
            continue
        trial, found = search.descend(trial, start)
        if found[0] <= value[0] + _EPS or rng.random() < _WORSE_ACCEPTED:
            plan, value = trial, found
    assert search.best is not None
    return OfflinePlan(
        method="local search",
        objective="makespan",
        steps=search.best[1],
        exact=False,
        stats={
            "evaluations": evaluations - search.left,
            "kicks": kicks,
            "pricings": timer.calls,
            "best_at_evaluation": search.best_at[0],
            "best_at_pricings": search.best_at[1],
        },
    )
