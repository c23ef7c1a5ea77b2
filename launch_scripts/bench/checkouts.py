"""What the benches that compare this code with another checkout share: their arguments, and a
measurement run in a fresh process on either code.

Imported by the parent process only: a child runs a bench's own file on the other checkout's
package, which may predate this module.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from typing import Any

from launch_scripts.bench.tables import add_markdown_argument


def add_arguments(parser: argparse.ArgumentParser, default_size: str) -> None:
    """``--size``, ``--seed``, ``--baseline``, ``--repeat`` and ``--markdown``."""
    parser.add_argument(
        "--size", default=default_size, help=f"ROBOTSxTASKS-visit or -mixed (default {default_size})"
    )
    parser.add_argument("--seed", type=int, default=0, help="the generator's seed (default 0)")
    parser.add_argument("--baseline", metavar="DIR", help="another checkout to measure first")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each code (default 1)")
    add_markdown_argument(parser)


def add_sizes_argument(parser: argparse.ArgumentParser, default: tuple[str, ...]) -> None:
    """``--sizes``: the ``ROBOTSxTASKS-KIND`` sizes to measure (check them with :func:`check_sizes`)."""
    parser.add_argument("--sizes", nargs="+", default=list(default), help="ROBOTSxTASKS-visit or -mixed")


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """One clear line (``parser.error``) for a bad size, repeat count or baseline directory."""
    check_sizes(parser, [args.size])
    check_repeat_and_baseline(parser, args)


def check_sizes(parser: argparse.ArgumentParser, sizes: list[str]) -> None:
    """One clear line (``parser.error``) for the first size that is not ``ROBOTSxTASKS-KIND``."""
    from launch_scripts.bench.scaling import parse_size

    for size in sizes:
        try:
            parse_size(size)
        except argparse.ArgumentTypeError as exc:
            parser.error(str(exc))


def check_repeat_and_baseline(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """One clear line (``parser.error``) for ``--repeat`` below 1 or a ``--baseline`` that is not
    a checkout of this repository."""
    if args.repeat < 1:
        parser.error(f"--repeat must be >= 1, got {args.repeat}")
    if args.baseline is not None and not os.path.isdir(os.path.join(args.baseline, "launch_scripts")):
        parser.error(f"--baseline {args.baseline!r} is not a checkout of this repository")


def code_environment(code_dir: str | None) -> tuple[dict[str, str], str | None]:
    """The environment and working directory of a fresh process that runs the code in
    ``code_dir`` (``None``: this code)."""
    env = dict(os.environ)
    if code_dir is None:
        return env, None
    env["PYTHONPATH"] = os.path.abspath(code_dir)
    return env, code_dir


def script_command(script: str, argv: list[str]) -> list[str]:
    """The command that runs the bench file ``script`` as ``__main__`` with ``sys.argv = argv``."""
    here = os.path.abspath(script)
    code = f"import runpy, sys; sys.argv = {argv!r}; runpy.run_path({here!r}, run_name='__main__')"
    return [sys.executable, "-c", code]


def run_child(script: str, argv: list[str], code_dir: str | None) -> dict[str, Any]:
    """Run the bench file ``script`` with ``argv`` in a fresh process on the code in ``code_dir``
    (``None``: this code); the last line it prints, as JSON."""
    env, cwd = code_environment(code_dir)
    done = subprocess.run(
        script_command(script, argv), env=env, cwd=cwd, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise SystemExit(f"{argv[0]}: the run on {code_dir or 'this code'} failed: {tail}")
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result
