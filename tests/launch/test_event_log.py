"""The simulator's event log renders a delivered message's line, when read, exactly as
``json.dumps`` of the whole entry with sorted keys (the log's format) would."""

from __future__ import annotations

import json
from typing import Any, Literal

from launch_scripts.drive.sim import EventLog, EventLoop
from protocol.actions import Log
from protocol.messages import AUCTIONEER_ID, PlanSummary


def _expected(t: float, sender: str, recipient: str, kind: str, data: bytes) -> str:
    entry = {"t": t, "type": "msg", "from": sender, "to": recipient, "kind": kind, "msg": json.loads(data)}
    return json.dumps(entry, sort_keys=True, separators=(",", ":"))


def test_delivery_lines_are_the_sorted_json_of_the_entry() -> None:
    frames = [
        b'{"v":2,"kind":"bid","z":1,"a":[1.5,2e-7,{"y":null,"b":true}],"name":"r\\u00e9 \\"q\\""}',
        b'{"kind":"x","t":0.1}',
        b"{}",
    ]
    log = EventLog()
    expected = []
    for i, data in enumerate(frames * 2):  # a frame delivered twice in a row, and again later
        for to in ("r1", "r\u00e9"):
            t = 0.1 * i
            log.append_delivery(t, "auctioneer", to, "bid", data)
            expected.append(_expected(t, "auctioneer", to, "bid", data))
        log.append('{"t":0.0,"type":"timer"}')
        expected.append('{"t":0.0,"type":"timer"}')
    assert list(log) == expected
    assert log[0] == expected[0] and log[-1] == expected[-1] and log[1:3] == expected[1:3]
    assert len(log) == len(expected)


def _sorted_json(entry: object) -> str:
    def plain(value: Any) -> Any:  # what the log makes of sets and models
        return sorted(value) if isinstance(value, frozenset) else value.model_dump(mode="json")

    return json.dumps(entry, sort_keys=True, separators=(",", ":"), default=plain)


def test_log_action_lines_are_the_sorted_json_of_the_entry() -> None:
    """``EventLoop.log_action`` writes its line from parts; it is the whole entry's json.dumps,
    for any time (-0.0, an int, non-finite) and any detail (nested, tuples, sets, models)."""
    loop = EventLoop({})
    details: list[dict[str, Any]] = [
        {},
        {"task": "v1", "team": ["r1", "r2"], "price": 12.345678901234567},
        {
            "z": {"b": (1, 2.5e-7), "a": frozenset({"y", "x"})},
            "plan": PlanSummary(robots=("r1",), start_time=1.0, finish_time=2.0),
        },
        {"name": 'r\u00e9 "q"', "t": float("nan"), "none": None, "big": 1e16},
    ]
    times = [0.0, -0.0, 3, 0.1 + 0.2, 1e-7, 1e300, float("inf"), float("nan")]
    expected = []
    for t in times:
        for i, detail in enumerate(details):
            loop.now = t
            who = "r\u00e9" if i % 2 else AUCTIONEER_ID
            level: Literal["debug", "info"] = "debug" if i % 2 else "info"
            loop.log_action(who, Log(level=level, event=f"ev{i}", detail=detail))
            entry = {"t": t, "type": "log", "who": who, "level": level, "event": f"ev{i}", "detail": detail}
            expected.append(_sorted_json(entry))
    assert list(loop.log) == expected


def test_delivery_lines_at_any_time_are_the_sorted_json_of_the_entry() -> None:
    log = EventLog()
    data = b'{"kind":"x","t":0.1}'
    times = [0.0, -0.0, 3, 1e-7, 1e16, float("inf"), float("nan")]
    for t in times:
        log.append_delivery(t, "auctioneer", "r1", "x", data)
    assert list(log) == [_expected(t, "auctioneer", "r1", "x", data) for t in times]


def test_log_action_lines_are_those_of_the_moment_logged() -> None:
    """A line may be rendered only when the log is read; a detail (or a list or dict in it)
    changed after its action was logged does not change the line."""
    loop = EventLoop({})
    team = ["r1", "r2"]
    nested = {"a": [1, 2]}
    plain: dict[str, Any] = {"task": "v1", "team": team, "price": 1.5}
    deep: dict[str, Any] = {"task": "v2", "nested": nested}
    loop.now = 2.0
    loop.log_action("r1", Log(level="info", event="bid", detail=plain))
    loop.log_action("r1", Log(level="info", event="deep", detail=deep))
    expected = [
        _sorted_json({"t": 2.0, "type": "log", "who": "r1", "level": "info", "event": e, "detail": d})
        for e, d in (("bid", plain), ("deep", deep))
    ]
    team.append("r3")
    plain["price"] = 9.0
    nested["a"].append(3)
    deep["task"] = "v3"
    assert list(loop.log) == expected
