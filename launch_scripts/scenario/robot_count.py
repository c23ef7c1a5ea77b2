"""A scenario resized to a given number of robots (``meetmarket run --robots N``, the benchmarks)."""

from __future__ import annotations

import dataclasses
import math
import random
import tomllib

from launch_scripts.scenario import limits
from launch_scripts.scenario.schema import RobotSpec, Scenario, scenario_from_dict


def scenario_with_robot_count(scenario: Scenario, count: int) -> Scenario:
    """``scenario`` with exactly ``count`` robots: its first ``count``, or more added.

    Added robots get ids ``r<k>`` not used yet, the speeds of the scenario's robots in turn, and
    positions drawn (seeded by the scenario's seed, so every process draws the same) in free
    space, reachable from the first robot, at least ``4 × clearance`` (and 0.5 m) from every
    other robot.  ``ValueError`` if ``count < 1`` or no such positions can be found, a
    :class:`~launch_scripts.scenario.schema.ScenarioError` if the resized scenario is not valid
    (a task no team of the robots left can do).
    """
    if count < 1:
        raise ValueError(f"--robots must be at least 1, got {count}")
    if count > limits.MAX_ROBOTS:
        raise ValueError(f"--robots must be at most {limits.MAX_ROBOTS}, got {count}")
    robots = list(scenario.robots[:count])
    if len(robots) == len(scenario.robots) and count == len(robots):
        return scenario
    world = scenario.world
    xmin, ymin, xmax, ymax = scenario.world_spec.bounds
    spacing = max(4.0 * scenario.world_spec.clearance, 0.5)
    anchor = scenario.robots[0].position
    rng = random.Random(f"meetmarket-robots-{scenario.seed}")
    taken = {r.id for r in scenario.robots}
    speeds = [r.speed for r in scenario.robots]
    serial = 1
    attempts = 0
    while len(robots) < count:
        attempts += 1
        if attempts > 200 * count:
            raise ValueError(f"cannot place {count} robots in {scenario.source}: free space is too crowded")
        point = (round(rng.uniform(xmin, xmax), 3), round(rng.uniform(ymin, ymax), 3))
        if any(math.dist(point, r.position) < spacing for r in robots):
            continue
        if not world.is_free(point) or not math.isfinite(world.distance(anchor, point)):
            continue
        while f"r{serial}" in taken:
            serial += 1
        taken.add(f"r{serial}")
        speed = speeds[(len(robots)) % len(speeds)]
        robots.append(RobotSpec(id=f"r{serial}", position=point, speed=speed))
    resized = dataclasses.replace(scenario, robots=tuple(robots))
    # Checked as a file is: fewer robots may leave a task no team can do (ScenarioError, naming
    # the file and the option, rather than a child process refusing a derived temporary file).
    scenario_from_dict(tomllib.loads(resized.to_toml()), source=f"{scenario.source} with --robots {count}")
    return resized
