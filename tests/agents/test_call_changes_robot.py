"""A robot prices a call of changes only (``CallForBids.since``) as the full call it stands for,
and one that comes before the call it names waits for that call."""

from __future__ import annotations

from typing import Any

from agents.robot import RobotAgent
from protocol.actions import BROADCAST
from protocol.messages import VisitTask
from tests.support.agents import SPEEDS, STARTS, WORLD, Bus, call_for_bids

NEAR = VisitTask(id="near", location=(4.0, 4.0))
MID = VisitTask(id="mid", location=(8.0, 2.0))
FAR = VisitTask(id="far", location=(17.0, 17.0))
NEW = VisitTask(id="new", location=(15.0, 3.0))


def _bus() -> Bus:
    bus = Bus(robots={n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in ("r1", "r2")})
    bus.start()
    return bus


def _priced(bus: Bus, auction: str) -> list[tuple[str, str, float, float]]:
    return [(b.plan.robots[0], b.task_id, b.price, b.plan.finish_time) for b in bus.bids(auction_id=auction)]


def _run(second: dict[str, Any], *, second_first: bool = False) -> list[tuple[str, str, float, float]]:
    """a1 for near, mid, far; then a2 (``second``: its fields) for mid, far and new."""
    bus = _bus()
    first = call_for_bids(bus, "a1", (NEAR, MID, FAR))
    later = call_for_bids(bus, "a2", second.pop("tasks"), **second)
    for call in (later, first) if second_first else (first, later):
        bus.send(BROADCAST, call)
    return _priced(bus, "a2")


FULL = {"tasks": (MID, FAR, NEW)}
CHANGES = {"tasks": (NEW,), "since": "a1", "dropped": ("near",)}


def test_a_call_of_changes_is_priced_as_the_full_call() -> None:
    full = _run(dict(FULL))
    assert [task for _, task, _, _ in full] == ["mid", "far", "new"] * 2
    assert _run(dict(CHANGES)) == full


def test_a_task_listed_again_goes_to_the_end() -> None:
    reordered = _run({"tasks": (FAR, NEW, MID)})
    again = _run({"tasks": (FAR, NEW, MID), "since": "a1", "dropped": ("near",)})
    assert again == reordered


def test_a_call_before_the_one_it_names_waits_for_it() -> None:
    assert _run(dict(CHANGES), second_first=True) == _run(dict(FULL))


def test_a_call_naming_a_call_never_seen_prices_nothing() -> None:
    bus = _bus()
    bus.send(BROADCAST, call_for_bids(bus, "a2", (NEW,), since="a1", dropped=("near",)))
    assert bus.bids(auction_id="a2") == []
