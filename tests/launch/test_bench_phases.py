"""The phase timer: its phases add up to the run, and it compares against another checkout."""

from __future__ import annotations

import pathlib

import pytest

from launch_scripts.bench.phases import PHASES, main, run_child

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_the_phases_of_one_run_add_up_to_at_most_its_cpu_time() -> None:
    run = run_child(None, "2x3-visit", 0)
    names = {p for p, *_ in PHASES}
    assert set(run["phases"]) <= names
    # every entry point of a visit-only run is reached; exclusive times never exceed the run's
    assert {"schedule insertion", "auctioneer", "gate: admit (decode, validate)"} <= set(run["phases"])
    assert 0.0 < sum(run["phases"].values()) <= run["total"] + 1e-6
    assert run["messages"] > 3


def test_a_baseline_checkout_is_measured_beside_this_code(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--size", "2x3-visit", "--baseline", str(REPO), "--markdown"]) == 0
    out = capsys.readouterr().out
    assert "| phase | CPU s baseline | CPU s this | baseline / this |" in out
    assert "| simulate |" in out
