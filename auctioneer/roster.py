"""The market's robots: who is expected, who joined (with its start and latest state), whose
liveliness token is up, who was lost and which of its tasks were re-auctioned meanwhile.

A component of :class:`auctioneer.auctioneer.Auctioneer` holding the robot records and the
rules of joining (``market.open_joining``), of liveliness and of who may speak; it tells the
auctioneer what happened (a first join, a rejoin, a loss) and the auctioneer does what follows
in the market (a full call, cancels, re-auctions).  Times are market seconds.
"""

from __future__ import annotations

from collections.abc import Iterable

from auctioneer.records import RobotRecord
from auctioneer.refusals import Refuse
from protocol.actions import Action, Log
from protocol.keys import check_id
from protocol.messages import AUCTIONEER_ID, RobotState


class Roster:
    """The robots of a market expecting ``expected`` (ids, in roster order); others may join
    only with ``open_joining``."""

    def __init__(self, expected: Iterable[str], open_joining: bool) -> None:
        self.open_joining = open_joining
        self.robots: dict[str, RobotRecord] = {}
        for robot in expected:
            check_id("robot", robot)
            if robot == AUCTIONEER_ID:
                raise ValueError(f"robot id {robot!r} is reserved for the auctioneer")
            if robot in self.robots:
                raise ValueError(f"robot id {robot!r} appears twice")
            self.robots[robot] = RobotRecord(id=robot, expected=True)
        if not self.robots:
            raise ValueError("a market needs at least one expected robot")

    def alive(self) -> tuple[str, ...]:
        """The robots joined and not lost, in roster order."""
        return tuple(r.id for r in self.robots.values() if r.alive)

    def working(self) -> tuple[str, ...]:
        """Robots alive and taking work: the ones a trade or re-auction asks, in roster order."""
        return tuple(r.id for r in self.robots.values() if r.alive and r.available)

    def every_expected_joined(self) -> bool:
        return all(r.joined_at is not None for r in self.robots.values() if r.expected)

    def alive_sender(self, sender: str) -> RobotRecord:
        """The record of ``sender``; refuses a message of a robot not joined or lost."""
        robot = self.robots.get(sender)
        if robot is None or not robot.alive:
            why = (
                "has been lost"
                if robot is not None and robot.lost_at is not None
                else ("has not joined the swarm")
            )
            raise Refuse("sender_not_alive", f"{sender!r} {why}")
        return robot

    def on_state(self, msg: RobotState, now: float, out: list[Action]) -> bool:
        """Take a robot's ``RobotState`` (refused unless it speaks for itself, its token is not
        gone and it may join); whether it is the robot's first (it joined now)."""
        if msg.robot != msg.sender:
            raise Refuse("robot_state_for_other", f"{msg.sender!r} sent the state of {msg.robot!r}")
        if msg.sender == AUCTIONEER_ID:
            raise Refuse("reserved_id", f"{AUCTIONEER_ID!r} is not a robot id")
        robot = self.robots.get(msg.sender)
        if robot is not None and robot.token is False:
            raise Refuse(
                "sender_not_alive", f"{msg.sender!r} sent its state but its liveliness token is gone"
            )
        if robot is None:
            self._check_open(msg.sender)
            robot = self.robots[msg.sender] = RobotRecord(id=msg.sender, expected=False)
        first = robot.joined_at is None
        robot.position, robot.speed = msg.position, msg.speed
        robot.ready_at, robot.available = msg.ready_at, msg.available
        if first:
            robot.joined_at = now
            robot.start_position = msg.position
            out.append(
                Log(
                    level="info",
                    event="robot_joined",
                    detail={"robot": robot.id, "expected": robot.expected, "position": list(msg.position)},
                )
            )
        return first

    def on_token(self, robot_id: str) -> RobotRecord | None:
        """A robot's liveliness token is up: the robot, if it is a lost one back (it rejoins)."""
        robot = self.robots.get(robot_id)
        if robot is None:
            self._check_open(robot_id)
            robot = self.robots[robot_id] = RobotRecord(id=robot_id, expected=False)
        robot.token = True
        if robot.lost_at is not None and robot.joined_at is not None:
            robot.lost_at = None
            return robot
        if robot.lost_at is not None:
            robot.lost_at = None
        return None

    def on_token_gone(self, robot_id: str, now: float, out: list[Action]) -> RobotRecord | None:
        """A robot's liveliness token is gone: the robot, if it was alive (it is lost now)."""
        robot = self.robots.get(robot_id)
        if robot is None:
            out.append(Log(level="debug", event="unknown_peer_lost", detail={"robot": robot_id}))
            return None
        robot.token = False
        if not robot.alive:
            robot.lost_at = now if robot.lost_at is None else robot.lost_at
            return None
        robot.lost_at = now
        return robot

    def _check_open(self, robot_id: str) -> None:
        if not self.open_joining:
            raise Refuse("not_in_roster", f"{robot_id!r} is not a robot of this market (open_joining is off)")
