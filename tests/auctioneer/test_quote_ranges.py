"""Every number of a trade quote is range-checked on receipt, as a bid's are: a value, floor or
leg time beyond 1e9 s, or an insert or swap leg that ends before it starts, refuses the quote
(``price_out_of_range``) and nothing moves on it.  NaN, infinity and negative numbers never get
this far (the codec refuses them, ``protocol/test_codec.py``).

Before, only the value and the release and insert values were checked: a swap's value, every
leg's start and finish and the floor were taken as sent, and a trade awarded the buyer its
insert leg as quoted, a plan ending at 1e300 s."""

from __future__ import annotations

from typing import Any

import pytest

from protocol.messages import SwapPrice, TradePrice, TradeQuote
from tests.support.auctioneer import SWARM, refusals, sends
from tests.support.trading import market_with_a_bad_allocation, quote

HUGE = 1e300


def _leg(task: str, value: float, start: float = 0.0, finish: float | None = None) -> TradePrice:
    return TradePrice(
        task_id=task, value=value, start_time=start, finish_time=value if finish is None else finish
    )


def _swap(value: float, start: float = 0.0, finish: float | None = None) -> SwapPrice:
    end = value if finish is None else finish
    return SwapPrice(give="v1", take="v2", value=value, start_time=start, finish_time=end)


@pytest.mark.parametrize(
    "fields",
    [
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0, finish=HUGE))},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0, start=HUGE))},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0, start=5.0, finish=1.0))},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0)), "swap": (_swap(HUGE),)},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0)), "swap": (_swap(3.0, finish=HUGE),)},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0)), "swap": (_swap(3.0, start=4.0, finish=1.0),)},
        {"insert": (_leg("v1", 5.0), _leg("v2", 6.0)), "floor": HUGE},
    ],
    ids=[
        "insert-finish",
        "insert-start",
        "insert-backwards",
        "swap-value",
        "swap-finish",
        "swap-backwards",
        "floor",
    ],
)
def test_a_quote_with_a_number_no_plan_holds_is_refused_and_moves_nothing(fields: dict[str, Any]) -> None:
    m = market_with_a_bad_allocation()
    quote(m, "r1", "t1", 10.0, release={"v1": 6.0, "v2": 4.0})
    out = m.deliver(
        TradeQuote(swarm=SWARM, sender="r2", msg_id=m.msg_id(), trade_id="t1", value=0.0, **fields)
    )
    assert refusals(out) == ["price_out_of_range"]
    assert sends(out, "release") == [] and sends(out, "award") == []


def test_the_same_quote_in_range_moves_the_task() -> None:
    """The control: with every number in range, the same quote moves v2 to r2."""
    m = market_with_a_bad_allocation()
    quote(m, "r1", "t1", 10.0, release={"v1": 6.0, "v2": 4.0})
    swap = (_swap(3.0),)
    out = m.deliver(
        TradeQuote(
            swarm=SWARM,
            sender="r2",
            msg_id=m.msg_id(),
            trade_id="t1",
            value=0.0,
            insert=(_leg("v1", 5.0), _leg("v2", 6.0)),
            swap=swap,
        )
    )
    assert refusals(out) == []
    (release,) = sends(out, "release")
    assert release.message.task_id == "v2" and release.message.buyer == "r2"
