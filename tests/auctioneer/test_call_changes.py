"""Calls of changes only (``CallForBids.since``, protocol 11) make the market of full calls.

The auctioneer sends only what changed since its last ordinary call; every robot resolves the
call from its memory of that one.  The allocation must not notice: a market whose every call
lists every task (``FULL_CALL_EVERY = 1``) gives the same results JSON, also under dropped,
duplicated and delayed frames.  A full call goes out whenever a robot may lack the earlier one.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

import auctioneer.call_chain as call_chain_module
from launch_scripts.drive.faults import FaultPlan
from launch_scripts.drive.sim import SimResult, simulate
from launch_scripts.scenario.generate import generate_scenario
from protocol.actions import PeerJoined, PeerLost
from protocol.call_tasks import FULL_CALL_EVERY, CallTasks
from protocol.codec import decode
from protocol.messages import CallForBids, Holding, SyncReport
from tests.support.auctioneer import SWARM, Market, sends, visit


def _calls(result: SimResult) -> list[CallForBids]:
    """Every call for bids the auctioneer sent, once each (the log has one line per robot)."""
    seen: dict[str, CallForBids] = {}
    for line in result.log_text.splitlines():
        record = json.loads(line)
        if record.get("kind") == "call_for_bids" and "msg" in record:
            message = decode(json.dumps(record["msg"]).encode())
            assert isinstance(message, CallForBids)
            seen.setdefault(message.msg_id, message)
    return list(seen.values())


def _opened(result: SimResult) -> dict[str, list[str]]:
    """The tasks of each round as the auctioneer logged them (``round_open``)."""
    found: dict[str, list[str]] = {}
    for line in result.log_text.splitlines():
        record = json.loads(line)
        if record.get("event") == "round_open":
            found[record["detail"]["auction"]] = record["detail"]["tasks"]
    return found


def _both(monkeypatch: pytest.MonkeyPatch, run: object) -> tuple[SimResult, SimResult]:
    changes = run()  # type: ignore[operator]
    monkeypatch.setattr(call_chain_module, "FULL_CALL_EVERY", 1)
    full = run()  # type: ignore[operator]
    return changes, full


def _check(changes: SimResult, full: SimResult) -> list[CallForBids]:
    assert changes.finished and full.finished
    assert json.dumps(changes.results, sort_keys=True) == json.dumps(full.results, sort_keys=True)
    calls = _calls(changes)
    memory = CallTasks()
    opened = _opened(changes)
    for cfb in calls:
        tasks = memory.tasks_of(cfb)
        assert tasks is not None, cfb.auction_id
        if cfb.auction_id in opened:
            assert [t.id for t in tasks] == opened[cfb.auction_id]
    assert all(c.since is None for c in _calls(full))
    return calls


def test_a_visit_market_of_changes_is_the_market_of_full_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = generate_scenario(3, 6, 40, visit_only=True)
    changes, full = _both(monkeypatch, lambda: simulate(scenario))
    calls = _check(changes, full)
    since = [c for c in calls if c.since is not None]
    assert since, "no call carried only its changes"
    ordinary = [c for c in calls if not c.held_by]
    runs = 0  # calls of changes in a row: a full one comes at least every FULL_CALL_EVERY
    for cfb in ordinary:
        runs = runs + 1 if cfb.since is not None else 0
        assert runs < FULL_CALL_EVERY
    assert ordinary[0].since is None


def test_a_mixed_market_of_changes_is_the_market_of_full_calls(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = generate_scenario(2, 6, 20)
    changes, full = _both(monkeypatch, lambda: simulate(scenario))
    assert any(c.since is not None for c in _check(changes, full))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_under_faults_the_tasks_end_as_with_full_calls(monkeypatch: pytest.MonkeyPatch, seed: int) -> None:
    scenario = generate_scenario(3, 6, 30, visit_only=True)
    plan = FaultPlan(drop=0.2, duplicate=0.1, delay=0.2, delay_bound=0.2, seed=seed)
    changes, full = _both(monkeypatch, lambda: simulate(scenario, plan))
    assert changes.delivery is not None and changes.delivery["abandoned"] == 0
    outcomes = {t["id"]: t["status"] for t in changes.results["tasks"]}
    assert outcomes == {t["id"]: t["status"] for t in full.results["tasks"]}
    assert any(c.since is not None for c in _calls(changes))


def _calls_of(m: Market) -> list[CallForBids]:
    return [s.message for s in sends(m.history, "call_for_bids") if isinstance(s.message, CallForBids)]


def _market(tasks: int = 6, **kw: Any) -> Market:
    kw.setdefault("max_idle_rounds", 100)  # tasks nobody bids for stay open
    m = Market([visit(f"v{i}") for i in range(1, tasks + 1)], robots=("r1", "r2", "r3"), **kw)
    m.join("r1", "r2", "r3")
    return m


def test_the_auctioneer_sends_changes_since_its_last_call() -> None:
    m = _market()
    m.award("v1", "r1")
    m.award("v2", "r2")
    first, second, third = _calls_of(m)
    assert first.since is None and len(first.tasks) == 6
    assert (second.since, second.dropped, second.tasks) == (first.auction_id, ("v1",), ())
    assert (third.since, third.dropped, third.tasks) == (second.auction_id, ("v2",), ())
    assert m.call_task_ids(sends(m.history, "call_for_bids")[2]) == ["v3", "v4", "v5", "v6"]


def test_a_full_call_comes_at_least_every_full_call_every_calls() -> None:
    m = _market(tasks=FULL_CALL_EVERY + 4)
    for i in range(1, FULL_CALL_EVERY + 2):
        m.award(f"v{i}", ("r1", "r2", "r3")[i % 3])
    since = [c.since for c in _calls_of(m)]
    assert since[0] is None and since[FULL_CALL_EVERY] is None
    assert all(s is not None for s in since[1:FULL_CALL_EVERY] + since[FULL_CALL_EVERY + 1 :])


def test_a_robot_that_joins_gets_a_full_call() -> None:
    m = _market(open_joining=True)
    m.award("v1", "r1")
    m.join("r4")
    m.award("v2", "r2")
    calls = _calls_of(m)
    assert calls[1].since is not None
    assert calls[-1].since is None and calls[-1].robots == ("r1", "r2", "r3", "r4")


def test_a_robot_back_after_it_was_lost_gets_a_full_call() -> None:
    m = _market()
    m.award("v1", "r1")
    m.event(PeerLost(robot="r3"))
    m.event(PeerJoined(robot="r3"))
    m.award("v2", "r2")
    assert _calls_of(m)[-1].since is None


def test_after_an_auctioneer_restart_the_first_call_lists_every_task() -> None:
    m = _market(journal=True)
    m.award("v1", "r1")
    m.award("v2", "r2")
    assert _calls_of(m)[-1].since is not None
    first, second, _ = _calls_of(m)
    m.restart(term=2)
    for robot, held in (
        ("r1", (Holding(task_id="v1", auction_id=first.auction_id, status="committed"),)),
        ("r2", (Holding(task_id="v2", auction_id=second.auction_id, status="committed"),)),
        ("r3", ()),
    ):
        m.deliver(SyncReport(swarm=SWARM, sender=robot, msg_id=m.msg_id(), resync_term=2, held=held))
    after = [c for c in _calls_of(m) if c.term == 2]
    assert after and after[0].since is None and [t.id for t in after[0].tasks] == ["v3", "v4", "v5", "v6"]


def test_a_task_back_before_tasks_that_stayed_makes_a_full_call() -> None:
    m = _market()
    m.award("v1", "r1")
    m.award("v2", "r2")
    m.event(PeerLost(robot="r1"))  # v1 comes back: before v3 in the market's order
    m.fire("deadline")  # the round open ends without bids; the next one has v1
    last = _calls_of(m)[-1]
    assert last.since is None and [t.id for t in last.tasks] == ["v1", "v3", "v4", "v5", "v6"]
