"""Run conformance rules against an agent command, in parallel, and report them.

Each rule runs in its own folder with its own hub, auctioneer and agent processes (nothing is
shared, so rules run side by side: ``jobs`` at a time).  A rule whose run could not be set up
(the hub did not start, the agent command failed to launch) is an ``error``, never a pass.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from launch_scripts.testing.conformance.rules import Rule, Verdict
from launch_scripts.testing.conformance.stage import StageOptions, stage
from launch_scripts.testing.conformance.template import AgentTemplate
from launch_scripts.testing.forked import ForkHost


@dataclass(frozen=True, slots=True)
class Outcome:
    """One rule's verdict (``status`` also ``error``: the run could not be set up), its wall
    seconds and the folder its logs were in."""

    rule: Rule
    status: str
    evidence: tuple[str, ...]
    seconds: float
    directory: Path


def run_rule(
    rule: Rule,
    template: AgentTemplate,
    options: StageOptions,
    directory: Path,
    agent_flags: tuple[str, ...] = (),
    host: ForkHost | None = None,
) -> Outcome:
    """Run one rule in ``directory``: its stage, its script, the market to its end, the check
    (the stage's hub and auctioneers forked from ``host``, if given)."""
    began = time.monotonic()
    try:
        with stage(
            directory,
            rule.scenario,
            template,
            options,
            raw_robots=rule.raw_robots,
            agent_flags=agent_flags,
            host=host,
        ) as s:
            s.start_auctioneer(*(s.auctioneer_state_flags() if rule.keeps_state else ()))
            s.start_agents()
            rule.script(s)
            s.finish()
            verdict: Verdict = rule.check(s.record())
    except (RuntimeError, TimeoutError, OSError, ValueError) as error:  # ForkHostError too
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        return Outcome(rule, "error", (first,), time.monotonic() - began, directory)
    return Outcome(rule, verdict.status, verdict.evidence, time.monotonic() - began, directory)


def run_rules(
    rules: Sequence[Rule],
    template: AgentTemplate,
    options: StageOptions,
    *,
    jobs: int = 3,
    work_dir: Path | None = None,
    agent_flags: tuple[str, ...] = (),
) -> list[Outcome]:
    """Every rule of ``rules``, ``jobs`` at a time, in registry order.  Each rule's processes log
    into ``work_dir/<rule id>/`` (kept), or into a private folder under /tmp removed afterwards
    (unix socket paths must stay short).  The rules' hubs and auctioneers are forked from one
    :class:`~launch_scripts.testing.forked.ForkHost` (loaded once for all of them)."""

    def one(rule: Rule) -> Outcome:
        if work_dir is not None:
            directory = work_dir / rule.id
            directory.mkdir(parents=True, exist_ok=True)
            return run_rule(rule, template, options, directory, agent_flags, host)
        directory = Path(tempfile.mkdtemp(prefix="mmc-", dir="/tmp"))
        try:
            return run_rule(rule, template, options, directory, agent_flags, host)
        finally:
            shutil.rmtree(directory, ignore_errors=True)

    with ForkHost() as host, ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        return list(pool.map(one, rules))


def all_passed(outcomes: Sequence[Outcome]) -> bool:
    return bool(outcomes) and all(o.status == "pass" for o in outcomes)


def report_json(outcomes: Sequence[Outcome], template: AgentTemplate, options: StageOptions) -> str:
    """The outcomes as one JSON document (for CI)."""
    doc: dict[str, Any] = {
        "agent": template.text,
        "insecure": options.insecure,
        "time_scale": options.time_scale,
        "passed": all_passed(outcomes),
        "rules": [
            {
                "id": o.rule.id,
                "description": o.rule.description,
                "status": o.status,
                "evidence": list(o.evidence),
                "seconds": round(o.seconds, 2),
            }
            for o in outcomes
        ],
    }
    return json.dumps(doc, indent=2)


def print_table(outcomes: Sequence[Outcome], console: Any = None) -> None:
    """The rules, pass/fail, and the evidence of each that did not pass."""
    from rich import box
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from launch_scripts.evaluation.results import printable

    console = console or Console()
    table = Table(title="conformance", title_justify="left", box=box.SIMPLE_HEAD)
    table.add_column("rule")
    table.add_column("result")
    table.add_column("evidence", overflow="fold")
    style = {"pass": "green", "fail": "red", "blocked": "yellow", "error": "red"}
    for o in outcomes:
        table.add_row(
            o.rule.id,
            f"[{style.get(o.status, '')}]{o.status}[/]",
            # evidence quotes the agent's own words: plain text, never markup or escapes
            Text("\n".join(printable(line) for line in o.evidence)) if o.evidence else o.rule.description,
        )
    console.print(table)
    passed = sum(o.status == "pass" for o in outcomes)
    console.print(f"{passed} of {len(outcomes)} rules passed")
