"""A bad flag of a piece started with ``--insecure`` is the only line it prints: every flag (the
scenario, ``--robots``, ``--kill``, the zenoh endpoints, the ledger) is checked before the
insecure warning.  Before, ``run --insecure --robots 500`` printed the warning and then the
``--robots`` error (the value was checked inside the swarm's start), and so did the hub, the
auctioneer and an agent for a ``--connect`` or ``--listen`` zenoh refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.support.cli_errors import INSECURE_WARNING, run_cli

RUN = ["run", "small", "--insecure", "--no-progress", "--quiet", "--timeout", "5"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ([*RUN, "--robots", "500"], "--robots must be at most 200, got 500"),
        ([*RUN, "--robots", "0"], "--robots must be at least 1"),
        ([*RUN, "--kill", "r9@3"], "--kill 'r9'"),
        (["run", "no-such-scenario.toml", "--insecure", "--timeout", "5"], "no-such-scenario.toml"),
        (["auctioneer", "--scenario", "small", "--insecure", "--connect", "bogus"], "--connect"),
        (["agent", "--id", "r1", "--scenario", "small", "--insecure", "--connect", "bogus"], "--connect"),
        (["hub", "--insecure", "--listen", "bogus"], "--listen"),
    ],
)
def test_a_bad_flag_is_the_only_line_printed(
    args: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = run_cli(args, capsys)
    assert code == 2, err
    assert INSECURE_WARNING not in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and needle in err, err


def test_an_auctioneer_ledger_that_is_not_one_is_the_only_line_printed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    state = tmp_path / "ledger.sqlite"
    state.write_bytes(b"not a database, not empty")
    code, err = run_cli(["auctioneer", "--scenario", "small", "--insecure", "--state", str(state)], capsys)
    assert code == 2 and INSECURE_WARNING not in err, err
    assert len(err.strip().splitlines()) == 1 and "ledger" in err, err
