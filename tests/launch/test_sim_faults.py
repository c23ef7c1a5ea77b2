"""The simulator under injected faults: every task is still done exactly once.

With frames dropped, duplicated and delayed (``simulate(scenario, faults)``, seeded), receipted
delivery re-sends what was lost and the gates refuse the copies, so the market sees every frame
once: the outcome of every task is the clean run's, nothing is handed to a machine twice, and no
task is ever held by two teams (``tests/support/delivery_check``, read from the event log).
"""

from __future__ import annotations

import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from launch_scripts.drive.faults import FaultPlan, parse_faults
from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.evaluation.results import validate_results
from launch_scripts.scenario.schema import bundled_scenario_path, bundled_scenarios, load_scenario
from tests.support.delivery_check import sim_log_problems
from tests.support.sim_check import route_problems


@cache
def clean(name: str) -> SimResult:
    return simulate(load_scenario(bundled_scenario_path(name)))


def outcomes(result: SimResult) -> dict[str, str]:
    return {t["id"]: t["status"] for t in result.results["tasks"]}


def check(name: str, plan: FaultPlan) -> SimResult:
    scenario = load_scenario(bundled_scenario_path(name))
    faulty = simulate(scenario, plan)
    assert faulty.finished
    assert outcomes(faulty) == outcomes(clean(name)), plan
    assert sim_log_problems(faulty.log, faulty.results) == [], plan
    assert route_problems(scenario, faulty.results) == []
    validate_results(faulty.results)
    assert faulty.delivery is not None and faulty.delivery["abandoned"] == 0
    return faulty


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10**6),
    drop=st.floats(0.0, 0.3),
    duplicate=st.floats(0.0, 0.3),
    delay=st.floats(0.0, 0.3),
)
# a partner's consent delayed past the inviter's pair floor: the round waits for it
@example(seed=1067, drop=0.1875, duplicate=0.0, delay=0.1875)
def test_every_task_is_done_exactly_once_under_faults(
    seed: int, drop: float, duplicate: float, delay: float
) -> None:
    check("small", FaultPlan(drop=drop, duplicate=duplicate, delay=delay, delay_bound=0.2, seed=seed))


@pytest.mark.parametrize("name", bundled_scenarios())
def test_every_bundled_scenario_survives_ten_percent_drops_and_duplicates(name: str) -> None:
    faulty = check(name, parse_faults("drop=0.1,duplicate=0.1,delay=0.05:200ms,seed=7"))
    assert faulty.delivery is not None
    assert faulty.delivery["dropped"] > 0 and faulty.delivery["resent"] > 0
    assert faulty.delivery["duplicates"] > 0
    # copies are not attacks: the market's refusals do not count them
    assert "duplicate" not in faulty.results["refusals"] and "replayed" not in faulty.results["refusals"]


def test_copies_alone_change_nothing_the_market_sees() -> None:
    """Duplicated frames are refused by the gates and only confirmed again: the machines are
    handed the clean run's frames in the clean run's order, so the allocation is the clean one."""
    faulty = check("warehouse", parse_faults("duplicate=0.3,seed=5"))
    for field in ("tasks", "robots", "makespan", "total_time"):
        assert faulty.results[field] == clean("warehouse").results[field]


def test_the_same_seed_gives_a_byte_identical_log_and_another_seed_another() -> None:
    scenario = load_scenario(bundled_scenario_path("small"))
    plan = parse_faults("drop=0.2,duplicate=0.2,delay=0.1:300ms,seed=11")
    first, again = simulate(scenario, plan), simulate(scenario, plan)
    assert first.log_text == again.log_text and first.results == again.results
    assert '"type":"fault"' in first.log_text
    other = simulate(scenario, parse_faults("drop=0.2,duplicate=0.2,delay=0.1:300ms,seed=12"))
    assert other.log_text != first.log_text


def test_the_command_writes_the_same_log_for_the_same_seed(tmp_path: Path) -> None:
    logs = []
    for run in ("a", "b"):
        log = tmp_path / f"{run}.jsonl"
        argv = [sys.executable, "-m", "launch_scripts.cli", "simulate", "small", "--quiet", "--log", str(log)]
        argv += ["--out", str(tmp_path / f"{run}.json"), "--faults", "drop=0.1,duplicate=0.1,seed=7"]
        done = subprocess.run(
            argv,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0, done.stderr
        logs.append(log.read_bytes())
    assert logs[0] == logs[1]
    assert b'"delivery"' in (tmp_path / "a.json").read_bytes()


def test_the_checker_catches_a_frame_handed_twice_and_a_task_done_by_two_teams() -> None:
    """The exactly-once checker is an oracle: it must flag broken runs, not just pass good ones."""
    run = clean("small")
    assert sim_log_problems(run.log, run.results) == []
    done = next(i for i, line in enumerate(run.log) if '"status":"done"' in line and '"type":"msg"' in line)
    twice = (*run.log[: done + 1], run.log[done], *run.log[done + 1 :])
    assert any("handed over 2 times" in p for p in sim_log_problems(twice, run.results))
    other_team = json.loads(json.dumps(run.results))
    for task in other_team["tasks"]:
        if task["status"] == "done":
            task["team"] = ["nobody"]
    assert any("is done by" in p for p in sim_log_problems(run.log, other_team))
    acks = [i for i, line in enumerate(run.log) if '"kind":"award_ack"' in line and '"accepted":true' in line]
    # a second team's accepted ack for the same task while the first still holds it
    first = json.loads(run.log[acks[0]])
    task = first["msg"]["task_id"]
    award = next(json.loads(x) for x in run.log if '"kind":"award"' in x and f'"task_id":"{task}"' in x)
    rogue_award = {
        **award,
        "to": "r9",
        "msg": {**award["msg"], "plan": {**award["msg"]["plan"], "robots": ["r9"]}},
    }
    rogue_ack = {**first, "from": "r9", "msg": {**first["msg"], "sender": "r9", "msg_id": "m999"}}
    forged = (
        *run.log[: acks[0] + 1],
        json.dumps(rogue_award),
        json.dumps(rogue_ack),
        *run.log[acks[0] + 1 :],
    )
    assert any("held by two teams" in p for p in sim_log_problems(forged, run.results))
