"""Seeded random scenarios for the experiments.

A generated scenario is a world from :func:`launch_scripts.scenario.worldgen.random_world` (disjoint
rectangles and triangles, a gap apart, so free space stays connected), robots and tasks at random
free points.  Same arguments -> the same scenario on every machine (``numpy.random.default_rng``).

Two task mixes:

- ``mixed``: visits, box pushes (a third of them too heavy for one robot) and rendezvous;
- ``push_heavy``: mostly box pushes, every box movable by one robot but slowly (0.2-0.35 m/s
  alone, 0.7-0.9 m/s with a helper), plus a few visits.  No task needs two robots, so the market
  without team bids can finish every task and the two are compared on the same work;
- ``visit_only``: visits only (a routing problem, what offline vehicle-routing solvers know).

With ``coalition`` the last task of the mix becomes one that needs three robots.
:func:`released_over_time` releases some tasks of a scenario later (the dynamic case).
"""

from __future__ import annotations

import dataclasses
import math
import random

import numpy as np

from launch_scripts.scenario.schema import Scenario, ScenarioError, scenario_from_dict
from launch_scripts.scenario.worldgen import random_free_points, random_world

CLEARANCE = 0.25
"""Robot radius (m) in generated worlds."""

_GAP = 1.0  # m between obstacles: > 2 x clearance, so free space never falls apart
_CELL = 5.5  # m of world side per obstacle
_MIN_PUSH = 2.5  # m: boxes start at least this far from their goals


def generate_scenario(
    seed: int,
    robots: int = 3,
    tasks: int = 5,
    *,
    push_heavy: bool = False,
    obstacles: int = 3,
    objective: str = "makespan",
    clearing: str = "sequential",
    team_bids: bool = True,
    visit_only: bool = False,
    coalition: bool = False,
) -> Scenario:
    """A random scenario with ``robots`` robots and ``tasks`` tasks, validated like a file.

    ``obstacles`` is the number of obstacles; the world's side grows with its square root.
    ``coalition``: the last task needs three robots (a three-robot gathering for an even seed, a
    box only three can move for an odd one); the other tasks are drawn as without it.
    """
    if coalition and robots < 3:
        raise ValueError(f"a three-robot task needs at least 3 robots, got {robots=}")
    if robots < 1 or tasks < 1:
        raise ValueError(f"need at least one robot and one task, got {robots=}, {tasks=}")
    if push_heavy and visit_only:
        raise ValueError("push_heavy and visit_only are two different task mixes: pick one")
    mix = "visit" if visit_only else "push" if push_heavy else "mixed"
    for attempt in range(20):
        data = _scenario_data(
            seed, attempt, robots, tasks, mix, obstacles, objective, clearing, team_bids, coalition
        )
        try:
            return scenario_from_dict(data, source=f"<generated seed={seed}>")
        except ScenarioError:  # pragma: no cover - a point that meetpoint finds blocked
            continue
    raise RuntimeError(f"could not generate a valid scenario for seed {seed}")


def _scenario_data(
    seed: int,
    attempt: int,
    n_robots: int,
    n_tasks: int,
    mix: str,
    n_obstacles: int,
    objective: str,
    clearing: str,
    team_bids: bool,
    coalition: bool = False,
) -> dict[str, object]:
    push_heavy = mix == "push"
    # The visit-only mix gets its own stream; the other two keep the seeds they always had.
    key = [seed, attempt, n_robots, n_tasks, int(push_heavy)] + ([2] if mix == "visit" else [])
    rng = np.random.default_rng(key)
    world_seed = int(rng.integers(0, 2**31 - 1))
    vertices = max(3, 4 * n_obstacles)
    spec = random_world(vertices, seed=world_seed, kinds=("rect", "triangle"), gap=_GAP, cell=_CELL)
    margin = CLEARANCE + 0.25

    def points(count: int) -> list[list[float]]:
        return [[round(x, 3), round(y, 3)] for x, y in random_free_points(spec, count, rng, margin=margin)]

    robot_points = points(n_robots)
    robots = [
        {"id": f"r{i + 1}", "position": p, "speed": round(float(rng.uniform(0.9, 1.2)), 3)}
        for i, p in enumerate(robot_points)
    ]
    kinds = task_kinds(rng, n_tasks, n_robots, mix)
    tasks: list[dict[str, object]] = []
    for i, kind in enumerate(kinds):
        if kind == "visit":
            (loc,) = points(1)
            service = round(float(rng.choice([0.0, 0.5, 1.0, 2.0])), 3)
            tasks.append({"id": f"v{i + 1}", "kind": "visit", "location": loc, "service_time": service})
        elif kind == "push":
            box, goal = points(2)
            while math.dist(box, goal) < _MIN_PUSH:
                box, goal = points(2)
            heavy = not push_heavy and n_robots >= 2 and rng.random() < 1 / 3
            solo = 0.0 if heavy else round(float(rng.uniform(0.2, 0.35)), 3)
            tasks.append(
                {
                    "id": f"b{i + 1}",
                    "kind": "push",
                    "box": box,
                    "goal": goal,
                    "solo_speed": solo,
                    "joint_speed": round(float(rng.uniform(0.7, 0.9)), 3),
                }
            )
        else:
            tasks.append({"id": f"m{i + 1}", "kind": "rendezvous"})
    if coalition:  # drawn after the others, so they stay what they are without it
        n = len(tasks)
        if seed % 2 == 0:
            tasks[-1] = {"id": f"g{n}", "kind": "gather", "team_size": 3}
        else:
            box, goal = points(2)
            while math.dist(box, goal) < _MIN_PUSH:
                box, goal = points(2)
            speed = round(float(rng.uniform(0.6, 0.8)), 3)
            tasks[-1] = {"id": f"h{n}", "kind": "push", "box": box, "goal": goal, "speeds": {"3": speed}}
    return {
        "name": f"gen-{mix}{'-team' if coalition else ''}-s{seed}",
        "seed": seed,
        "world": {
            "bounds": list(spec.bounds),
            "clearance": CLEARANCE,
            "obstacles": [[list(p) for p in poly] for poly in spec.obstacles],
        },
        "robots": robots,
        "tasks": tasks,
        "market": {"objective": objective, "clearing": clearing, "team_bids": team_bids},
    }


def task_kinds(rng: np.random.Generator, n_tasks: int, n_robots: int, mix: str) -> list[str]:
    """The kinds (``visit``, ``push``, ``rendezvous``) of ``n_tasks`` tasks of ``mix``, drawn from ``rng``."""
    if mix == "visit":
        return ["visit"] * n_tasks
    if mix == "push":
        weights = {"push": 0.8, "visit": 0.2, "rendezvous": 0.0}
    elif n_robots < 2:
        weights = {"push": 0.5, "visit": 0.5, "rendezvous": 0.0}
    else:
        weights = {"push": 0.4, "visit": 0.4, "rendezvous": 0.2}
    names = [k for k, w in weights.items() if w > 0]
    probs = np.array([weights[k] for k in names])
    return [str(k) for k in rng.choice(names, size=n_tasks, p=probs / probs.sum())]


def released_over_time(
    scenario: Scenario, seed: int, share: float = 0.35, window: tuple[float, float] = (2.0, 20.0)
) -> Scenario:
    """``scenario`` with about ``share`` of its tasks released at a seeded time (market s,
    uniform in ``window``, rounded to 0.1 s) instead of at the start: the dynamic case, where a
    plan improved now can be the worse start for a task released later."""
    rng = random.Random(1000 + seed)
    tasks = tuple(
        task.model_copy(update={"release_at": round(rng.uniform(*window), 1)})
        if rng.random() < share
        else task
        for task in scenario.tasks
    )
    return dataclasses.replace(scenario, tasks=tasks)
