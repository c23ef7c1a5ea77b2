"""How the market runs: objective, clearing rule, team bids and its timing (market seconds)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from protocol.messages import Objective

Clearing = Literal["sequential", "combinatorial"]


class MarketConfig(BaseModel):
    """The auctioneer's settings, validated (frozen; unknown keys are refused).

    Times are market seconds (simulated, or scaled wall clock in live runs).

    - ``objective``: ``makespan`` (MiniMax: the latest finish) or ``total-time`` (MiniSum: the sum
      of the tasks' finish times).
    - ``clearing``: ``sequential`` (SSI: one award per round) or ``combinatorial`` (a set of
      awards per round, chosen exactly by a set-packing MILP).
    - ``team_bids``: whether pair bids are allowed (without them push tasks with
      ``solo_speed = 0`` and rendezvous tasks cannot be done and fail at once).
    - ``bid_window``: how long a call for bids stays open (0 suits the simulator, where messages
      take no market time and are delivered before a timer due at the same instant).
    - ``ack_timeout``: how long awarded robots have to acknowledge before the task goes back to
      auction.
    - ``join_timeout``: how long to wait for every expected robot's ``RobotState`` before the
      first round starts with whoever joined.
    - ``max_idle_rounds``: consecutive rounds in which a task gets no valid bid before it is
      reported failed.
    - ``max_award_attempts``: awards of one task that may fall through (refused, not acknowledged,
      reported failed) before it is reported failed; a robot's loss does not count.
    - ``open_joining``: robots outside the expected roster may join (else they are refused).
    - ``max_bids_per_task``: bids one robot may send per task of a round (alone, and one per
      partner); the rest are refused (``too_many_bids``), bounding what one robot costs a round.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    objective: Objective = "makespan"
    clearing: Clearing = "sequential"
    team_bids: bool = True
    bid_window: float = Field(default=0.2, ge=0.0)
    ack_timeout: float = Field(default=1.0, gt=0.0)
    join_timeout: float = Field(default=5.0, gt=0.0)
    max_idle_rounds: int = Field(default=3, ge=1)
    max_award_attempts: int = Field(default=5, ge=1)
    open_joining: bool = False
    max_bids_per_task: int = Field(default=4, ge=1)
