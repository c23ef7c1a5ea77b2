"""A robot that stops answering in the middle of a trade, in the simulator: asked to release a
task, it lets go (drops it from its schedule) but its ``release_ack`` never reaches the
auctioneer (lost, or it stopped answering releases).  Everything else it does as usual.

Before, the trade round gave the move up at its ack timeout and kept the task as the seller's,
which no longer held it: nobody did the task and the market never ended (the bundled
``push_heavy`` and ``warehouse`` scenarios, the silent robot being the first one).  Now the
unanswered release puts the task back on the market, cancelled on the seller, and the market
ends with every task done, each by exactly one team, the one the results name."""

from __future__ import annotations

from typing import Any

from launch_scripts.drive.build import build_machines
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop
from launch_scripts.scenario.schema import bundled_scenario_path, load_scenario
from protocol.actions import Action, Send
from tests.support.sim_restart import done_reports, sim_gate


class SilentSeller:
    """A robot's state machine whose ``release_ack`` frames are never sent."""

    def __init__(self, robot: Any) -> None:
        self.robot = robot
        self.dropped = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    def start(self, now: float) -> list[Action]:
        return self._silent(self.robot.start(now))

    def handle(self, event: Any, now: float) -> list[Action]:
        return self._silent(self.robot.handle(event, now))

    def _silent(self, actions: list[Action]) -> list[Action]:
        kept = [a for a in actions if not (isinstance(a, Send) and a.message.kind == "release_ack")]
        self.dropped += len(actions) - len(kept)
        return kept


def test_a_seller_that_never_acknowledges_a_release_does_not_stall_the_market() -> None:
    scenario = load_scenario(bundled_scenario_path("push_heavy"))
    built = build_machines(scenario)
    silent = scenario.robot_ids[0]
    seller = SilentSeller(built.robots[silent])
    machines = {AUCTIONEER_ID: built.auctioneer, **built.robots, silent: seller}
    loop = EventLoop(machines, gates={n: sim_gate(scenario, n) for n in machines}, swarm=scenario.name)
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    finished = loop.run(until=lambda: bool(built.auctioneer.finished), horizon=scenario.sim.horizon)
    assert seller.dropped > 0  # the case happened: a release went unanswered
    results = built.auctioneer.results()
    assert finished, [(t["id"], t["status"]) for t in results["tasks"] if t["status"] != "done"]
    done_by = done_reports(loop)  # task -> the robots whose done report reached the auctioneer
    for task in results["tasks"]:
        if task["status"] == "cancelled":  # the scenario cancels it (cancel_at)
            continue
        assert task["status"] == "done", task
        assert done_by[task["id"]] == set(task["team"]), (task["id"], done_by[task["id"]])
    causes = {r["cause"] for r in results["reauctions"] if silent in r["robots"]}
    assert "ack_timeout" in causes, results["reauctions"]
