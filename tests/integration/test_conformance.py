"""``meetmarket conformance``: the project's own agent keeps every rule; agents broken in one way
(``tests/support/broken_agent.py``) fail exactly the rules they break; bad templates are refused
in one line.  Real processes: the runner starts hubs, auctioneers and agents on loopback."""

from __future__ import annotations

import fcntl
import json
import shlex
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.testing.conformance import rules
from launch_scripts.testing.conformance.rules import RULE_IDS
from launch_scripts.testing.conformance.stage import StageOptions, stage
from launch_scripts.testing.conformance.template import AgentTemplate
from launch_scripts.testing.processes import child_env, meetmarket_argv

# One worker runs the whole module, and first (xdist's loadgroup deals the largest group out
# first): its tests mostly wait for the runs, whose processes keep the cores busy, while the
# other worker goes on with the rest of the suite; split across both workers, both could sit
# waiting on the runs' market timers at once, and a late start left a worker waiting alone at
# the end of the suite.
pytestmark = [pytest.mark.integration, pytest.mark.xdist_group("conformance")]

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


def report(code: int, stdout: str, stderr: str) -> tuple[int, dict[str, Any]]:
    """A ``meetmarket conformance ... --json`` run's exit code and its rules by id."""
    assert stdout.strip(), stderr
    return code, {rule["id"]: rule for rule in json.loads(stdout)["rules"]}


def statuses(rules: dict[str, Any], status: str) -> set[str]:
    return {rule_id for rule_id, rule in rules.items() if rule["status"] == status}


INSECURE_RULES = "announces,refuses-forged-frames,leaves-on-sigterm"
FLOOR_RULES = "honest-floor,prices,acknowledges-awards"
TRADE_FLOOR_RULES = "honest-trade-floor,prices,acknowledges-awards"
FAILING_RULES = "valid-route,honours-cancellation"
# Each run below is a real ``meetmarket conformance`` process.  They are independent and spend
# most of their wall time waiting on market timers (a broken agent makes the auctioneer hold its
# clock for the whole hold limit, again and again), so the module starts them all at once and
# each test waits for its own.  The worker that runs this module is blocked until the longest
# run ends, so ``--jobs`` per run is set for the runs to end together: the never-acking agent's
# rules mostly wait (eight of its thirteen take 40-60 s, nearly all of it the auctioneer holding
# its clock), so ten of them run side by side (two waves, about 75 s; at five, three waves and
# about 135 s); about two dozen rules side by side in all, whose start-ups cost less CPU than
# the 18 of before the hubs and auctioneers were forked (``launch_scripts/testing/forked.py``).
RUNS: dict[str, tuple[str, ...]] = {
    "never-acks": ("--agent", broken("never-acks"), "--jobs", "10"),
    "late-bids": ("--agent", broken("late-bids"), "--jobs", "4"),
    "teleports": ("--agent", broken("teleports"), "--jobs", "2"),
    "prices-early": ("--agent", broken("prices-early"), "--jobs", "2"),
    "dishonest-floor": ("--agent", broken("dishonest-floor"), "--rules", FLOOR_RULES, "--jobs", "1"),
    "dishonest-trade-floor": (
        "--agent",
        broken("dishonest-trade-floor"),
        "--rules",
        TRADE_FLOOR_RULES,
        "--jobs",
        "1",
    ),
    "marked-up-failure": ("--agent", broken("marked-up-failure"), "--rules", FAILING_RULES, "--jobs", "1"),
    "own": ("--agent", AGENT, "--jobs", "2"),
    "insecure": ("--agent", INSECURE_AGENT, "--insecure", "--rules", INSECURE_RULES, "--jobs", "1"),
}
RUN_TIMEOUT = 280.0
"""Wall seconds a test waits for its run (each rule's market is limited to 60 s)."""


class Runs:
    """The :data:`RUNS`, started together in ``directory``; :meth:`result` waits for one.

    The directory is shared by pytest-xdist's workers: the first to get here starts the runs, the
    others wait for their files (so a module split across workers does not start them twice).
    Each run writes ``NAME.out``, ``NAME.err`` and, when it ended, its exit code in ``NAME.rc``.
    """

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self._procs: list[subprocess.Popen[bytes]] = []
        directory.mkdir(parents=True, exist_ok=True)
        with (directory / "lock").open("w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if (directory / "started").exists():
                return
            for name, args in RUNS.items():
                argv = shlex.join(meetmarket_argv("conformance", *args, "--json"))
                out, err, rc = (shlex.quote(str(directory / f"{name}.{ext}")) for ext in ("out", "err", "rc"))
                script = f"{argv} > {out} 2> {err}; echo $? > {rc}.part && mv {rc}.part {rc}"
                self._procs.append(subprocess.Popen(["sh", "-c", script], env=child_env()))
            (directory / "started").touch()

    def result(self, name: str) -> tuple[int, dict[str, Any]]:
        rc = self.directory / f"{name}.rc"
        deadline = time.monotonic() + RUN_TIMEOUT
        while not rc.exists():
            assert time.monotonic() < deadline, f"the {name} run did not end in {RUN_TIMEOUT:g} s"
            time.sleep(0.2)
        out, err = (self.directory / f"{name}.{ext}" for ext in ("out", "err"))
        code = int(rc.read_text(encoding="utf-8"))
        return report(code, out.read_text(encoding="utf-8"), err.read_text(encoding="utf-8"))

    def stop(self) -> None:
        """Wait for the runs this worker started (one no test waited for, too: each ends by itself,
        its rules' markets being time-limited), killing only one that outlives :data:`RUN_TIMEOUT`."""
        for proc in self._procs:
            try:
                proc.wait(timeout=RUN_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, worker_id: str) -> Iterator[Runs]:
    # one directory for every xdist worker of this session (the base temp's parent is shared)
    base = tmp_path_factory.getbasetemp()
    started = Runs((base.parent if worker_id != "master" else base) / "conformance-runs")
    yield started
    started.stop()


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
def test_an_agent_that_fails_every_task_fails_the_route_rule(runs: Runs) -> None:
    """It reports each task failed (with a reason) as it starts it, so it never moves: the route
    rule has no route to check, which is the agent's failure, not a pass.  The cancellation rule
    never gets to cancel a task under way (the auctioneer withdrew them all first): blocked, and
    the auctioneer's withdrawals of its failed tasks count as no cancellation it breached."""
    code, rules = runs.result("marked-up-failure")
    assert rules["valid-route"]["status"] == "fail", json.dumps(rules, indent=1)
    assert "reported none of the 2 tasks it held done" in rules["valid-route"]["evidence"][0]
    assert rules["honours-cancellation"]["status"] == "blocked", json.dumps(rules, indent=1)
    assert code == 1


@pytest.mark.timeout(300)
def test_without_credentials_the_projects_agent_passes_too(runs: Runs) -> None:
    code, rules = runs.result("insecure")
    assert statuses(rules, "pass") == set(INSECURE_RULES.split(",")), json.dumps(rules, indent=1)
    assert code == 0


def test_an_agent_that_has_not_announced_itself_is_not_signalled(tmp_path: Path) -> None:
    """The SIGTERM rule's script on a real stage (hub, watcher) whose agent process is still
    starting, as one on a loaded machine may be for longer than the script's waits: it must not
    be signalled (it has no handler yet and would die of the signal, exit -15, which once failed
    the project's own agent) and the rule is blocked, not failed."""
    rule = next(r for r in rules.RULES if r.id == "leaves-on-sigterm")
    starting = AgentTemplate.parse(f"{PYTHON} -c 'import time; time.sleep(60)' {{id}}", insecure=True)
    with stage(tmp_path, rule.scenario, starting, StageOptions(insecure=True, timeout=1.0)) as s:
        s.start_agents()
        rule.script(s)
        verdict = rule.check(s.record())
        assert s.agents["r1"].process.poll() is None, "the starting agent was signalled"
    assert verdict.status == "blocked", verdict
    assert "did not announce itself" in verdict.evidence[0], verdict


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
