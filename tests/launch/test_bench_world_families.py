"""The held-out world families of ``python -m launch_scripts.bench.market --family``: each makes
valid scenarios of the benchmark's sizes, deterministically, and changes what it says it changes."""

from __future__ import annotations

import math
import statistics

import pytest
from shapely.geometry import Point, Polygon

from launch_scripts.bench import market as bench_market
from launch_scripts.bench.world_families import FAMILIES, family_scenario
from protocol.messages import VisitTask


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_every_family_makes_the_same_valid_scenario_for_the_same_seed(family: str) -> None:
    a = family_scenario(family, 7, 3, 5, mix="mixed", obstacles=13)
    b = family_scenario(family, 7, 3, 5, mix="mixed", obstacles=13)
    assert a.to_toml() == b.to_toml()
    assert len(a.robots) == 3 and len(a.tasks) == 5
    other = family_scenario(family, 8, 3, 5, mix="mixed", obstacles=13)
    assert other.to_toml() != a.to_toml()


def _side(family: str) -> float:
    scenario = family_scenario(family, 1, 3, 8, mix="visit", obstacles=13)
    xmin, _, xmax, _ = scenario.world_spec.bounds
    return xmax - xmin


def test_families_change_what_they_say() -> None:
    assert _side("tiny") == pytest.approx(5.0) and _side("huge") == pytest.approx(200.0)
    assert _side("dense") < _side("default") < _side("sparse")
    uneven = [
        r.speed
        for s in range(5)
        for r in family_scenario("uneven", s, 10, 5, mix="visit", obstacles=13).robots
    ]
    assert max(uneven) / min(uneven) > 4
    together = family_scenario("together", 1, 10, 5, mix="visit", obstacles=13)
    spots = [r.position for r in together.robots]
    assert max(math.dist(p, q) for p in spots for q in spots) < 8.0  # within about 1 m of one point
    corners = family_scenario("corners", 1, 3, 8, mix="visit", obstacles=13)
    obstacles = [Polygon(o) for o in corners.world_spec.obstacles]
    clearance = corners.world_spec.clearance
    places = [t.location for t in corners.protocol_tasks() if isinstance(t, VisitTask)]
    # each place is nearest to an obstacle's corner, just outside the clearance
    gaps = [min(o.exterior.distance(Point(p)) for o in obstacles) for p in places]
    corner_gaps = [min(math.dist(p, v) for o in obstacles for v in o.exterior.coords) for p in places]
    assert statistics.median(gaps) > clearance
    assert statistics.median(corner_gaps) == pytest.approx(statistics.median(gaps), abs=1e-6)
    assert statistics.median(corner_gaps) < 2 * clearance + 0.05
    maze = family_scenario("maze", 1, 3, 8, mix="visit", obstacles=13)
    assert all(len(o) == 4 for o in maze.world_spec.obstacles)


def test_the_benchmark_runs_a_family_and_labels_its_row(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench_market.main(["--quick", "--sizes", "2x4-visit", "--family", "maze", "--markdown"]) == 0
    out = capsys.readouterr().out
    assert "| 2x4 visit-only, maze |" in out
