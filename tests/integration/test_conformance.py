"""``meetmarket conformance``: the project's own agent keeps every rule; agents broken in one way
(``tests/support/broken_agent.py``) fail exactly the rules they break; bad templates are refused
in one line.  Real processes: the runner starts hubs, auctioneers and agents on loopback."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from typing import Any

import pytest

from launch_scripts.testing.conformance.rules import RULE_IDS
from launch_scripts.testing.processes import child_env, meetmarket_argv

pytestmark = pytest.mark.integration

PYTHON = shlex.quote(sys.executable)
# --stay: the agent waits for an auctioneer that went away (the restart rule) instead of leaving.
AGENT = f"{PYTHON} -m launch_scripts.cli agent --keys {{keys}} --id {{id}} --scenario {{scenario}} --stay"
INSECURE_AGENT = (
    f"{PYTHON} -m launch_scripts.cli agent --insecure --connect {{connect}} "
    "--id {id} --scenario {scenario}"
)


def broken(flaw: str) -> str:
    return (
        f"{PYTHON} -m tests.support.broken_agent {flaw} --keys {{keys}} --id {{id}} "
        "--scenario {scenario} --stay"
    )


def conformance(*args: str, timeout: float = 280) -> tuple[int, dict[str, Any]]:
    """Run ``meetmarket conformance ARGS --json``; its exit code and the rules by id."""
    done = subprocess.run(
        meetmarket_argv("conformance", *args, "--json"),
        capture_output=True,
        text=True,
        env=child_env(),
        timeout=timeout,
        check=False,
    )
    assert done.stdout.strip(), done.stderr
    report = json.loads(done.stdout)
    return done.returncode, {rule["id"]: rule for rule in report["rules"]}


def statuses(rules: dict[str, Any], status: str) -> set[str]:
    return {rule_id for rule_id, rule in rules.items() if rule["status"] == status}


@pytest.mark.timeout(300)
def test_the_projects_agent_keeps_every_rule() -> None:
    code, rules = conformance("--agent", AGENT)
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
    ],
)
def test_a_broken_agent_fails_exactly_the_rules_it_breaks(flaw: str, breaks: set[str]) -> None:
    code, rules = conformance("--agent", broken(flaw))
    assert statuses(rules, "fail") == breaks, json.dumps(rules, indent=1)
    assert not statuses(rules, "error"), json.dumps(rules, indent=1)
    for rule_id in breaks:
        assert rules[rule_id]["evidence"], rules[rule_id]
    assert code == 1


@pytest.mark.timeout(300)
def test_without_credentials_the_projects_agent_passes_too() -> None:
    subset = "announces,refuses-forged-frames,leaves-on-sigterm"
    code, rules = conformance("--agent", INSECURE_AGENT, "--insecure", "--rules", subset)
    assert statuses(rules, "pass") == set(subset.split(",")), json.dumps(rules, indent=1)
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
