"""The market: a sans-I/O auctioneer (``handle(event, now) -> [Action]``), its lifecycle tables and
its winner determination (sequential SSI and a combinatorial set-packing MILP)."""

from auctioneer.auctioneer import Auctioneer
from auctioneer.clearing import Candidate, clear, clear_combinatorial, clear_sequential
from auctioneer.config import MarketConfig
from auctioneer.lifecycle import RoundState, TaskState, TransitionRefused

__all__ = [
    "Auctioneer",
    "Candidate",
    "MarketConfig",
    "RoundState",
    "TaskState",
    "TransitionRefused",
    "clear",
    "clear_combinatorial",
    "clear_sequential",
]
