"""A robot's reason (a refused award or release: any text up to the field's 500 characters) is
quoted in the ``CancelTask`` the auctioneer sends when it takes the task back, after its own
words ("refused: r1 refused ..."): cut to what the field holds.  Before, a reason near 500
characters made the ``CancelTask`` invalid and the auctioneer's handler raise (in the simulator
the run stopped; live, a handler error, the event's actions lost).  A robot whose plan holds
absurd numbers writes such reasons by itself."""

from __future__ import annotations

from auctioneer.lifecycle import TaskState
from protocol.messages import MAX_REASON_CHARS
from tests.support.auctioneer import Market, sends, visit

LONGEST = "x" * MAX_REASON_CHARS


def test_an_award_refused_with_the_longest_reason_is_taken_back_and_cancelled_with_the_reason_cut() -> None:
    m = Market([visit("v1")])
    m.join("r1", "r2")
    m.bid("r1", "v1", 4.0)
    auction = m.auction
    m.fire("deadline")
    out = m.ack("r1", "v1", accepted=False, auction=auction, reason=LONGEST)
    assert m.auctioneer.task_state("v1") is TaskState.OPEN
    (cancel,) = sends(out, "cancel")
    assert cancel.to == "r1" and len(cancel.message.reason) == MAX_REASON_CHARS
    assert cancel.message.reason.startswith("refused: r1 refused")
    (entry,) = m.auctioneer.results()["reauctions"]
    assert entry["detail"].endswith(LONGEST)  # the results keep the robot's words whole
