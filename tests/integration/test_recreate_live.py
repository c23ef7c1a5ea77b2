"""A recreation between real robot processes over zenoh: the compound move of 3 x 5 mixed seed
103 (a push given to one robot so that the other pair meets at once) is made as in the
simulator, and every task ends with exactly one team."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.handles import SwarmHandle

pytestmark = pytest.mark.integration


@pytest.mark.timeout(240)
def test_the_compound_move_is_made_between_processes(
    meetmarket_dir: Path, start_swarm: Callable[..., SwarmHandle]
) -> None:
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.generate import generate_scenario
    from launch_scripts.scenario.schema import load_scenario

    path = meetmarket_dir / "compound.toml"
    scenario = generate_scenario(103, 3, 5, obstacles=13).with_market(recreate=True, bid_window=0.25)
    path.write_text(scenario.to_toml())
    live = start_swarm(path, hold_limit=180).results(timeout=200)
    sim = simulate(load_scenario(path)).results

    assert all(t["status"] == "done" and t["team"] for t in live["tasks"])
    teams = {t["id"]: sorted(t["team"]) for t in live["tasks"]}
    assert teams == {t["id"]: sorted(t["team"]) for t in sim["tasks"]}
    assert teams["b4"] == ["r2"] and teams["b3"] == ["r1", "r3"]  # the compound move
    # the same moves; their acks reach the auctioneer from several processes, in any order
    moves = sorted((t["task"], t["from"], t["to"]) for t in live["trades"])
    assert moves == sorted((t["task"], t["from"], t["to"]) for t in sim["trades"])
    assert live["makespan"] == pytest.approx(sim["makespan"], abs=1e-6)
    assert live["makespan"] < 26.0  # 34.95 s without it
