"""Line shifts: work moved a block at a time along a line of neighbouring robots, then priced.

Where walls with few doorways split the world (a row of corridors), the market's plan can leave
the robots at one end nearly idle while the makespan robot works far from its start: the
nearest robot to a task behind a wall is not the one that should take it.  The better plan moves
work *along the line*: the makespan robot ``R0`` gives a few tasks to its neighbour ``R1``, which
gives a few of its own to ``R2``, ..., down to an idle robot ``Rk``.  No trade prices this: each
link alone raises the sum and only the whole line lowers the makespan, and every link moves
several tasks (a chain of :mod:`auctioneer.chains` moves one per link).  A recreation of the
tasks involved does not find it either: placing task by task at the cheapest robot (SSI) gives
each link's tasks back to the robot they came from, since under ``(makespan, sum)`` a robot
below the makespan is cheapest for its own work.

So a line shift is a recreation (:class:`auctioneer.recreate.Recreation`) *seeded* with the
shifted plan: its script places each block with the next robot of the line, a replay the
robots price step by step (``CallForBids.wanted``, no new frame), and its exchanges go on from
that plan; it is made only if the robots' prices say the team objective improves by more than
the threshold, as every recreation.  The auctioneer never sees the world, so the line comes
from the standing trade quotes: ``N`` is ``R``'s neighbour by how little ``N``'s insert quote for
``R``'s task adds to ``N``'s value, the cheapest such task of ``R``'s route (the robots the makespan
robot's tasks have no quote from are no neighbours: a line needs every link priced).  From the
makespan robot, Dijkstra's search over the links (a link costs the least value ``N``'s quotes
add for a task of ``R``), which extends no path past :data:`MAX_LINE` robots, gives one line to
each robot the plan leaves nearly idle (:func:`auctioneer.string_ruins.leaves_idle`'s
fraction); each link's block is the tasks of ``R`` that ``N``'s quotes add least for, in
:data:`BLOCKS` sizes.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Mapping, Sequence

from auctioneer.exchanges import Script
from protocol.messages import TradePrice

MAX_LINE = 5
"""Robots in one line at most (four links)."""

BLOCKS = (2, 4)
"""How many tasks each link moves, one line shift per size (fewer where a robot has fewer)."""


def line_shifts(
    values: Mapping[str, float],
    insert: Mapping[tuple[str, str], TradePrice],
    routes: Mapping[str, Sequence[tuple[float, str]]],
    baseline: float,
    fraction: float,
    limit: int,
) -> list[Script]:
    """At most ``limit`` seeded plans (each a script: (task, (robot,)) per task moved, the far
    end's placements first), the cheapest lines first.

    ``values``: robot -> its value now (s); ``insert``: (robot, task) -> its insert quote for a
    task another robot holds; ``routes``: robot -> its tradable tasks as (planned start s,
    task), in route order; ``fraction``: a robot whose value is below this fraction of the
    makespan is idle, a line's end (0: none).  Only under ``makespan`` (the caller's check): the
    makespan robot is the one with the highest value, ties to the smaller id; if finished work
    (``baseline``) sets the makespan, nothing lowers it and there is none."""
    if not values or limit <= 0 or fraction <= 0.0:
        return []
    top = min(values, key=lambda r: (-values[r], r))
    makespan = values[top]
    if makespan <= baseline or not routes.get(top):
        return []
    idle = {r for r, v in values.items() if v < fraction * makespan}
    # link R -> N: what N's quotes add to its value for each of R's tasks, cheapest first
    added: dict[tuple[str, str], list[tuple[float, str]]] = {}
    for (robot, task_id), price in insert.items():
        if robot in values:
            added.setdefault((robot, task_id), []).append((price.value - values[robot], task_id))
    links: dict[str, dict[str, list[tuple[float, str]]]] = {}
    for holder, route in routes.items():
        for _, task_id in route:
            for robot in values:
                quoted = added.get((robot, task_id))
                if robot != holder and quoted is not None:
                    links.setdefault(holder, {}).setdefault(robot, []).extend(quoted)
    for found in links.values():
        for costs in found.values():
            costs.sort()
    # the cheapest line from the makespan robot to each idle robot (Dijkstra, at most MAX_LINE
    # robots; ties by the robot ids along the path, so the same quotes give the same lines)
    best: dict[str, tuple[float, tuple[str, ...]]] = {}
    heap: list[tuple[float, tuple[str, ...]]] = [(0.0, (top,))]
    while heap:
        cost, path = heapq.heappop(heap)
        here = path[-1]
        if here in best:
            continue
        best[here] = (cost, path)
        if len(path) >= MAX_LINE or (here in idle and here != top):
            continue
        for robot, costs in sorted(links.get(here, {}).items()):
            if robot not in best and robot not in path and routes.get(here):
                heapq.heappush(heap, (cost + max(0.0, costs[0][0]), (*path, robot)))
    ends = sorted((best[r] for r in idle if r in best and r != top), key=lambda cp: (cp[0], cp[1]))
    found_scripts: list[Script] = []
    seen: set[Script] = set()
    for _, path in ends:
        for size in BLOCKS:
            script = _shift(path, size, links, routes)
            if script and script not in seen:
                seen.add(script)
                found_scripts.append(script)
                if len(found_scripts) >= limit:
                    return found_scripts
    return found_scripts


def _shift(
    path: tuple[str, ...],
    size: int,
    links: Mapping[str, Mapping[str, Sequence[tuple[float, str]]]],
    routes: Mapping[str, Sequence[tuple[float, str]]],
) -> Script:
    """The script moving ``size`` tasks along each link of ``path`` (the ones the next robot's
    quotes add least for), the far end's placements first; ``()`` if a link has no task."""
    steps: list[tuple[str, tuple[str, ...]]] = []
    for giver, taker in itertools.pairwise(path):
        own = {t for _, t in routes.get(giver, ())}
        block: list[str] = []
        for _, task_id in links[giver][taker]:
            if task_id in own and task_id not in block:
                block.append(task_id)
            if len(block) >= size:
                break
        if not block:
            return ()
        steps[:0] = [(task_id, (taker,)) for task_id in block]
    return tuple(steps)
