"""The box-push replay bench: it records a run's solver calls and answers them on two checkouts."""

from __future__ import annotations

import pathlib

import pytest

from launch_scripts.bench.push_solver import main, record, replay

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_a_runs_calls_are_recorded_and_answered_the_same_again(tmp_path: pathlib.Path) -> None:
    path = str(tmp_path / "calls.pickle")
    count = record("3x8-mixed", 0, path)
    assert count > 0  # a mixed market asks the push solver
    first, again = replay(path, numpy_only=True), replay(path, numpy_only=True)
    assert first["digest"] == again["digest"]
    assert first["cpu"] > 0.0 and first["median"] > 0.0


def test_a_baseline_checkout_is_compared_plan_for_plan(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--size", "3x8-mixed", "--baseline", str(REPO), "--numpy", "--markdown"]) == 0
    out = capsys.readouterr().out
    assert "| code | CPU s | ms / call (median) | same plans |" in out
    assert "| baseline |" in out and out.count("| yes |") == 2
