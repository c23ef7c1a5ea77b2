"""Run the ``meetmarket`` CLI in-process and check that it refused its input in one line."""

from __future__ import annotations

import pytest

from launch_scripts.cli import main

INSECURE_WARNING = "running without credentials"
"""The warning line a piece started with ``--insecure`` prints once its flags are checked."""


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """The exit code of ``meetmarket ARGS`` and what it printed on stderr."""
    try:
        code = main(args)
    except SystemExit as exc:  # argparse reports bad flags this way
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def assert_one_line(code: int, err: str, *needles: str) -> None:
    """Exit code 2, no traceback, and one line on stderr (besides the ``--insecure`` warning)
    holding every one of ``needles``."""
    assert code == 2, err
    assert "Traceback" not in err
    lines = [line for line in err.strip().splitlines() if INSECURE_WARNING not in line]
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"
