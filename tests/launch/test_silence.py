"""A waiting process warns after a few seconds of silence, then now and then, never before."""

from __future__ import annotations

import io
import json

from launch_scripts.runtime.live import configure_logging
from launch_scripts.runtime.silence import HINT_AFTER, HINT_EVERY, SilenceHint


def test_the_hint_waits_then_repeats_and_says_nothing_when_there_is_nothing_to_say() -> None:
    stream = io.StringIO()
    logger = configure_logging("r1", stream=stream)
    now = [100.0]
    say: list[dict[str, object] | None] = [{"hint": "check --connect"}]
    hint = SilenceHint(logger, "no_clock_yet", lambda: say[0], clock=lambda: now[0])
    for t in (100.0, 100.0 + HINT_AFTER - 0.01):
        now[0] = t
        hint()
    assert hint.count == 0 and stream.getvalue() == ""
    now[0] = 100.0 + HINT_AFTER
    hint()
    hint()  # at once again: not repeated
    assert hint.count == 1
    (line,) = [json.loads(x) for x in stream.getvalue().splitlines()]
    assert (line["level"], line["event"], line["hint"]) == ("warning", "no_clock_yet", "check --connect")
    now[0] += HINT_EVERY
    say[0] = None  # e.g. every robot arrived meanwhile
    hint()
    assert hint.count == 1
    now[0] += HINT_EVERY
    say[0] = {"hint": "still nothing"}
    hint()
    assert hint.count == 2
