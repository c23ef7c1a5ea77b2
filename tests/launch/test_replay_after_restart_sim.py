"""Frames of the auctioneer's first life, replayed once a restarted auctioneer resumed from its
journal: every robot frame it had (bids, acks, task reports, states, team replies, quotes) put
on the bus again in its sender's name, and every frame the first life sent put again to the
robots.

A restarted auctioneer's gate is new, so it has seen none of these message ids: only its state
machine (rebuilt from the journal) can tell them from fresh frames.  The robots' gates have seen
the first life's frames, and the new term fences them.  What must hold: the run ends as the
clean run does (every task done, by exactly one team, the one the results name), nothing raises,
and every replayed frame is refused for a stated reason or changes nothing."""

from __future__ import annotations

from collections import Counter

import pytest

from auctioneer.lifecycle import TaskState
from auctioneer.results import validate_results
from launch_scripts.drive.build import build_auctioneer, build_machines
from launch_scripts.drive.kernel import Machine
from launch_scripts.drive.sim import EventLoop, Frame, MemoryJournal, simulate
from launch_scripts.scenario.schema import bundled_scenario_path, load_scenario
from protocol.actions import BROADCAST
from protocol.messages import AUCTIONEER_ID, Message
from tests.support.sim_restart import done_reports, sim_gate


class RecordingLoop(EventLoop):
    """The simulator's loop, keeping every frame put on the bus: (sender, to, frame)."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.frames: list[tuple[str, str, Frame]] = []

    def post(self, sender: str, to: str, frame: Frame, made_from: Message | None = None) -> None:
        if sender not in self.dead:
            self.frames.append((sender, to, frame))
        super().post(sender, to, frame, made_from)


@pytest.mark.parametrize("crash_after_done", [1, 2])
def test_the_first_lifes_frames_replayed_after_a_restart_change_nothing(crash_after_done: int) -> None:
    # small: a visit, a push and a rendezvous (warehouse takes a minute: the suite's budget)
    scenario = load_scenario(bundled_scenario_path("small"))
    built = build_machines(scenario)
    first = built.auctioneer
    first.journal = True
    machines: dict[str, Machine] = {AUCTIONEER_ID: first, **built.robots}
    gates = {n: sim_gate(scenario, n) for n in machines}
    loop = RecordingLoop(machines, gates=gates, swarm=scenario.name, journal=MemoryJournal())
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    tasks = [t.id for t in scenario.tasks]
    assert loop.run(
        until=lambda: sum(first.task_state(t) is TaskState.DONE for t in tasks) >= crash_after_done
    )
    old_life = list(loop.frames)
    loop.crash(AUCTIONEER_ID)
    loop.run(until=lambda: False, horizon=loop.now + 2.0)

    second = build_auctioneer(scenario)
    second.journal = True
    loop.restart_auctioneer(second, term=2, gate=sim_gate(scenario, AUCTIONEER_ID))
    to_auctioneer = [(s, f) for s, to, f in old_life if to == AUCTIONEER_ID]
    to_robots = [(to, f) for s, to, f in old_life if s == AUCTIONEER_ID]
    assert len(to_auctioneer) > 10 and len(to_robots) > 5
    refused_before = Counter(second.refusals)
    for sender, frame in to_auctioneer:
        loop.post(sender, AUCTIONEER_ID, frame)
    for to, frame in to_robots:
        loop.post(AUCTIONEER_ID, to, frame)  # in the new life's name: the old term, the old ids
    assert loop.run(until=lambda: second.finished, horizon=scenario.sim.horizon)

    results = second.results()
    validate_results({**results, "scenario": scenario.name, "seed": scenario.seed})
    clean = {t["id"]: t["status"] for t in simulate(scenario).results["tasks"]}
    assert {t["id"]: t["status"] for t in results["tasks"]} == clean
    reports = done_reports(loop)
    for task in results["tasks"]:
        if task["status"] == "done":
            assert reports[task["id"]] == set(task["team"]), task["id"]
    # the replays reached the new life and were refused by its state machine, each for a reason
    refused = Counter(second.refusals) - refused_before
    assert sum(refused.values()) > 0
    assert not set(refused) & {"malformed_frame", "unexpected_kind"}, refused
    # ...and the robots refused the old life's frames at their gates (seen, or fenced)
    robot_refusals: Counter[str] = Counter()
    for robot in scenario.robot_ids:
        robot_refusals.update(gates[robot].refusals)
    deliveries = sum(len(scenario.robot_ids) if to == BROADCAST else 1 for to, _ in to_robots)
    assert robot_refusals["duplicate"] + robot_refusals["fenced"] == deliveries, robot_refusals
