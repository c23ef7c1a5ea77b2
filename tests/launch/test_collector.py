"""``simulate`` holds the cyclic garbage collector off for its run and gives it back as it was."""

from __future__ import annotations

import gc
import sys
from collections.abc import Iterator
from typing import Any

import pytest

from launch_scripts.drive.collector import collector_paused
from launch_scripts.drive.sim import simulate
from launch_scripts.scenario.generate import generate_scenario


def _in_a_run() -> bool:
    """Whether a simulation's event loop is on the stack (an event being processed)."""
    frame = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "_step" and "drive" in frame.f_code.co_filename:
            return True
        frame = frame.f_back  # type: ignore[assignment]
    return False


@pytest.fixture
def collections() -> Iterator[list[tuple[int, bool]]]:
    """The collections that ran while the test runs: the generation, and whether it was inside
    a simulation's event loop."""
    ran: list[tuple[int, bool]] = []

    def seen(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            ran.append((info["generation"], _in_a_run()))

    gc.callbacks.append(seen)
    was = gc.isenabled()
    gc.enable()
    try:
        yield ran
    finally:
        gc.callbacks.remove(seen)
        if not was:
            gc.disable()


def _cycles(n: int) -> None:
    for _ in range(n):
        a: list[Any] = []
        a.append(a)


def test_no_automatic_collection_inside_and_again_after(collections: list[tuple[int, bool]]) -> None:
    with collector_paused():
        collections.clear()  # one may have run on the way in
        assert not gc.isenabled()
        _cycles(50_000)  # far past the first generation's threshold
        inside = list(collections)
    assert inside == []
    assert gc.isenabled()
    _cycles(50_000)
    assert collections  # automatic collection is back


def test_a_disabled_collector_stays_disabled() -> None:
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_the_collector_is_back_when_the_block_raises() -> None:
    assert gc.isenabled()
    with pytest.raises(RuntimeError), collector_paused():
        raise RuntimeError("boom")
    assert gc.isenabled()


def test_simulate_runs_without_automatic_collection_and_restores_it(
    collections: list[tuple[int, bool]],
) -> None:
    thresholds = gc.get_threshold()
    scenario = generate_scenario(1, 4, 8)
    gc.collect()  # counts start at zero: none is due on the way in
    outcome = simulate(scenario)  # many thousand allocations
    assert outcome.finished
    assert not [inside for _, inside in collections if inside]
    assert gc.isenabled() and gc.get_threshold() == thresholds
