"""A recreation counts a robot's frames against its budget (``Recreation.max_frames``: what
the gate admits of it at one instant) only for the answers the step asked for and took: a
member that floods a step with frames the market refuses, or repeats an answer it gave, does
not stop the search.  Before, every frame naming the step counted, and 1,300 refused quotes
from one robot ended every recreation after its step (the market made no move).

The recreation here takes 3 calls and moves both held meetings (``tests/support/recreate_market``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pytest

import auctioneer.auctioneer
from auctioneer.recreate import FRAMES_PER_ROBOT, Recreation
from protocol.messages import CallForBids, TradeQuote
from tests.support.auctioneer import SWARM, Market, refusals, sends
from tests.support.recreate_market import NOW, answer, market_with_two_held_meetings

FLOOD = FRAMES_PER_ROBOT + 100


def _unasked_quotes(m: Market, call: CallForBids) -> list[Any]:
    """r2 is not asked in the second step (only r1 and r3 price it): each quote is refused."""
    assert "r2" not in call.repricing
    quote = TradeQuote(swarm=SWARM, sender="r2", msg_id="m0", trade_id=call.auction_id, value=NOW["r2"])
    return [a for _ in range(FLOOD) for a in m.deliver(quote.model_copy(update={"msg_id": m.msg_id()}))]


def _repeated_consents(m: Market, call: CallForBids) -> list[Any]:
    """r2 consents to r3's invitation for m2 (asked: r3 prices the second step) over and over:
    every copy is taken, and only the first says anything new."""
    assert "r3" in call.repricing
    return [a for _ in range(FLOOD) for a in m.reply("r2", "r3", "m2", auction=call.auction_id)]


def _recreation_calls(flood: Callable[[Market, CallForBids], list[Any]] | None) -> tuple[int, list[Any]]:
    """Answer every call of the recreation, ``flood`` in its second; the calls and the releases."""
    m, out = market_with_two_held_meetings()
    calls = 0
    while call := [s.message for s in sends(out, "call_for_bids") if s.message.held_jointly]:
        calls += 1
        if calls == 2 and flood is not None:
            flooded = flood(m, call[0])
            assert set(refusals(flooded)) <= {"quote_not_asked"}
        out = answer(m, call[0])
    releases = [(s.to, s.message.task_id) for s in sends(out, "release")]
    return calls, releases


@pytest.mark.parametrize("flood", [_unasked_quotes, _repeated_consents], ids=["refused", "repeated"])
def test_a_flood_of_frames_the_step_did_not_take_does_not_stop_the_search(
    flood: Callable[[Market, CallForBids], list[Any]],
) -> None:
    clean = _recreation_calls(None)
    assert clean[0] == 3 and clean[1]  # the control: three calls, and a move is made
    assert _recreation_calls(flood) == clean


@dataclass
class _FourFrames(Recreation):
    max_frames: int = 4


def test_the_answers_asked_for_still_count(monkeypatch: pytest.MonkeyPatch) -> None:
    """The control: with a budget of 4 frames a robot, the honest answers of the first step
    (r3: its quote, its consents to r1 for m1 and to r2 for m2, the end of its bids) use up
    r3's, and the search stops there."""
    monkeypatch.setattr(auctioneer.auctioneer, "Recreation", _FourFrames)
    calls, _ = _recreation_calls(None)
    assert calls == 1
