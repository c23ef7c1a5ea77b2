"""The ``--floors K [K ...]`` flag of the benchmarks that run a market with bidding with floors
off (0) and on (``[market] floors = k``), one after the other."""

from __future__ import annotations

import argparse


def add_floors_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--floors",
        nargs="+",
        type=int,
        default=[0],
        metavar="K",
        help="[market] floors: 0 (off) or k, each in turn (default 0)",
    )


def check_floors_flag(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit with the parser's error when a ``--floors`` value is negative."""
    if min(args.floors) < 0:
        parser.error(f"--floors must be >= 0, got {args.floors}")
