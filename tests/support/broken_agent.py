"""Deliberately broken robot agents for the conformance runner's tests: the project's own robot
(``meetmarket agent``) with exactly one behaviour altered.

    python -m tests.support.broken_agent FLAW [meetmarket agent flags...]

FLAW is one of:

- ``never-acks``: drops every ``award_ack`` it would send (and so holds nothing it can report);
- ``late-bids``: holds its bids back until 1 market second after the call's deadline;
- ``teleports``: reports each done task's route as one jump from the route's first point to its
  last, 1 ms long (faster than the robot, through the wall of the scenario);
- ``prices-early``: holds back each award that names a call (``reprice_in``) until it has priced
  that call, reading the call as if it did not name the robot in ``after_awards``: it prices on
  its schedule from before the award the call went out with;
- ``dishonest-floor``: in a call with ``floors``, sends only its cheapest bid and states a floor
  above every price it priced (its other tasks cost less than that floor);
- ``marked-up-failure``: reports every task it starts as failed instead, with a reason full of
  rich markup (an unmatched closing tag), terminal escapes and bidirectional overrides
  (:data:`MARKED_UP_REASON`);
- ``dishonest-trade-floor``: in answer to a trade call with ``insert_cap``, sends no insert
  quote and states a trade floor far above its value with any task (twice its value plus 200 s).
- ``meddles``: with each award it accepts, also acks the same award again (a fresh message
  id), acks the same auction's award of :data:`MEDDLE_TASK` (given to another robot), and sends
  :data:`MEDDLE_SYNCS` sync reports no resync asked for, each of its own ids.

Everything else is the real state machine (:class:`agents.robot.RobotAgent`) in the real live
driver, through :func:`launch_scripts.commands.agent.run` and its ``adapt`` hook.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from protocol.actions import Action, Send, StartTimer, TimerFired
from protocol.messages import (
    Award,
    AwardAck,
    Bids,
    CallForBids,
    SyncReport,
    TaskProgress,
    TradeCall,
    TradeQuote,
)

FLAWS = (
    "never-acks",
    "late-bids",
    "teleports",
    "prices-early",
    "dishonest-floor",
    "dishonest-trade-floor",
    "marked-up-failure",
    "meddles",
)
MEDDLE_TASK = "v2"
"""The task whose award a meddler acks without having got it."""
MEDDLE_SYNCS = 20
"""Sync reports a meddler sends with each award it accepts."""
LATE_TIMER = "broken:late-bids:"
LATE_BY = 1.0
"""Market seconds after a call's deadline at which a late bidder sends its bids."""
MARKED_UP_REASON = "[/bold] \x1b[2J\x1b]0;owned\x07 [link=file:///etc/passwd]click[/link] \u202egnp.exe"
"""The failure reason of ``marked-up-failure``: what a robot's own words may hold (any text of at
most 500 characters)."""
HELD_AWARD_TIMER = "broken:held-award:"
HELD_AWARD_FOR = 0.5
"""Market seconds an early pricer holds an award whose call has not come (then it handles it)."""


class Flawed:
    """A :class:`~agents.robot.RobotAgent` with one flaw (see the module docstring)."""

    def __init__(self, robot: Any, flaw: str) -> None:
        self.robot = robot
        self.flaw = flaw
        self._held: dict[str, list[Action]] = {}
        self._deadlines: dict[str, float] = {}
        self._held_awards: dict[str, Award] = {}  # the call it names -> the award held back
        self._floors: set[str] = set()
        self._capped: set[str] = set()  # trade calls with insert_cap

    @property
    def msg_prefix(self) -> str:
        return str(self.robot.msg_prefix)

    @msg_prefix.setter
    def msg_prefix(self, value: str) -> None:
        self.robot.msg_prefix = value  # the live driver stamps its incarnation here

    def start(self, now: float) -> list[Action]:
        return self._alter(self.robot.start(now))

    def handle(self, event: Any, now: float) -> list[Action]:
        if isinstance(event, TimerFired) and event.name.startswith(LATE_TIMER):
            return self._held.pop(event.name[len(LATE_TIMER) :], [])
        if isinstance(event, TimerFired) and event.name.startswith(HELD_AWARD_TIMER):
            held = self._held_awards.pop(event.name[len(HELD_AWARD_TIMER) :], None)
            return [] if held is None else self._alter(self.robot.handle(held, now))
        if self.flaw == "prices-early" and isinstance(event, Award) and event.reprice_in is not None:
            self._held_awards[event.reprice_in] = event
            return [StartTimer(name=HELD_AWARD_TIMER + event.reprice_in, at=now + HELD_AWARD_FOR)]
        if isinstance(event, TradeCall) and event.insert_cap is not None:
            self._capped.add(event.trade_id)
        if isinstance(event, CallForBids):
            self._deadlines[event.auction_id] = event.deadline
            if event.floors:
                self._floors.add(event.auction_id)
            held = self._held_awards.pop(event.auction_id, None) if self.flaw == "prices-early" else None
            if held is not None:
                call = event.model_copy(update={"after_awards": ()})
                return self._alter(self.robot.handle(call, now) + self.robot.handle(held, now))
        return self._alter(self.robot.handle(event, now))

    def _alter(self, actions: list[Action]) -> list[Action]:
        out: list[Action] = []
        for action in actions:
            message = action.message if isinstance(action, Send) else None
            if self.flaw == "never-acks" and isinstance(message, AwardAck):
                continue
            if self.flaw == "late-bids" and isinstance(message, Bids):
                auction = message.auction_id
                if auction not in self._held:
                    self._held[auction] = []
                    at = self._deadlines.get(auction, 0.0) + LATE_BY
                    out.append(StartTimer(name=LATE_TIMER + auction, at=at))
                self._held[auction].append(action)
                continue
            floors = isinstance(message, Bids) and message.auction_id in self._floors
            if (
                self.flaw == "dishonest-floor"
                and isinstance(message, Bids)
                and floors
                and len(message.bids) > 1
            ):
                cheapest = min(message.bids, key=lambda b: b.price)
                floor = 2.0 * max(b.price for b in message.bids) + 10.0
                message = message.model_copy(update={"bids": (cheapest,), "total": 1, "floor": floor})
                action = Send(to=action.to, message=message)
            if (
                self.flaw == "dishonest-trade-floor"
                and isinstance(message, TradeQuote)
                and message.trade_id in self._capped
            ):
                floor = 2.0 * (message.value + 100.0)
                message = message.model_copy(update={"insert": (), "floor": floor})
                action = Send(to=action.to, message=message)
            if (
                self.flaw == "marked-up-failure"
                and isinstance(message, TaskProgress)
                and message.status == "started"
            ):
                failed = message.model_copy(update={"status": "failed", "reason": MARKED_UP_REASON})
                action = Send(to=action.to, message=failed)
            if self.flaw == "teleports" and isinstance(message, TaskProgress) and len(message.route) >= 2:
                (t0, x0, y0), (_, x1, y1) = message.route[0], message.route[-1]
                jump = ((t0, x0, y0), (t0 + 1e-3, x1, y1))
                action = Send(to=action.to, message=message.model_copy(update={"route": jump}))  # type: ignore[union-attr]
            out.append(action)
            if self.flaw == "meddles" and isinstance(message, AwardAck) and message.accepted:
                out += self._meddle(action.to, message)  # type: ignore[union-attr]
        return out

    def _meddle(self, to: str, ack: AwardAck) -> list[Action]:
        """What a meddler sends after ``ack``, each frame with a fresh id of its own sequence."""
        envelope = self.robot._envelope
        again = ack.model_copy(update=envelope())
        never = ack.model_copy(update={**envelope(), "task_id": MEDDLE_TASK})
        syncs = [SyncReport(**envelope(), resync_term=1) for _ in range(MEDDLE_SYNCS)]
        return [Send(to=to, message=m) for m in (again, never, *syncs)]


def main(argv: list[str]) -> int:
    from launch_scripts.commands import agent

    if not argv or argv[0] not in FLAWS:
        print(f"usage: broken_agent {{{','.join(FLAWS)}}} [meetmarket agent flags]", file=sys.stderr)
        return 2
    flaw, rest = argv[0], argv[1:]
    parser = argparse.ArgumentParser(prog=f"broken_agent {flaw}")
    agent.configure(parser)
    return agent.run(parser.parse_args(rest), adapt=lambda robot: Flawed(robot, flaw))


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
