"""Which frames of a recreation's step count against the robot's frame budget
(:attr:`auctioneer.recreate.Recreation.max_frames`).

The budget keeps a recreation's calls within what a robot's gate admits of its answers (the
simulator delivers a whole recreation at one instant), so it counts what an honest robot sends
because it was asked: its quote, its bids frames, and a partner's consents to the invitations of
a robot the step asked.  A frame counts only if it was admitted and took the step forward (a
quote, a bid booked, the end of the sender's bids, a first answer to an invitation).  A refused
frame, or one that repeats what the step has, costs nothing: before, every frame naming the
step counted, so a member could stop every recreation early by flooding frames the market
refused.
"""

from __future__ import annotations

from auctioneer.records import TeamTrade
from protocol.messages import AwardAck, Bids, ReleaseAck, TeamReply, TradeQuote

StepFrame = Bids | TeamReply | TradeQuote | ReleaseAck | AwardAck


def asked_for(trade: TeamTrade, msg: StepFrame) -> bool:
    """Whether the step asked ``msg``'s sender for such a frame: it is a robot the call asked,
    or (a reply) it answers an invitation of one."""
    if isinstance(msg, TeamReply):
        return msg.inviter in trade.asked and msg.inviter != msg.sender
    return msg.sender in trade.asked


def answered(trade: TeamTrade, msg: StepFrame) -> tuple[int, int, int, int]:
    """How far the step has got that ``msg`` could move: bids booked, quotes, robots done
    bidding, and of ``msg``'s answers those its sender gave before (each grows only, so a frame
    moved the step iff this differs after it)."""
    answers = 0
    if isinstance(msg, TeamReply):
        for answer in msg.answers:
            key = (answer.task_id, msg.inviter)
            if msg.sender in trade.consents.get(key, ()) or msg.sender in trade.declined.get(key, ()):
                answers += 1
    return (len(trade.bids), len(trade.quotes), len(trade.done), answers)
