"""The command-line arguments many benches share, one definition each (``--markdown`` is with the
tables, in :mod:`launch_scripts.bench.tables`)."""

from __future__ import annotations

import argparse


def add_seed_arguments(
    parser: argparse.ArgumentParser, seeds: int, first_seed: int = 0, *, per_size: bool = True, note: str = ""
) -> None:
    """``--seeds`` (instances, per size when ``per_size``) and ``--first-seed`` (the first
    instance's seed; ``note`` follows its help), with these defaults."""
    per = " per size" if per_size else ""
    parser.add_argument("--seeds", type=int, default=seeds, help=f"instances{per} (default %(default)s)")
    parser.add_argument(
        "--first-seed",
        type=int,
        default=first_seed,
        metavar="N",
        help="the first instance's seed (default %(default)s)" + note,
    )
