"""``meetmarket conformance --agent "CMD"``: check a robot agent against the protocol's rules.

For each rule (:mod:`launch_scripts.testing.conformance.rules`) it starts a real hub and the
project's auctioneer on the rule's scenario (with a fresh set of credentials, as ``meetmarket
run`` does, unless ``--insecure``), runs ``CMD`` once per robot with ``{id}``, ``{connect}``,
``{scenario}`` and ``{keys}`` filled in, scripts the rule (invitations, forged frames, SIGTERM),
and prints a table: each rule, pass or fail, and the evidence of each failure.

Exit codes: 0 every rule passed; 1 some did not; 2 bad input (the template, ``--rules``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.testing.conformance.rules import RULE_IDS

    parser.add_argument(
        "--agent",
        required=True,
        metavar="CMD",
        help="the command that starts one robot, with {id}, {connect}, {scenario}, {keys}; e.g. "
        "'meetmarket agent --keys {keys} --id {id} --scenario {scenario} --stay'",
    )
    parser.add_argument(
        "--rules",
        default=None,
        metavar="A,B",
        help=f"run only these rules (default: all: {', '.join(RULE_IDS)})",
    )
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON (for CI)")
    parser.add_argument(
        "--insecure",
        action="store_true",
        help="no credentials: a plain hub on a unix socket ({keys} is then refused)",
    )
    parser.add_argument("--jobs", type=int, default=3, metavar="N", help="rules run side by side (default 3)")
    parser.add_argument(
        "--time-scale",
        type=float,
        default=10.0,
        metavar="X",
        help="market seconds per wall second of the auctioneer (default 10)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=60.0,
        metavar="S",
        help="wall seconds a rule's market may take (default 60)",
    )
    parser.add_argument(
        "--work-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="keep each rule's logs in DIR/<rule>/ (default: a private folder, removed)",
    )


def _fail(message: str) -> int:
    print(f"meetmarket conformance: error: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from launch_scripts.testing.conformance.rules import select
    from launch_scripts.testing.conformance.runner import all_passed, print_table, report_json, run_rules
    from launch_scripts.testing.conformance.stage import StageOptions
    from launch_scripts.testing.conformance.template import AgentTemplate, TemplateError

    try:
        template = AgentTemplate.parse(args.agent, insecure=args.insecure)
    except TemplateError as error:
        return _fail(str(error))
    try:
        rules = select(
            None if args.rules is None else [r.strip() for r in args.rules.split(",") if r.strip()]
        )
    except ValueError as error:
        return _fail(f"--rules: {error}")
    if not rules:
        return _fail("--rules names no rule")
    from launch_scripts.runtime.flag_ranges import seconds_problem, time_scale_problem

    problem = time_scale_problem("--time-scale", args.time_scale) or seconds_problem(
        "--timeout", args.timeout
    )
    if problem is not None:
        return _fail(problem)
    if args.jobs < 1:
        return _fail(f"--jobs must be at least 1, got {args.jobs}")
    if args.work_dir is not None:
        from launch_scripts.runtime.folders import folder_problem

        problem = folder_problem("--work-dir", args.work_dir, what="the rules' logs")
        if problem is not None:
            return _fail(problem)
    options = StageOptions(insecure=args.insecure, time_scale=args.time_scale, timeout=args.timeout)
    outcomes = run_rules(rules, template, options, jobs=args.jobs, work_dir=args.work_dir)
    if args.json:
        print(report_json(outcomes, template, options))
    else:
        print_table(outcomes)
    return 0 if all_passed(outcomes) else 1
