"""The shuffled simulator runs the market tests use deliver in an order the transport can
produce: same-time frames of different links interleave at random, one link stays in order."""

from __future__ import annotations

import json
from collections import defaultdict

from tests.support.market_runs import run_shuffled, visit_only


def _deliveries(log: tuple[str, ...]) -> list[tuple[str, str, int]]:
    """(sender, recipient, the sender's message number) of every delivered frame, in order."""
    out = []
    for line in log:
        entry = json.loads(line)
        if entry.get("type") == "msg":
            out.append((entry["from"], entry["to"], int(entry["msg"]["msg_id"][1:])))
    return out


def test_a_shuffled_run_keeps_each_links_order_and_changes_the_interleaving() -> None:
    scenario = visit_only(8390, 2, 6, objective="makespan", multi_award=False, pipeline_rounds=False)
    plain = _deliveries(run_shuffled(scenario).log)
    for shuffle in range(4):
        got = _deliveries(run_shuffled(scenario, shuffle=shuffle).log)
        by_link: dict[tuple[str, str], list[int]] = defaultdict(list)
        for sender, recipient, number in got:
            by_link[(sender, recipient)].append(number)
        for link, numbers in by_link.items():
            assert numbers == sorted(numbers), f"{link} delivered out of order: {numbers}"
        # not vacuous: the frames of different links do come in another order
        assert got != plain
