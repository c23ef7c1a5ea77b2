"""A team trade between real robot processes over zenoh: the held rendezvous is re-auctioned
and re-paired as in the simulator, and every task ends with exactly one team."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.handles import SwarmHandle

pytestmark = pytest.mark.integration

# r1 and r2 each do a long visit; r3, next to r1, holds a longer one that is cancelled at 1 s.
# The rendezvous m1 (released at 0.5 s, while r3 is busy) goes to r1 + r2, who must cross the
# world; the re-auction moves it to r1 + r3 after v1, and once the cancel frees r3, to r3 + r1
# at once.
RE_PAIRING = """
name = "live-re-pairing"
seed = 1
[world]
bounds = [0, 0, 30, 10]
clearance = 0.2
[[robots]]
id = "r1"
position = [1, 5]
speed = 1.0
[[robots]]
id = "r2"
position = [28, 5]
speed = 1.0
[[robots]]
id = "r3"
position = [3, 5]
speed = 1.0
[[tasks]]
id = "va"
kind = "visit"
location = [1, 8]
service_time = 10.0
[[tasks]]
id = "vb"
kind = "visit"
location = [28, 8]
service_time = 10.0
[[tasks]]
id = "v1"
kind = "visit"
location = [3, 9]
service_time = 30.0
cancel_at = 1.0
[[tasks]]
id = "m1"
kind = "rendezvous"
release_at = 0.5
[market]
team_trading = true
bid_window = 0.25
ack_timeout = 1.0
"""


@pytest.mark.timeout(180)
def test_a_held_rendezvous_is_re_paired_between_processes(
    meetmarket_dir: Path, start_swarm: Callable[..., SwarmHandle]
) -> None:
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.schema import load_scenario

    path = meetmarket_dir / "re_pairing.toml"
    path.write_text(RE_PAIRING)
    live = start_swarm(path, hold_limit=120).results(timeout=150)
    sim = simulate(load_scenario(path)).results

    tasks = {t["id"]: t for t in live["tasks"]}
    assert {t: v["status"] for t, v in tasks.items()} == {
        "va": "done",
        "vb": "done",
        "v1": "cancelled",
        "m1": "done",
    }
    assert tasks["m1"]["team"] == ["r3", "r1"]
    moves = [(t["task"], t["from"], t["to"]) for t in live["trades"] if "+" in t["from"]]
    sim_moves = [(t["task"], t["from"], t["to"]) for t in sim["trades"] if "+" in t["from"]]
    # At 1 s the cancel of v1 frees r3, and the re-auction that follows moves the meeting
    # again, r3 leading it at once: r3 must have handled the cancel (sent to its inbox) before
    # the call for bids (broadcast after it), as in the simulator.
    assert sim_moves == [("m1", "r1+r2", "r1+r3"), ("m1", "r1+r3", "r3+r1")]
    assert moves == sim_moves
    assert live["makespan"] == pytest.approx(sim["makespan"], abs=1e-6)
    assert live["makespan"] == pytest.approx(13.0, abs=1e-6)
