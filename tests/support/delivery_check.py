"""Exactly-once checks of a run under injected faults, read from what the run wrote (the
simulator's event log, the live robots' logs), not from the delivery code's own counters."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Any


def _teams(results: Mapping[str, Any]) -> dict[str, tuple[str, ...]]:
    return {t["id"]: tuple(t["team"]) for t in results["tasks"] if t["status"] == "done"}


def sim_log_problems(log: Iterable[str], results: Mapping[str, Any]) -> list[str]:
    """What breaks exactly-once in a simulated run's ``log``: a frame handed to a machine twice;
    a done task reported done by anyone but its final team, or twice by one robot; a task held
    by two teams at once (holding: from an accepted ack, as the auctioneer hears it, to the
    robot's done or failed report, its cancel or its accepted release)."""
    problems: list[str] = []
    handed: Counter[tuple[str, str, str]] = Counter()
    done_by: dict[str, Counter[str]] = {}
    offered: dict[tuple[str, str, str], tuple[str, ...]] = {}
    holders: dict[str, dict[str, tuple[str, ...]]] = {}
    for line in log:
        entry = json.loads(line)
        if entry["type"] != "msg":
            continue
        msg, to, sender = entry["msg"], entry["to"], entry["from"]
        handed[(to, sender, msg["msg_id"])] += 1
        kind = msg["kind"]
        if kind == "award":
            offered[(to, msg["task_id"], msg["auction_id"])] = tuple(msg["plan"]["robots"])
        elif kind == "award_ack" and msg["accepted"]:
            team = offered.get((sender, msg["task_id"], msg["auction_id"]))
            if team is not None:
                holders.setdefault(msg["task_id"], {})[sender] = team
        elif kind == "cancel":
            holders.get(msg["task_id"], {}).pop(to, None)
        elif kind == "release_ack" and msg["accepted"]:
            holders.get(msg["task_id"], {}).pop(sender, None)
        elif kind == "task_progress" and msg["status"] in ("done", "failed"):
            holders.get(msg["task_id"], {}).pop(sender, None)
            if msg["status"] == "done":
                done_by.setdefault(msg["task_id"], Counter())[sender] += 1
        task = msg.get("task_id")
        if task is not None and len(set(holders.get(task, {}).values())) > 1:
            problems.append(f"t={entry['t']}: {task} held by two teams {holders[task]}")
    problems += [f"{key} handed over {n} times" for key, n in handed.items() if n > 1]
    teams = _teams(results)
    for task, counts in done_by.items():
        if any(n > 1 for n in counts.values()):
            problems.append(f"{task} reported done twice by one robot: {dict(counts)}")
        if task in teams and set(counts) - set(teams[task]):
            problems.append(f"{task} done by {sorted(counts)}, its team is {teams[task]}")
    for task, team in teams.items():
        if set(done_by.get(task, {})) != set(team):
            problems.append(f"{task} is done by {team} but reported done by {sorted(done_by.get(task, {}))}")
    return problems


def robot_log_problems(robot_logs: Mapping[str, str], results: Mapping[str, Any]) -> list[str]:
    """The same for a live run, from each robot's JSON-lines log: every robot that committed to
    a done task and did not let go of it (``task_dropped``, ``task_traded_away``) is in its final
    team, and every member of that team holds it exactly once."""
    held: dict[str, Counter[str]] = {}
    for robot, text in robot_logs.items():
        for line in text.splitlines():
            try:
                entry = json.loads(line)
            except ValueError:
                continue  # a warning printed before logging was set up
            task = entry.get("task")
            if entry.get("event") == "committed":
                held.setdefault(task, Counter())[robot] += 1
            elif entry.get("event") in ("task_dropped", "task_traded_away"):
                held.setdefault(task, Counter())[robot] -= 1
    problems = []
    for task, team in _teams(results).items():
        holding = {robot: n for robot, n in held.get(task, Counter()).items() if n}
        if holding != dict.fromkeys(team, 1):
            problems.append(f"{task}: done by {team}, held at the end by {holding}")
    return problems
