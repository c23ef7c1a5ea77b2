"""A robot's schedule built by committing tasks one at a time at their best place."""

from __future__ import annotations

from collections.abc import Sequence

from agents.routes import Geometry
from agents.schedule import Schedule, Task, single_job
from launch_scripts.scenario.schema import Scenario


def committed(
    scenario: Scenario, geometry: Geometry, robot: int, tasks: Sequence[Task], held: Sequence[int]
) -> Schedule:
    """Robot ``robot`` of ``scenario`` with ``tasks[k]`` for each ``k`` of ``held`` committed in
    that order, each at its best place under ``makespan`` at 0 s."""
    spec = scenario.robots[robot]
    schedule = Schedule(
        geometry=geometry, speed=spec.speed, origin_position=(spec.position[0], spec.position[1])
    )
    for k in held:
        job = single_job(tasks[k], spec.id, 0.0)
        assert job is not None
        schedule.commit(schedule.best_insertion(job, "makespan", 0.0))
    return schedule
