"""The simulator's event log renders a delivered message's line, when read, exactly as
``json.dumps`` of the whole entry with sorted keys (the log's format) would."""

from __future__ import annotations

import json

from launch_scripts.drive.sim import EventLog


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
