"""One frame, many refused items: the auctioneer's log grows by a bounded number of lines per
frame however many items it refuses, and every refusal is still counted."""

from __future__ import annotations

from auctioneer.refusal_lines import LINES_PER_EVENT
from tests.support.auctioneer import Market, logs, one_bid, refusals, visit


def market() -> Market:
    m = Market([visit("v1"), visit("v2", 7.0, 7.0)], robots=("r1", "r2"))
    m.join("r1", "r2")
    return m


def test_a_frame_of_thousands_of_bogus_bids_writes_a_bounded_number_of_lines() -> None:
    m = market()
    bogus = [one_bid("r1", f"x{i}", 1.0) for i in range(3000)]
    out = m.deliver(m.bids_frame("r1", bogus, auction="a999"))
    assert refusals(out) == ["unknown_auction"] * LINES_PER_EVENT
    (summary,) = logs(out, "refused_more")
    # every bid (a frame with more to come: its end of bidding would be refused once more)
    assert summary.detail["count"] == 3000 - LINES_PER_EVENT
    assert summary.detail["reasons"] == {"unknown_auction": 3000 - LINES_PER_EVENT}
    assert summary.detail["sender"] == "r1" and summary.detail["kind"] == "bids"
    assert m.auctioneer.results()["refusals"] == {"unknown_auction": 3000}
    # the next frame may write its own lines again
    out = m.deliver(m.bids_frame("r1", bogus[:2], auction="a999"))
    assert refusals(out) == ["unknown_auction"] * 2 and not logs(out, "refused_more")


def test_a_frame_with_a_few_refused_bids_logs_each_of_them_and_its_good_bids_stand() -> None:
    m = market()
    auction = m.auction
    frame = [one_bid("r1", "v1", 2.0), *(one_bid("r1", f"x{i}", 1.0) for i in range(LINES_PER_EVENT))]
    out = m.deliver(m.bids_frame("r1", frame, auction=auction))
    assert refusals(out) == ["unknown_task"] * LINES_PER_EVENT
    assert not logs(out, "refused_more")
    m.fire("deadline")
    assert m.auctioneer.task_state("v1").value == "awarded"
