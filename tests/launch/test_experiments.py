"""Experiments: the generator, the greedy baseline and the exhaustive optimum.

The optimum is checked against a brute force written here: every assignment of tasks to a
robot or a pair, every order of every robot's list, each plan simulated step by step (deadlocked
orders skipped).  Both time a step with the same :class:`~launch_scripts.evaluation.offline.TaskTimer`
(the robots' own pricing), so the test is about the search: its bounds, its pruning and its
one-order-per-plan generation.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.evaluation.experiments import run_instance, summarise
from launch_scripts.evaluation.offline import (
    Avail,
    TaskTimer,
    exhaustive_optimum,
    greedy_nearest,
    initial_avails,
)
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import PushSpec, Scenario, load_scenario, scenario_from_dict
from protocol.messages import VisitTask


def _brute_force(scenario: Scenario, objective: str, timer: TaskTimer) -> float:
    robots = list(scenario.robot_ids)
    tasks = [t.id for t in scenario.tasks]
    choices: list[list[tuple[str, ...]]] = []
    for task_id in tasks:
        teams: list[tuple[str, ...]] = [(r,) for r in robots]
        if not isinstance(timer.tasks[task_id], VisitTask):
            teams += list(itertools.combinations(robots, 2))
        choices.append(teams)
    best = math.inf
    for assignment in itertools.product(*choices):
        lists = {r: [t for t, team in zip(tasks, assignment, strict=True) if r in team] for r in robots}
        for orders in itertools.product(*(itertools.permutations(lists[r]) for r in robots)):
            value = _evaluate(
                scenario,
                objective,
                timer,
                dict(zip(tasks, assignment, strict=True)),
                dict(zip(robots, orders, strict=True)),
            )
            best = min(best, value)
    return best


def _evaluate(
    scenario: Scenario,
    objective: str,
    timer: TaskTimer,
    team_of: dict[str, tuple[str, ...]],
    order: dict[str, Sequence[str]],
) -> float:
    avail: dict[str, Avail] = dict(zip(scenario.robot_ids, initial_avails(scenario), strict=True))
    queue = {r: list(o) for r, o in order.items()}
    finishes: list[float] = []
    while any(queue.values()):
        ready = [t for t, team in team_of.items() if all(queue[r] and queue[r][0] == t for r in team)]
        if not ready:
            return math.inf  # deadlock: two robots wait for each other
        for t in ready:
            team = team_of[t]
            if len(team) == 1:
                step = timer.single(t, team[0], avail[team[0]])
            else:
                step = timer.pair(t, team[0], team[1], avail[team[0]], avail[team[1]])
            if step is None:
                return math.inf
            for r, end in zip(step.team, step.ends, strict=True):
                avail[r] = end
            for r in team:
                queue[r].pop(0)
            finishes.append(step.finish_time)
    return max(finishes, default=0.0) if objective == "makespan" else math.fsum(finishes)


# (robots, tasks, seed, push_heavy): rendezvous, heavy boxes, visits; and slow solo boxes where
# the search must choose between pushing alone and with a helper.
TINY = [(2, 4, 0, False), (2, 4, 3, False), (3, 3, 1, False), (3, 3, 4, False), (2, 4, 1, True)]


@pytest.mark.parametrize(("robots", "tasks", "seed", "push_heavy"), TINY)
@pytest.mark.parametrize("objective", ["makespan", "total-time"])
def test_exhaustive_optimum_equals_brute_force(
    robots: int, tasks: int, seed: int, push_heavy: bool, objective: str
) -> None:
    scenario = generate_scenario(seed, robots, tasks, push_heavy=push_heavy)
    timer = TaskTimer(scenario)
    plan = exhaustive_optimum(scenario, objective, timer=timer)  # type: ignore[arg-type]
    assert plan.exact and not plan.failed
    oracle = _brute_force(scenario, objective, timer)
    assert plan.value() == pytest.approx(oracle, rel=1e-9, abs=1e-9)
    # The plan it returns is a real plan: re-simulated, it has the value it claims.
    team_of = {s.task_id: s.team for s in plan.steps}
    order = {r: [s.task_id for s in plan.steps if r in s.team] for r in scenario.robot_ids}
    assert _evaluate(scenario, objective, TaskTimer(scenario), team_of, order) == pytest.approx(
        plan.value(), rel=1e-9
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_optimum_is_no_worse_than_any_method(seed: int) -> None:
    runs = run_instance(seed, 3, 4)
    for objective in ("makespan", "total-time"):
        mine = [r for r in runs if r.objective == objective]
        optimum = next(r for r in mine if r.method == "optimum")
        assert optimum.exact and optimum.complete
        metric = "makespan" if objective == "makespan" else "total_time"
        for r in mine:
            if r.complete:
                assert getattr(optimum, metric) <= getattr(r, metric) + 1e-6, (r, optimum)
    summary = summarise(runs)
    assert summary["makespan"]["methods"]["optimum"]["makespan_ratio_median"] == 1.0


def test_greedy_gives_each_task_to_the_nearest_robot() -> None:
    scenario = scenario_from_dict(
        {
            "name": "greedy",
            "world": {"bounds": [0, 0, 10, 10]},
            "robots": [
                {"id": "a", "position": [1, 1], "speed": 1.0},
                {"id": "b", "position": [9, 9], "speed": 5.0},
            ],
            "tasks": [
                {"id": "v1", "kind": "visit", "location": [2, 2]},
                {"id": "v2", "kind": "visit", "location": [8, 8]},
                {"id": "m1", "kind": "rendezvous"},
            ],
        }
    )
    plan = greedy_nearest(scenario)
    teams = {s.task_id: s.team for s in plan.steps}
    assert teams["v1"] == ("a",) and teams["v2"] == ("b",)
    assert sorted(teams["m1"]) == ["a", "b"]
    assert not plan.failed


def test_generator_is_deterministic_and_push_heavy_needs_no_pairs() -> None:
    a = generate_scenario(5, 3, 6)
    b = generate_scenario(5, 3, 6)
    assert a.to_toml() == b.to_toml()
    assert generate_scenario(6, 3, 6).to_toml() != a.to_toml()
    heavy = generate_scenario(5, 4, 8, push_heavy=True)
    pushes = [t for t in heavy.tasks if isinstance(t, PushSpec)]
    assert len(pushes) >= 4
    assert all(t.solo_speed > 0 for t in pushes)
    assert {t.kind for t in heavy.tasks} <= {"push", "visit"}


def test_experiment_cli_writes_table_json_plot_and_scenarios(tmp_path: Path, capsys: Any) -> None:
    from launch_scripts.cli import main

    code = main(
        [
            "experiment",
            "--seeds",
            "2",
            "--robots",
            "2",
            "--tasks",
            "3",
            "--objective",
            "makespan",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    for method in ("market-seq", "market-comb", "single-only", "greedy", "optimum"):
        assert method in printed
    data = json.loads((tmp_path / "experiment.json").read_text())
    assert {r["method"] for r in data["runs"]} == {
        "market-seq",
        "market-comb",
        "single-only",
        "greedy",
        "optimum",
    }
    assert (tmp_path / "experiment.png").read_bytes()[:4] == b"\x89PNG"
    saved = sorted((tmp_path / "scenarios").glob("*.toml"))
    assert len(saved) == 2
    again = load_scenario(saved[0])
    assert again.to_toml() == generate_scenario(again.seed, 2, 3).to_toml()


def test_experiment_cli_rejects_bad_counts(tmp_path: Path) -> None:
    from launch_scripts.cli import main

    assert main(["experiment", "--seeds", "0", "--out", str(tmp_path)]) == 2


@functools.cache
def _runs(with_optimum: bool) -> list[Any]:
    """Two small instances, run once per test module (the figure tests only read them)."""
    from launch_scripts.evaluation.experiments import run_instance

    runs = []
    for seed in (0, 1):
        runs += run_instance(
            seed,
            2,
            3,
            push_heavy=False,
            objectives=("makespan",),
            with_optimum=with_optimum,
            node_limit=100_000,
        )
    return runs


def _panels(fig: Any) -> dict[str, Any]:
    return {ax.get_title(): ax for ax in fig.axes}


def test_without_an_optimum_the_figure_shows_each_methods_makespan_and_total_time_per_instance() -> None:
    import matplotlib.pyplot as plt

    from launch_scripts.evaluation.experiments import summary_figure

    runs = _runs(with_optimum=False)
    fig = summary_figure(runs, "t")
    try:
        panels = _panels(fig)
        finished = {(r.method, r.seed) for r in runs if r.complete}
        both = any(("market-seq", s) in finished and ("single-only", s) in finished for s in (0, 1))
        assert set(panels) == {
            "makespan per instance (makespan)",
            "total time per instance (makespan)",
            *(["team bids / single-only"] if both else []),
        }
        for ax in fig.axes:  # no empty chart, no placeholder text
            assert ax.patches or ax.lines or ax.collections, ax.get_title()
            assert not ax.texts, ax.get_title()
        for metric in ("makespan", "total_time"):
            ax = panels[f"{metric.replace('_', ' ')} per instance (makespan)"]
            heights = sorted(round(p.get_height(), 9) for p in ax.patches)
            expected = sorted(round(getattr(r, metric), 9) for r in runs if r.complete)
            assert heights == expected and heights
            labels = {t.get_text() for t in ax.get_legend().get_texts()}
            assert {"market-seq", "market-comb", "single-only", "greedy"} <= labels
            assert [t.get_text() for t in ax.get_xticklabels()] == ["seed 0", "seed 1"]
    finally:
        plt.close(fig)


def test_with_an_optimum_the_figure_shows_ratios_to_it() -> None:
    import matplotlib.pyplot as plt

    from launch_scripts.evaluation.experiments import summary_figure

    fig = summary_figure(_runs(with_optimum=True), "t")
    try:
        assert "makespan / optimum (makespan)" in _panels(fig)
        assert not any(ax.texts for ax in fig.axes)
    finally:
        plt.close(fig)


def test_no_figure_is_written_when_nothing_finished(tmp_path: Path) -> None:
    import dataclasses

    from launch_scripts.evaluation.experiments import plot_summary

    unfinished = [dataclasses.replace(r, done=0) for r in _runs(with_optimum=False)]
    assert plot_summary(unfinished, "t", tmp_path / "x.png") is None
    assert not (tmp_path / "x.png").exists()


def test_experiment_cli_without_optimum_writes_a_figure_with_data(tmp_path: Path) -> None:
    from launch_scripts.cli import main

    args = [
        "experiment",
        "--seeds",
        "2",
        "--robots",
        "2",
        "--tasks",
        "3",
        "--no-optimum",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    assert (tmp_path / "experiment.png").read_bytes()[:4] == b"\x89PNG"
