"""The ``--floors K [K ...]`` flag of the benchmarks that run a market with bidding with floors
off (0) and on (``[market] floors = k``), one after the other; every run writes its ``floors``
explicitly, and the flag's default is the market's (``DEFAULT_FLOORS``: on where it applies)."""

from __future__ import annotations

import argparse

from auctioneer.config import DEFAULT_FLOORS


def add_floors_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--floors",
        nargs="+",
        type=int,
        default=[DEFAULT_FLOORS],
        metavar="K",
        help=f"[market] floors: 0 (off) or k, each in turn (default {DEFAULT_FLOORS}, the market's default)",
    )


def check_floors_flag(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit with the parser's error when a ``--floors`` value is negative."""
    if min(args.floors) < 0:
        parser.error(f"--floors must be >= 0, got {args.floors}")
