"""The auctioneer's restart path in the deterministic simulator: a journaling auctioneer is
killed mid-run (only its durable records survive, as with ``kill -9``), the robots go on alone
for a while, and a new auctioneer replays the journal and resumes the run."""

from __future__ import annotations

import pytest

from auctioneer.auctioneer import Auctioneer
from auctioneer.lifecycle import TaskState
from launch_scripts.drive.build import build_auctioneer, build_machines
from launch_scripts.drive.kernel import Machine
from launch_scripts.drive.sim import EventLoop, MemoryJournal, simulate
from launch_scripts.scenario.schema import Scenario, bundled_scenario_path, load_scenario
from protocol.messages import AUCTIONEER_ID
from tests.support.sim_restart import done_reports, sim_gate


def _loop(scenario: Scenario) -> tuple[EventLoop, Auctioneer]:
    built = build_machines(scenario)
    built.auctioneer.journal = True
    machines: dict[str, Machine] = {AUCTIONEER_ID: built.auctioneer, **built.robots}
    gates = {name: sim_gate(scenario, name) for name in machines}
    loop = EventLoop(machines, gates=gates, swarm=scenario.name, journal=MemoryJournal())
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    return loop, built.auctioneer


@pytest.mark.parametrize(("name", "crash_after_done", "down"), [("small", 1, 3.0), ("warehouse", 3, 5.0)])
def test_a_restarted_auctioneer_finishes_the_run_with_every_task_done_once(
    name: str, crash_after_done: int, down: float
) -> None:
    scenario = load_scenario(bundled_scenario_path(name))
    loop, first = _loop(scenario)
    tasks = [t.id for t in scenario.tasks]

    def done_count(machine: Auctioneer) -> int:
        return sum(machine.task_state(t) is TaskState.DONE for t in tasks)

    assert loop.run(until=lambda: done_count(first) >= crash_after_done)
    held = [t for t in tasks if first.task_state(t) in (TaskState.COMMITTED, TaskState.IN_PROGRESS)]
    before = {t["id"]: t for t in first.results()["tasks"] if t["status"] == "done"}
    loop.crash(AUCTIONEER_ID)
    loop.run(until=lambda: False, horizon=loop.now + down)  # the robots work on alone

    second = build_auctioneer(scenario)
    second.journal = True
    loop.restart_auctioneer(second, term=2, gate=sim_gate(scenario, AUCTIONEER_ID))
    assert second.term == 2
    assert loop.run(until=lambda: second.finished, horizon=scenario.sim.horizon)

    results = second.results()
    statuses = {t["id"]: t["status"] for t in results["tasks"]}
    clean = {t["id"]: t["status"] for t in simulate(scenario).results["tasks"]}
    assert statuses == clean  # every task done, or cancelled where the scenario cancels it
    assert set(clean.values()) <= {"done", "cancelled"}
    after = {t["id"]: t for t in results["tasks"]}
    for task_id, task in before.items():  # what was done before the crash is in the final results
        assert after[task_id] == task
    reports = done_reports(loop)
    for task in results["tasks"]:  # done by exactly one team: the one the results name
        if task["status"] == "done":
            assert reports[task["id"]] == set(task["team"]), task["id"]
        else:
            assert task["id"] not in reports
    assert held or crash_after_done == len(tasks)  # the crash caught work under way
    assert results["rounds"] >= 1


def test_replaying_a_whole_journal_rebuilds_the_same_market() -> None:
    scenario = load_scenario(bundled_scenario_path("warehouse"))
    loop, first = _loop(scenario)
    assert loop.run(until=lambda: first.finished, horizon=scenario.sim.horizon)
    assert loop.journal is not None
    copy = build_auctioneer(scenario)
    copy.replay(loop.journal.records)
    assert copy.results() == first.results()
    assert copy.finished
    assert copy._msg_count == first._msg_count  # the ids a resumed life continues from
