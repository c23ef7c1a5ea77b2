"""The growth benchmark's pieces: size parsing, and one run measured in this process."""

from __future__ import annotations

import argparse

import pytest

from launch_scripts.bench.scaling import parse_size, run_once


def test_sizes_parse_and_get_the_market_benchmarks_world_for_their_task_count() -> None:
    size = parse_size("10x100-visit")
    assert (size.robots, size.tasks, size.mix, size.obstacles) == (10, 100, "visit", 30)
    assert parse_size("3x40-mixed").obstacles == 20
    for bad in ("10x100", "10-visit", "0x5-visit", "2x3-push"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_size(bad)


def test_one_run_reports_every_task_and_its_messages() -> None:
    run = run_once(parse_size("2x3-visit"), seed=0)
    assert run.tasks == 3 and run.done == 3
    assert run.messages > 3 and run.cpu > 0.0 and run.log_cpu >= 0.0 and run.bids >= 3
