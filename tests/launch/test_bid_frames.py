"""A robot's bids of one call travel together in ``Bids`` frames; how they are cut into frames
changes no allocation.

The reference is the per-bid path of protocol version 4 (one frame per bid, then the end of the
robot's bidding on its own): the same robots, with each ``Bids`` frame they send cut into one
frame per bid and an empty last one.  On random generated instances, visit-only and mixed (pairs
invite, reply and bid in later frames), under both objectives and both clearings, the market
makes exactly the same results: awards, teams, times, makespan, refusals.
"""

from __future__ import annotations

import json
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer.results import results_document
from launch_scripts.drive.build import build_machines
from launch_scripts.drive.kernel import Machine
from launch_scripts.drive.sim import AUCTIONEER_ID, EventLoop
from launch_scripts.scenario.generate import generate_scenario
from launch_scripts.scenario.schema import Scenario
from protocol.actions import Action, Event, Send
from protocol.messages import Bids


class OneBidPerFrame:
    """A robot whose every ``Bids`` frame is sent as one frame per bid (``more=True``), then,
    if it ended its bidding, an empty last frame with the same ``total``: the v4 granularity."""

    def __init__(self, robot: Machine) -> None:
        self.robot = robot
        self.frames = 0

    def start(self, now: float) -> list[Action]:
        return self._cut(self.robot.start(now))

    def handle(self, event: Event, now: float) -> list[Action]:
        return self._cut(self.robot.handle(event, now))

    def _cut(self, actions: list[Action]) -> list[Action]:
        out: list[Action] = []
        for action in actions:
            frame = action.message if isinstance(action, Send) else None
            if not isinstance(action, Send) or not isinstance(frame, Bids):
                out.append(action)
                continue
            pieces = [frame.model_copy(update={"bids": (bid,), "more": True}) for bid in frame.bids]
            if not frame.more or not pieces:
                pieces.append(frame.model_copy(update={"bids": ()}))
            self.frames += len(pieces)
            out += [Send(to=action.to, message=piece) for piece in pieces]
        return out


def run(scenario: Scenario, *, one_bid_per_frame: bool) -> tuple[dict[str, Any], int]:
    """The results document of ``scenario`` in the simulator (no gates: a cut frame keeps its
    ``msg_id``), and how many ``bids`` frames the auctioneer got."""
    built = build_machines(scenario)
    robots: dict[str, Any] = dict(built.robots)
    if one_bid_per_frame:
        robots = {rid: OneBidPerFrame(robot) for rid, robot in robots.items()}
    loop = EventLoop({AUCTIONEER_ID: built.auctioneer, **robots})
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    finished = loop.run(until=lambda: bool(built.auctioneer.finished), horizon=scenario.sim.horizon)
    assert finished
    document = results_document(built.auctioneer.results(), scenario=scenario.name, seed=scenario.seed)
    return document.to_json(), loop.stats.by_kind.get("bids", 0)


@settings(max_examples=12, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    robots=st.integers(2, 4),
    tasks=st.integers(2, 7),
    visit_only=st.booleans(),
    objective=st.sampled_from(["makespan", "total-time"]),
    clearing=st.sampled_from(["sequential", "combinatorial"]),
)
def test_bids_in_one_frame_give_the_allocation_of_one_frame_per_bid(
    seed: int, robots: int, tasks: int, visit_only: bool, objective: str, clearing: str
) -> None:
    scenario = generate_scenario(
        seed, robots, tasks, visit_only=visit_only, objective=objective, clearing=clearing
    )
    batched, frames = run(scenario, one_bid_per_frame=False)
    per_bid, per_bid_frames = run(scenario, one_bid_per_frame=True)
    assert batched == per_bid
    assert frames <= per_bid_frames


def test_a_visit_only_robot_answers_each_call_it_prices_in_with_one_last_frame() -> None:
    scenario = generate_scenario(3, 3, 8, visit_only=True).with_market(trading=False)
    built = build_machines(scenario)
    loop = EventLoop({AUCTIONEER_ID: built.auctioneer, **built.robots})
    loop.start(order=[AUCTIONEER_ID, *scenario.robot_ids])
    assert loop.run(until=lambda: bool(built.auctioneer.finished), horizon=scenario.sim.horizon)
    lines = [json.loads(line) for line in loop.log]
    delivered = [e for e in lines if e["type"] == "msg"]
    asked = {
        (e["to"], e["msg"]["auction_id"])
        for e in delivered
        if e["kind"] == "call_for_bids" and (not e["msg"]["repricing"] or e["to"] in e["msg"]["repricing"])
    }
    frames = [e["msg"] for e in delivered if e["kind"] == "bids"]
    assert sorted((f["sender"], f["auction_id"]) for f in frames) == sorted(asked)  # one each
    assert all(not f["more"] and f["total"] == len(f["bids"]) for f in frames)
    assert sum(len(f["bids"]) for f in frames) > 2 * len(frames)  # several bids in a frame
