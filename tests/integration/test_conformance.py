"""``meetmarket conformance``: the project's own agent keeps every rule; agents broken in one way
(``tests/support/broken_agent.py``) fail exactly the rules they break; bad templates are refused
in one line.  Real processes: the runner starts hubs, auctioneers and agents on loopback."""

from __future__ import annotations

import json
import subprocess
from typing import Any

import pytest

from launch_scripts.testing.conformance.rules import RULE_IDS
from launch_scripts.testing.processes import child_env, meetmarket_argv
from tests.support.conformance_runs import (
    AGENT,
    FLOOR_RULES,
    INSECURE_RULES,
    PYTHON,
    TRADE_FLOOR_RULES,
    Runs,
)

pytestmark = pytest.mark.integration


def statuses(rules: dict[str, Any], status: str) -> set[str]:
    return {rule_id for rule_id, rule in rules.items() if rule["status"] == status}


@pytest.fixture
def runs(conformance_runs: Runs | None) -> Runs:
    """The session's conformance runs (``tests/conftest.py`` starts them with its first test, so
    that their minutes of waiting on market timers overlap the rest of the suite)."""
    assert conformance_runs is not None  # this module's tests were selected
    return conformance_runs


@pytest.mark.timeout(300)
def test_the_projects_agent_keeps_every_rule(runs: Runs) -> None:
    code, rules = runs.result("own")
    assert set(rules) == set(RULE_IDS)
    assert statuses(rules, "pass") == set(RULE_IDS), json.dumps(rules, indent=1)
    assert code == 0


@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    ("flaw", "breaks"),
    [
        ("never-acks", {"acknowledges-awards"}),
        ("late-bids", {"bids-in-window"}),
        ("teleports", {"valid-route"}),
        ("prices-early", {"prices-after-award"}),
    ],
)
def test_a_broken_agent_fails_exactly_the_rules_it_breaks(runs: Runs, flaw: str, breaks: set[str]) -> None:
    code, rules = runs.result(flaw)
    assert set(rules) == set(RULE_IDS)
    assert statuses(rules, "fail") == breaks, json.dumps(rules, indent=1)
    assert not statuses(rules, "error"), json.dumps(rules, indent=1)
    for rule_id in breaks:
        assert rules[rule_id]["evidence"], rules[rule_id]
    assert code == 1


@pytest.mark.timeout(300)
@pytest.mark.parametrize(
    ("flaw", "rule", "selected"),
    [
        ("dishonest-floor", "honest-floor", FLOOR_RULES),
        ("dishonest-trade-floor", "honest-trade-floor", TRADE_FLOOR_RULES),
    ],
)
def test_an_agent_with_a_dishonest_floor_fails_the_floor_rule_alone(
    runs: Runs, flaw: str, rule: str, selected: str
) -> None:
    code, rules = runs.result(flaw)
    assert set(rules) == set(selected.split(","))
    assert statuses(rules, "fail") == {rule}, json.dumps(rules, indent=1)
    assert statuses(rules, "pass") == set(selected.split(",")) - {rule}, json.dumps(rules, indent=1)
    assert rules[rule]["evidence"]
    assert code == 1


@pytest.mark.timeout(300)
def test_without_credentials_the_projects_agent_passes_too(runs: Runs) -> None:
    code, rules = runs.result("insecure")
    assert statuses(rules, "pass") == set(INSECURE_RULES.split(",")), json.dumps(rules, indent=1)
    assert code == 0


@pytest.mark.parametrize(
    ("template", "flags", "says"),
    [
        ("", (), "--agent is empty"),
        (f"{PYTHON} -m launch_scripts.cli agent --scenario {{scenario}}", (), "has no {id}"),
        (f"{PYTHON} agent --id {{id}} --robot {{robot}}", (), "unknown placeholder {robot}"),
        (f"{PYTHON} agent --id {{id}} --x {{id", (), "bad braces"),
        (f"{PYTHON} agent --id {{id:>5}}", (), "no format spec"),
        ("'unclosed --id {id}", (), "cannot split"),
        ("no-such-program-here --id {id}", (), "program 'no-such-program-here' not found"),
        (AGENT, ("--insecure",), "uses {keys}, but --insecure"),
        (AGENT, ("--rules", "announces,nonsense"), "unknown rule 'nonsense'"),
    ],
)
def test_a_bad_command_or_rule_is_refused_in_one_line(
    template: str, flags: tuple[str, ...], says: str
) -> None:
    done = subprocess.run(
        meetmarket_argv("conformance", "--agent", template, *flags),
        capture_output=True,
        text=True,
        env=child_env(),
        timeout=60,
        check=False,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], done.stderr
