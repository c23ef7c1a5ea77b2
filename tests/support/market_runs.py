"""Simulator runs for market tests: generated visit-only worlds, and a run that delivers
same-time messages in a seeded random order."""

from __future__ import annotations

import heapq
import random
from typing import Any

from auctioneer.results import results_document
from launch_scripts.drive.build import build_machines
from launch_scripts.drive.kernel import MESSAGE
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop, SimResult, _Entry
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario, scenario_from_dict


def visit_only(seed: int, robots: int, tasks: int, **market: Any) -> Scenario:
    """A generated world with every task turned into a visit at a box or goal."""
    base = generate_scenario(seed, robots, tasks)
    points = []
    for t in base.tasks:
        points += [t.location] if t.kind == "visit" else ([t.box, t.goal] if t.kind == "push" else [])
    spec = {
        "name": f"visits-s{seed}",
        "seed": seed,
        "world": base.world_spec.model_dump(),
        "robots": [r.model_dump(exclude_none=True) for r in base.robots],
        "tasks": [
            {"id": f"v{i}", "kind": "visit", "location": list(p), "service_time": 0.5 * (i % 3)}
            for i, p in enumerate(points[:tasks])
        ],
        "market": {**base.market.model_dump(), **market},
    }
    return scenario_from_dict(spec, source="<test>")


def run_shuffled(scenario: Scenario, shuffle: int | None = None) -> SimResult:
    """:func:`launch_scripts.drive.sim.simulate`, optionally delivering same-time messages in a
    seeded random order (timers still come after every message due at their time)."""
    built = build_machines(scenario)
    auctioneer = built.auctioneer
    loop = EventLoop({AUCTIONEER_ID: auctioneer, **built.robots})
    if shuffle is not None:
        rng = random.Random(shuffle)
        original = loop._push

        def push(time: float, priority: int, payload: Any) -> None:
            if priority != MESSAGE:
                original(time, priority, payload)
                return
            loop._seq += 1
            # a random rank, then the push order: the queue's ``seq`` must stay unique
            rank = (rng.randrange(1 << 30) << 32) | loop._seq
            heapq.heappush(loop._queue, _Entry(time, priority, rank, payload))

        loop._push = push  # type: ignore[method-assign]
    for robot in scenario.robots:
        if robot.fail_at is not None:
            loop.schedule_peer(robot.id, robot.fail_at, lost=True)
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    finished = loop.run(until=lambda: bool(auctioneer.finished), horizon=scenario.sim.horizon)
    return SimResult(
        results=results_document(auctioneer.results(), scenario=scenario.name, seed=scenario.seed).to_json(),
        log=tuple(loop.log),
        finished=finished,
        end_time=loop.now,
        stats=loop.stats,
    )
