"""The ``meetmarket`` command: one subcommand per module, imported only when used.

Each subcommand module defines ``configure(parser: argparse.ArgumentParser) -> None`` and
``run(args: argparse.Namespace) -> int``.  Importing lazily keeps ``meetmarket --help`` fast and
keeps zenoh out of processes that never talk to it.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

# name -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("launch_scripts.commands.run", "run a live swarm over zenoh (the main job)"),
    "simulate": ("launch_scripts.commands.simulate", "run a scenario in the deterministic simulator"),
    "experiment": (
        "launch_scripts.evaluation.experiments",
        "compare allocation methods on generated scenarios",
    ),
    "auctioneer": ("launch_scripts.commands.auctioneer", "run one auctioneer process"),
    "agent": ("launch_scripts.commands.agent", "run one robot agent process"),
    "hub": ("launch_scripts.commands.hub", "run a zenoh router (hub) a swarm's processes connect to"),
    "keys": ("launch_scripts.commands.keys", "make credentials (certificates, zenoh configs) for a swarm"),
    "meet": ("launch_scripts.commands.meet", "compute a rendezvous or a box push and print it"),
    "protocol": ("launch_scripts.commands.protocol", "write the wire spec: JSON Schemas, the spec's tables"),
    "conformance": (
        "launch_scripts.commands.conformance",
        "check a robot agent command against the protocol's rules",
    ),
    "figures": ("launch_scripts.plots.figures", "draw the paper's figures with the corrected numbers"),
}


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (what, the value, where to look), not the
    usage block followed by the error: bad input is one clear line, as for a bad file."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="meetmarket",
        description="Market-based multirobot task allocation with exact meet-point planning.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, help_text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in SUBCOMMANDS:
        parser = build_parser()
        if argv and not argv[0].startswith("-"):
            parser.error(f"unknown command {argv[0]!r}; choose from {', '.join(SUBCOMMANDS)}")
        parser.parse_args(argv)  # prints help / handles --help
        parser.print_help()
        return 2
    name, rest = argv[0], argv[1:]
    module_name, help_text = SUBCOMMANDS[name]
    module = importlib.import_module(module_name)
    parser = OneLineParser(prog=f"meetmarket {name}", description=help_text)
    module.configure(parser)
    args = parser.parse_args(rest)
    return int(module.run(args) or 0)


if __name__ == "__main__":
    raise SystemExit(main())
