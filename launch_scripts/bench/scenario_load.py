"""Benchmark: how long a scenario file takes to load (read, parse, validate, build the world, check
every point), at the largest accepted size and for the pathological files that are refused.

    python -m launch_scripts.bench.scenario_load [--repeat 3] [--seed 3]

Rows: the bundled warehouse (the baseline), a generated scenario of the largest accepted size
(``launch_scripts.scenario.limits``: 200 robots, 1000 tasks, 1000 obstacle vertices), a 50 MB
file with 1.1 million tasks and a 1 KB file nested 500 deep (both refused).  Medians of
``--repeat`` loads, and the ratio to the warehouse in the same run.  Not a test: nothing here
asserts on time.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from launch_scripts.scenario import limits
from launch_scripts.scenario.schema import (
    ScenarioError,
    bundled_scenario_path,
    load_scenario,
    scenario_from_dict,
)
from launch_scripts.scenario.worldgen import random_free_points, random_world
from meetpoint import World


def largest_scenario_text(seed: int) -> str:
    """A valid scenario at every count limit: robots, tasks (half visits, half pushes), vertices."""
    spec = random_world(limits.MAX_VERTICES, seed=seed, kinds=("rect", "triangle"), gap=1.0, cell=5.5)
    clearance = 0.2
    world = World(obstacles=spec.obstacles, bounds=spec.bounds, clearance=clearance)
    rng = np.random.default_rng(seed)
    wanted = limits.MAX_ROBOTS + 2 * limits.MAX_TASKS
    candidates = random_free_points(spec, 2 * wanted, rng, margin=0.6)
    points = [[float(x), float(y)] for x, y in candidates if world.is_free((x, y))][:wanted]
    robots = [{"id": f"r{i}", "position": points.pop(), "speed": 1.0} for i in range(limits.MAX_ROBOTS)]
    tasks: list[dict[str, object]] = []
    for i in range(limits.MAX_TASKS):
        if i % 2:
            tasks.append({"id": f"v{i}", "kind": "visit", "location": points.pop()})
        else:
            box, goal = points.pop(), points.pop()
            tasks.append(
                {
                    "id": f"b{i}",
                    "kind": "push",
                    "box": box,
                    "goal": goal,
                    "solo_speed": 0.3,
                    "joint_speed": 0.8,
                }
            )
    data = {
        "name": "largest",
        "world": {
            "bounds": list(spec.bounds),
            "clearance": clearance,
            "obstacles": [[list(p) for p in o] for o in spec.obstacles],
        },
        "robots": robots,
        "tasks": tasks,
    }
    return scenario_from_dict(data).to_toml()


def huge_text() -> str:
    head = bundled_scenario_path("small").read_text().split("[[tasks]]")[0]
    task = '[[tasks]]\nid = "v{}"\nkind = "visit"\nlocation = [8, 1]\n'
    return head + "".join(task.format(i) for i in range(1_100_000))


def timed_load(path: Path, repeat: int) -> tuple[float, str]:
    times = []
    outcome = ""
    for _ in range(repeat):
        start = time.perf_counter()
        try:
            scenario = load_scenario(path)
            outcome = f"loaded: {len(scenario.robots)} robots, {len(scenario.tasks)} tasks"
        except ScenarioError as exc:
            outcome = f"refused: {exc.reason}"
        times.append(time.perf_counter() - start)
    return statistics.median(times), outcome


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = {
            "warehouse (baseline)": bundled_scenario_path("warehouse"),
            "largest accepted": folder / "largest.toml",
            "50 MB, 1.1 M tasks": folder / "huge.toml",
            "1 KB nested 500 deep": folder / "nested.toml",
        }
        files["largest accepted"].write_text(largest_scenario_text(args.seed))
        files["50 MB, 1.1 M tasks"].write_text(huge_text())
        files["1 KB nested 500 deep"].write_text('name = "n"\nx = ' + "[" * 500 + "]" * 500 + "\n")
        rows = [(name, path.stat().st_size, *timed_load(path, args.repeat)) for name, path in files.items()]
    base = rows[0][2]
    print(f"{'file':<24} {'bytes':>11} {'median s':>9} {'x baseline':>10}  outcome")
    for name, size, seconds, outcome in rows:
        print(f"{name:<24} {size:>11} {seconds:>9.3f} {seconds / base:>10.2f}  {outcome}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
