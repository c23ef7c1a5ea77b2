"""Which few held tasks to recreate together once no trade helps: a task and the block it displaces.

A trade moves one task per robot (a move, a swap, a chain of them, :mod:`auctioneer.chains`).
Where the better plan moves a *block* of consecutive tasks — the makespan robot ``M`` gives
task ``t`` to a robot ``N`` that, to take it where it fits, must give up the next few tasks of
its route to a third robot — none of those quotes prices the change: ``N``'s value with ``t``
and without one task is not its value without two or three.  A recreation does price it
(:mod:`auctioneer.recreate`: the robots price on their schedules without the released tasks,
then with the ones placed so far), but over every held task it re-places everything from
empty schedules, where SSI's myopia loses what the plan had right, and it is limited to small
markets.

A *string ruin* releases only ``t`` and the block of ``N``'s route it displaces, and recreates
those through the market as a recreation does, every other task staying where it is (ruin
and recreate with string removals: Christiaens and Vanden Berghe, "Slack induction by string
removals for vehicle routing problems", Transportation Science 54 (2020)).  The candidates
come from the last trade round's quotes only: ``M``'s tasks with the largest release saving
first; for each, the other robots, those with an insert quote for it below the makespan
cheapest first, then the rest least loaded first; for each of those, up to :data:`MAX_BLOCK`
tasks of its route from where its quote puts ``t`` (its route's tail without a quote; its
awards' start times give the order).  A ruin is made only if its recreation improves the
team objective by more than the threshold, by the robots' own prices, as every recreation.

Each ruin is a recreation (several calls to every robot), so above a size the market tries them
only on a plan that leaves robots idle for a large part of the makespan (:func:`leaves_idle`):
where every robot works until near the makespan (the benchmark's own worlds), a block moved
anywhere lands on a robot with no room for it and the ruins find nothing for their cost; a
plan that leaves robots nearly idle while others finish late (walls with few doorways: the
nearest robot to a task behind a wall is not the one that should take it) is where they pay.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from protocol.messages import TradePrice

MAX_BLOCK = 6
"""Tasks of the other robot's route released with the makespan robot's task, at most."""


IDLE_SHARE = 5
"""A plan leaves part of the fleet idle (:func:`leaves_idle`) when one robot in this many is."""


def leaves_idle(values: Mapping[str, float], fraction: float) -> bool:
    """Whether a fifth of the robots (:data:`IDLE_SHARE`), and at least two, have values (s)
    below ``fraction`` of the highest: robots free for more than ``1 - fraction`` of the
    makespan (``fraction`` 0: never).  One such robot is often one that starts far from the
    work, and in a large fleet a few are (the benchmark's 50 x 500 plans leave about one robot
    in ten so); a fifth of the fleet is a plan that leaves part of it out."""
    if not values:
        return False
    top = max(values.values())
    idle = sum(1 for v in values.values() if v < fraction * top)
    return idle >= max(2, -(-len(values) // IDLE_SHARE))


def string_ruins(
    values: Mapping[str, float],
    release: Mapping[tuple[str, str], float],
    insert: Mapping[tuple[str, str], TradePrice],
    routes: Mapping[str, Sequence[tuple[float, str]]],
    baseline: float,
    limit: int,
) -> list[tuple[str, ...]]:
    """At most ``limit`` sets of held tasks to recreate (each sorted), the most promising first.

    ``values``: robot -> its value now (s); ``release``: (robot, task) -> its value without the
    task; ``insert``: (robot, task) -> its quote with the task (read only below the makespan,
    the quotes every round has, capped or not); ``routes``: robot -> its tradable
    tasks as (planned start s, task), in route order.  Only under ``makespan`` (the caller's
    check): the makespan robot is the one with the highest value, ties to the smaller id; if
    finished work (``baseline``) sets the makespan, nothing lowers it and there is none.
    """
    if not values or limit <= 0:
        return []
    top = min(values, key=lambda r: (-values[r], r))
    if values[top] <= baseline or not routes.get(top):
        return []  # finished work, or work no trade may move, sets the makespan
    own = [t for _, t in routes[top] if (top, t) in release]
    own.sort(key=lambda t: (release[(top, t)], t))  # the largest saving first
    wanted = set(own)
    quoted: dict[str, dict[str, TradePrice]] = {}
    # only quotes below the makespan: a capped round (``trade_caps``) leaves out only quotes
    # above it, so the ruins are the same with or without caps
    for (robot, t), price in insert.items():
        if t in wanted and robot != top and robot in values and price.value < values[top]:
            quoted.setdefault(t, {})[robot] = price
    others = [r for r in values if r != top and routes.get(r)]
    found: list[tuple[str, ...]] = []
    seen: set[tuple[str, ...]] = set()
    for task_id in own:
        prices = quoted.get(task_id, {})
        # quoted robots cheapest first, then the others (quotes left out above a cap) least
        # loaded first: a robot that takes the task only by giving up its own work quotes high
        order = sorted(
            others,
            key=lambda r: (r not in prices, prices[r].value if r in prices else values[r], r),
        )
        for robot in order:
            route = [t for _, t in routes[robot]]
            quote = prices.get(robot)
            at = (
                len(route)
                if quote is None
                else sum(1 for start, _ in routes[robot] if start < quote.start_time)
            )
            first = max(0, min(at, len(route) - MAX_BLOCK))
            ruin = tuple(sorted((task_id, *route[first : first + MAX_BLOCK])))
            if ruin in seen:
                continue
            seen.add(ruin)
            found.append(ruin)
            if len(found) >= limit:
                return found
    return found
