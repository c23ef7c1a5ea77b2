"""The market: a sans-I/O auctioneer (``handle(event, now) -> [Action]``), its lifecycle tables and
its winner determination (sequential SSI and a combinatorial set-packing MILP)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from auctioneer.auctioneer import Auctioneer
    from auctioneer.clearing import Candidate, clear, clear_combinatorial, clear_sequential
    from auctioneer.config import MarketConfig
    from auctioneer.lifecycle import RoundState, TaskState, TransitionRefused

# Loaded on first use: a robot process reads the market settings (auctioneer.config) with its
# scenario, and must not pay for the MILP clearing's scipy import (tens of MB, most of a second).
_MODULE_OF = {
    "Auctioneer": "auctioneer.auctioneer",
    "Candidate": "auctioneer.clearing",
    "clear": "auctioneer.clearing",
    "clear_combinatorial": "auctioneer.clearing",
    "clear_sequential": "auctioneer.clearing",
    "MarketConfig": "auctioneer.config",
    "RoundState": "auctioneer.lifecycle",
    "TaskState": "auctioneer.lifecycle",
    "TransitionRefused": "auctioneer.lifecycle",
}


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'auctioneer' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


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
