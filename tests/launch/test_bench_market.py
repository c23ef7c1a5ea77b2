"""The market benchmark's pieces: the visit-only generator, the geodesic matrix, the OR-Tools
routing reference (against the exact optimum) and a smoke run of ``bench_market --quick``.

The geodesic matrix is checked against the brute-force oracle (tests/oracle.py never imports
meetpoint); the routing reference against :func:`launch_scripts.evaluation.offline.exhaustive_optimum`,
which is itself checked against a brute force in test_experiments.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from launch_scripts.bench import market as bench_market
from launch_scripts.evaluation.offline import exhaustive_optimum
from launch_scripts.evaluation.ortools_reference import (
    ReferenceError,
    geodesic_matrix,
    plan_visits,
    route_times,
)
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import scenario_from_dict
from protocol.messages import VisitTask
from tests.support.oracle import Oracle


def test_visit_only_mix_has_only_visits_and_leaves_the_other_mixes_alone() -> None:
    scenario = generate_scenario(4, 3, 12, visit_only=True)
    assert all(isinstance(t, VisitTask) for t in scenario.protocol_tasks())
    assert scenario.name == "gen-visit-s4"
    # The other mixes keep their seeded streams: visit_only=False is the old generator.
    mixed = generate_scenario(4, 3, 12)
    assert {t.kind for t in mixed.tasks} > {"visit"}
    assert mixed.name == "gen-mixed-s4"
    with pytest.raises(ValueError, match="push_heavy and visit_only"):
        generate_scenario(4, 3, 12, visit_only=True, push_heavy=True)


@pytest.mark.parametrize("seed", [0, 1])
def test_geodesic_matrix_matches_the_oracle(seed: int) -> None:
    scenario = generate_scenario(seed, 3, 9, visit_only=True, obstacles=6)
    points = [tuple(r.position) for r in scenario.robots]
    points += [t.location for t in scenario.protocol_tasks() if isinstance(t, VisitTask)]
    got = geodesic_matrix(scenario.world, points)
    spec = scenario.world_spec
    oracle = Oracle(spec.obstacles, spec.bounds, spec.clearance)
    want = oracle.geodesic(points, points)
    assert got.shape == (len(points), len(points))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # Some pair must go round an obstacle, or the test would only check straight lines.
    straight = np.hypot(*(np.asarray(points)[:, None, :] - np.asarray(points)[None, :, :]).T)
    assert (got > straight.T + 1e-6).any()


def _line_scenario() -> object:
    return scenario_from_dict(
        {
            "name": "line",
            "world": {"bounds": [0, 0, 10, 10], "clearance": 0.0, "obstacles": []},
            "robots": [
                {"id": "r1", "position": [1, 1], "speed": 2.0},
                {"id": "r2", "position": [9, 9], "speed": 1.0},
            ],
            "tasks": [
                {"id": "a", "kind": "visit", "location": [5, 1], "service_time": 1.0},
                {"id": "b", "kind": "visit", "location": [5, 4], "service_time": 0.0},
                {"id": "c", "kind": "visit", "location": [9, 5], "service_time": 2.0},
            ],
        },
        source="<test>",
    )


def test_route_times_walks_then_serves() -> None:
    scenario = _line_scenario()
    makespan, total = route_times(scenario, {"r1": ["a", "b"], "r2": ["c"]})  # type: ignore[arg-type]
    # r1: 4 m at 2 m/s + 1 s = 3 s, then 3 m at 2 m/s = 4.5 s; r2: 4 m at 1 m/s + 2 s = 6 s.
    assert makespan == pytest.approx(6.0)
    assert total == pytest.approx(3.0 + 4.5 + 6.0)


def test_reference_refuses_what_it_cannot_plan() -> None:
    mixed = generate_scenario(0, 3, 5)
    with pytest.raises(ReferenceError, match="visit tasks only"):
        plan_visits(mixed, time_limit=0.1)
    with pytest.raises(ReferenceError, match="time_limit"):
        plan_visits(_line_scenario(), time_limit=0.0)  # type: ignore[arg-type]


def test_a_starting_plan_must_hold_every_visit_once() -> None:
    scenario = _line_scenario()
    for plan, what in [
        ({"r1": ["a", "b"], "r3": ["c"]}, "robot 'r3'"),
        ({"r1": ["a", "b"]}, "does not hold 'c' exactly once"),
        ({"r1": ["a", "b", "a"], "r2": ["c"]}, "does not hold 'a' exactly once"),
        ({"r1": ["a", "b", "x"], "r2": ["c"]}, "unknown visit 'x'"),
    ]:
        with pytest.raises(ReferenceError, match=what):
            plan_visits(scenario, time_limit=0.1, start_from=plan)  # type: ignore[arg-type]


def test_a_visit_only_market_run_keeps_its_routes_in_the_order_it_did_them() -> None:
    # timed independently of the market (walk, then serve), the routes give its makespan
    size = bench_market.QUICK_SIZES["2x4-visit"]
    run = bench_market.run_market(size, 3, "makespan", True)
    assert sorted(t for route in run.routes.values() for t in route) == sorted(
        t.id for t in bench_market.make_scenario(size, 3).tasks
    )
    makespan, _ = route_times(bench_market.make_scenario(size, 3), run.routes)
    assert makespan == pytest.approx(run.makespan, abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_ortools_started_from_a_plan_is_never_worse_than_it(seed: int) -> None:
    pytest.importorskip("ortools", reason="the routing reference needs the bench extra")
    scenario = generate_scenario(seed, 3, 6, visit_only=True, obstacles=8)
    ids = [t.id for t in scenario.tasks]
    poor = {scenario.robots[0].id: ids}  # one robot does everything
    plan = plan_visits(scenario, time_limit=0.5, start_from=poor)
    assert sorted(t for route in plan.routes.values() for t in route) == sorted(ids)
    assert plan.makespan <= route_times(scenario, poor)[0] + 5e-3  # millisecond rounding
    assert plan.makespan >= exhaustive_optimum(scenario, "makespan").makespan - 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ortools_reference_finds_the_exact_optimum_on_tiny_instances(seed: int) -> None:
    pytest.importorskip("ortools", reason="the routing reference needs the bench extra")
    scenario = generate_scenario(seed, 3, 6, visit_only=True, obstacles=8)
    best = exhaustive_optimum(scenario, "makespan")
    assert best.exact
    plan = plan_visits(scenario, time_limit=0.5)
    assert sorted(t for route in plan.routes.values() for t in route) == sorted(t.id for t in scenario.tasks)
    assert plan.makespan == pytest.approx(route_times(scenario, plan.routes)[0])
    # No plan beats the optimum; the solver's millisecond rounding may cost it a few ms.
    assert plan.makespan >= best.makespan - 1e-9
    assert plan.makespan <= best.makespan + 5e-3


def test_quick_benchmark_prints_one_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench_market.main(["--quick", "--markdown"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("| ")]
    assert lines[0].startswith("| size | reference |")
    rows = {line.split(" | ")[0][2:]: line.split(" | ") for line in lines[1:]}
    assert set(rows) == {"2x3 mixed", "2x4 visit-only"}
    mixed = rows["2x3 mixed"]
    assert mixed[1] == "optimum"
    # The market never beats the exact optimum on the same instance.
    median, worst = (float(x.rstrip("x")) for x in mixed[3].split(", "))
    assert 1.0 - 1e-9 <= median <= worst


def test_market_ratio_against_the_optimum_is_at_least_one() -> None:
    size = bench_market.QUICK_SIZES["2x3-mixed"]
    outcome = bench_market.measure(size, 1, ortools_seconds=0.5, budget=None, have_ortools=False)
    assert outcome.market is not None and outcome.ref_makespan is not None
    assert outcome.market.makespan >= outcome.ref_makespan - 1e-9
    assert outcome.market_total is not None and outcome.ref_total is not None
    assert outcome.market_total.total_time >= outcome.ref_total - 1e-9
    assert outcome.market.messages > 0
    row = bench_market.table_row(size, [outcome])
    assert row[0] == "2x3 mixed" and row[bench_market.HEADERS.index("done")] == f"{outcome.market.done}/3"
