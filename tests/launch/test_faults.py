"""The fault injector's option grammar and its seeded draws (launch_scripts/drive/faults.py)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from launch_scripts.drive.faults import DELIVERED, FaultInjector, FaultPlan, FaultSpecError, parse_faults


def test_the_full_grammar_reads_back_what_it_describes() -> None:
    plan = parse_faults("drop=0.1,duplicate=0.1,delay=0.05:200ms,seed=7")
    assert plan == FaultPlan(drop=0.1, duplicate=0.1, delay=0.05, delay_bound=0.2, seed=7)
    assert parse_faults(plan.describe()) == plan
    assert parse_faults("delay=0.5:1.5s").delay_bound == 1.5
    assert parse_faults("drop=0") == FaultPlan()


@pytest.mark.parametrize(
    ("text", "named"),
    [
        ("drop=1.5", "'1.5'"),
        ("drop=-0.1", "'-0.1'"),
        ("drop=nan", "'nan'"),
        ("drop=lots", "'lots'"),
        ("drop=0.6,duplicate=0.6", "over 1"),
        ("delay=0.1:200", "'200'"),
        ("delay=0.1:-2ms", "'-2ms'"),
        ("delay=0.1:600s", "600"),
        ("seed=x", "'x'"),
        ("seed=-1", "seed"),
        ("loss=0.1", "'loss'"),
        ("drop", "'drop'"),
        ("drop=0.1,drop=0.2", "'drop'"),
        ("", "empty"),
    ],
)
def test_a_bad_value_is_one_error_naming_it(text: str, named: str) -> None:
    with pytest.raises(FaultSpecError) as caught:
        parse_faults(text)
    message = str(caught.value)
    assert named in message and "\n" not in message


def test_the_same_seed_and_stream_draw_the_same_fates() -> None:
    plan = parse_faults("drop=0.2,duplicate=0.2,delay=0.2:100ms,seed=3")
    first = [FaultInjector(plan, "r1").fate() for _ in range(1)]
    one, two, other = FaultInjector(plan, "r1"), FaultInjector(plan, "r1"), FaultInjector(plan, "r2")
    fates = [one.fate() for _ in range(500)]
    assert fates == [two.fate() for _ in range(500)] and fates[:1] == first
    assert fates != [other.fate() for _ in range(500)]


def test_fates_come_in_their_fractions() -> None:
    plan = parse_faults("drop=0.1,duplicate=0.2,delay=0.3:50ms,seed=11")
    injector = FaultInjector(plan, "x")
    fates = [injector.fate() for _ in range(20_000)]
    share = {name: count / len(fates) for name, count in injector.counts.items()}
    assert share == pytest.approx(
        {"dropped": 0.1, "duplicated": 0.2, "delayed": 0.3, "delivered": 0.4}, abs=0.015
    )
    assert all(0.0 <= f[0] <= 0.05 for f in fates if len(f) == 1 and f != DELIVERED)
    assert fates.count(()) == injector.counts["dropped"]


@pytest.mark.parametrize(
    "command",
    [
        ["simulate", "small"],
        ["run", "small", "--insecure"],
        ["auctioneer", "--scenario", "small", "--insecure"],
        ["agent", "--id", "r1", "--scenario", "small", "--insecure"],
    ],
    ids=lambda c: c[0],
)
def test_every_command_refuses_a_bad_value_in_one_line(command: list[str]) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", *command, "--faults", "drop=2"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--faults" in lines[0] and "'2'" in lines[0], done.stderr
