"""The auctioneer's count of tasks per state (read by the checks after every event instead of a
walk over every task) equals a recount after every event it handles: in runs with a robot lost
and a task cancelled (warehouse), pair tasks and trades (coalition, 6 x 12 visit-only), with
same-time messages in several random orders."""

from __future__ import annotations

from collections import Counter
from typing import Any
from unittest import mock

import pytest

from auctioneer.auctioneer import Auctioneer
from auctioneer.lifecycle import TaskState
from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path
from tests.support.market_runs import run_shuffled, visit_only


def _recount(auctioneer: Auctioneer) -> Counter[TaskState]:
    return Counter(rec.state for rec in auctioneer._tasks.values())


@pytest.mark.parametrize("shuffle", [None, 1])
@pytest.mark.parametrize("name", ["warehouse", "coalition", "visits"])
def test_the_state_counts_match_a_recount_after_every_event(name: str, shuffle: int | None) -> None:
    if name == "visits":
        scenario = visit_only(3, 6, 12)
    else:
        scenario = load_scenario(resolve_scenario_path(name))
    real = Auctioneer.handle
    seen: set[TaskState] = set()

    def checked(self: Auctioneer, *args: Any) -> Any:
        actions = real(self, *args)
        assert +self._in_state == _recount(self)
        seen.update(_recount(self))
        return actions

    with mock.patch.object(Auctioneer, "handle", checked):
        result = run_shuffled(scenario, shuffle)
    assert result.finished
    assert {TaskState.OPEN, TaskState.DONE} <= seen  # the counts went through the run's states
