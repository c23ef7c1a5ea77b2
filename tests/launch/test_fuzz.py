"""10,000 random and mutated frames on every key, through the codec, the gates and the machines.

A clean simulation of a scenario runs first with every frame recorded on the key it travelled
on; its gates (one per recipient) and machines then take the fuzz frames of
:func:`tests.support.fuzz.hostile_frames` as a live process would: ``Gate.admit``, then
``handle`` for what is admitted (a ``Rejected`` event for what is not).  Nothing may raise,
nothing forged (replays, frames moved to another identity's key or rewritten to claim another
sender or swarm) may be admitted, and whatever is admitted is its key owner's well-formed message
with a new id.  The clock key's decoder takes every frame too.
"""

from __future__ import annotations

import random
from typing import Any

import pytest

from launch_scripts.drive import sim
from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path
from protocol import keys
from protocol.actions import Rejected
from protocol.authority import AUCTIONEER_KINDS, Gate, Refusal
from protocol.clock import decode_clock
from protocol.codec import ProtocolError
from protocol.messages import AUCTIONEER_ID
from tests.support.fuzz import every_key, hostile_frames

FRAMES = 10_000


def _recorded_run(monkeypatch: pytest.MonkeyPatch) -> tuple[Any, list[tuple[str, bytes]]]:
    recorded: list[tuple[str, bytes]] = []
    admit = Gate.admit

    def recording(self: Gate, key: str, data: bytes, now: float, **how: Any) -> Any:
        recorded.append((key, data))
        return admit(self, key, data, now, **how)

    gates: dict[str, Gate] = {}
    original_init = Gate.__init__

    def remember(self: Gate, *args: Any, **kw: Any) -> None:
        original_init(self, *args, **kw)
        gates[self.me] = self

    monkeypatch.setattr(Gate, "admit", recording)
    monkeypatch.setattr(Gate, "__init__", remember)
    loops: list[sim.EventLoop] = []
    original_loop = sim.EventLoop.__init__

    def keep(self: sim.EventLoop, *args: Any, **kw: Any) -> None:
        original_loop(self, *args, **kw)
        loops.append(self)

    monkeypatch.setattr(sim.EventLoop, "__init__", keep)
    result = sim.simulate(load_scenario(resolve_scenario_path("small")))
    monkeypatch.undo()
    assert result.finished and {t["status"] for t in result.results["tasks"]} == {"done"}
    assert all(g.refusals == {} for g in gates.values()), "the clean run refuses nothing"
    return (loops[0], gates), sorted(set(recorded))


def test_ten_thousand_hostile_frames_crash_nothing_and_nothing_forged_is_admitted(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    (loop, gates), recorded = _recorded_run(monkeypatch)
    swarm = loop.swarm
    targets = every_key(swarm, ["r1", "r2"])
    rng = random.Random(20261215)
    admitted_ids: set[tuple[str, str, str]] = set()
    counts = {"forged": 0, "admitted": 0, "refused": 0}
    auctioneer = loop.machines[AUCTIONEER_ID]
    before = _outcome(auctioneer.results())
    for i, (key, data, forged) in enumerate(hostile_frames(rng, recorded, targets, FRAMES, swarm)):
        now = loop.now + i * 0.01  # 100 frames per market second: under every sender's rate
        counts["forged"] += forged
        with pytest.raises(ProtocolError):  # the clock's decoder refuses every one, quietly
            decode_clock(data, swarm)
        for name, gate in gates.items():
            verdict = gate.admit(key, data, now)
            if verdict is None:
                continue
            machine = loop.machines[name]
            if isinstance(verdict, Refusal):
                counts["refused"] += 1
                event = Rejected(sender_hint=verdict.sender, reason=verdict.detail, code=verdict.reason)
                machine.handle(event, now)
                continue
            assert not forged, f"{name} admitted a forged frame on {key}: {data[:200]!r}"
            route = keys.route_of(swarm, key)
            assert verdict.sender == route.sender
            assert (verdict.kind in AUCTIONEER_KINDS) == (route.sender == AUCTIONEER_ID)
            assert (route.sender, name, verdict.msg_id) not in admitted_ids
            admitted_ids.add((route.sender, name, verdict.msg_id))
            counts["admitted"] += 1
            machine.handle(verdict, now)  # must not raise
    assert counts["forged"] > FRAMES // 3
    assert counts["refused"] > FRAMES
    assert _outcome(auctioneer.results()) == before  # every task still done by the same robots
    print(counts, {name: dict(g.refusals) for name, g in gates.items()})


def _outcome(results: dict[str, Any]) -> list[tuple[str, str, list[str], float | None]]:
    return [(t["id"], t["status"], t["team"], t["finish_time"]) for t in results["tasks"]]
