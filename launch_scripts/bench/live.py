"""Benchmark of the live swarm: ``python -m launch_scripts.bench.live [--robots 10 20 50]``.

For each robot count N it runs a generated market (N robots, N visit tasks in a 40 × 30 m
warehouse, sequential clearing, one award per round) with the real processes of
``meetmarket run`` (hub, auctioneer, one OS process per robot), kills one robot with ``kill -9``
as soon as it is mid-task (started, not done), and prints one table row:

- announce-to-award latency: from the auctioneer's put of a call for bids (the wall time of its
  ``round_open`` log line) to each award of that round as seen by the launcher's session at the
  hub (median, p99), against the configured bid window — the baseline the latency cannot beat;
  the ratio is reported.  "hub median" measures from the call as seen at the hub instead (after
  the router fanned it out to every robot); "deadline->award" from the round's deadline on the
  market clock to its award seen at the hub: the cost of closing a round (timer wake-up,
  clearing, the award's trip);
- tasks allocated per second (awards / wall seconds from the first call to the last award);
- messages per task (every message put in the swarm, seen at the hub, / tasks);
- memory of each robot process (psutil, sampled about once a second while the market runs, the
  largest sample per process): the median over the robot processes of RSS (and the largest RSS),
  PSS and USS, since RSS counts the shared library pages (and, for robots forked from the robot
  host, the host's pages) every process maps; PSS shares them out, USS is the process's own;
- from stopping another robot with SIGSTOP (hung, socket open) to the hub seeing its token
  vanish: the zenoh lease (1 s) at work;
- from the ``kill -9`` to the hub seeing the token vanish, to the first call for bids that
  offers one of the dead robot's tasks again, and to the first re-award of one of them (with
  sequential clearing that may take several rounds: one award per round);
- start-up: wall seconds from launch to the market clock.

Every run has credentials (``meetmarket run``'s default: mTLS to the hub, its access control,
the application's checks).  ``--compare-insecure`` runs each robot count twice in a row, with
and without credentials (``--insecure``: plain unix socket, no access control; the application's
checks still run), and prints the cost of authentication as the ratio of the two.

``--auctioneer-restart`` does for the auctioneer what ``--hub-restart`` (below) does for the hub: a clean
run, and one whose auctioneer
is killed with ``kill -9`` once a third of the tasks were awarded (``meetmarket run`` restarts it
from its ledger, and it resumes the run); it prints from the kill to the new auctioneer process,
from that restart to the first award of the resumed run (seen at the hub), and the throughput
(tasks allocated per second), wall time and makespan of the restarted run over the clean one.

``--hub-restart`` instead runs each robot count twice in a row, neither with robot kills, the
tasks released one every two bid windows (so awards go on all run long): a clean run, and one
whose hub gets ``kill -9`` once a third of the tasks are awarded (``meetmarket
run`` restarts it on the same address with the same credentials; every client reconnects by
itself).  It prints, from the hub's kill to its restart by the launcher and from the restart
to the first award after it (the run resumed), and the restarted run's throughput (tasks
awarded per second, first call to last award), wall time and makespan (market s to the last
task done) over the clean run's.

Goals: median latency <= window + 20 ms at 20 robots; 50 robot processes at <= 60 MB
RSS each.  Nothing here asserts; it measures and prints.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import random
import signal
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BASE = """
name = "bench"
seed = {seed}
[world]
bounds = [0, 0, 40, 30]
clearance = 0.3
obstacles = [
  [[6, 6], [12, 6], [12, 9], [6, 9]],
  [[16, 6], [22, 6], [22, 9], [16, 9]],
  [[26, 6], [32, 6], [32, 9], [26, 9]],
  [[6, 18], [12, 18], [12, 21], [6, 21]],
  [[16, 18], [22, 18], [22, 21], [16, 21]],
  [[26, 18], [32, 18], [32, 21], [26, 21]],
]
[[robots]]
id = "r1"
position = [1, 1]
speed = 1.0
[market]
objective = "makespan"
clearing = "sequential"
team_bids = false
bid_window = {window}
ack_timeout = 2.0
"""


def bench_scenario(
    robots: int, tasks: int, window: float, seed: int, folder: Path, release_every: float = 0.0
) -> Path:
    """A generated scenario file: ``robots`` robots, ``tasks`` visits at free seeded spots, the
    ``i``-th released at ``i * release_every`` market seconds."""
    from launch_scripts.scenario.robot_count import scenario_with_robot_count
    from launch_scripts.scenario.schema import load_scenario, scenario_from_dict

    base_path = folder / "base.toml"
    base_path.write_text(BASE.format(seed=seed, window=window))
    scenario = scenario_with_robot_count(load_scenario(base_path), robots)
    rng = random.Random(seed)
    world = scenario.world
    spots: list[tuple[float, float]] = []
    while len(spots) < tasks:
        point = (round(rng.uniform(0.5, 39.5), 2), round(rng.uniform(0.5, 29.5), 2))
        if world.is_free(point):
            spots.append(point)
    text = scenario.to_toml()
    for i, (x, y) in enumerate(spots, 1):
        text += f'\n[[tasks]]\nid = "v{i}"\nkind = "visit"\nlocation = [{x}, {y}]\n'
        if release_every > 0:
            text += f"release_at = {round((i - 1) * release_every, 3)}\n"
    path = folder / f"bench-{robots}.toml"
    path.write_text(text)
    import tomllib

    scenario_from_dict(tomllib.loads(text), source=str(path))  # fail here, not in 50 processes
    return path


@dataclass
class MemorySampler:
    """Samples the memory of the robot processes while the run goes on (MB)."""

    every: float = 1.0
    rss: dict[int, float] = field(default_factory=dict)
    pss: dict[int, float] = field(default_factory=dict)
    uss: dict[int, float] = field(default_factory=dict)
    _last: float = 0.0

    def sample(self, pids: list[int]) -> None:
        import psutil

        if time.monotonic() - self._last < self.every:
            return
        self._last = time.monotonic()
        for pid in pids:
            try:
                info = psutil.Process(pid).memory_full_info()
            except (psutil.Error, OSError):
                continue
            mb = 1024.0 * 1024.0
            self.rss[pid] = max(self.rss.get(pid, 0.0), info.rss / mb)
            self.pss[pid] = max(self.pss.get(pid, 0.0), getattr(info, "pss", 0.0) / mb)
            self.uss[pid] = max(self.uss.get(pid, 0.0), info.uss / mb)


@dataclass
class Row:
    processes: str
    robots: int
    tasks: int
    window_ms: float
    median_ms: float | None
    hub_median_ms: float | None
    close_median_ms: float | None
    """From a round's deadline (on the market clock) to its award seen at the hub."""
    close_p99_ms: float | None
    """From the call for bids as *seen at the hub* (after its fan-out to every robot)."""
    p99_ms: float | None
    tasks_per_s: float | None
    messages_per_task: float
    rss_mb: float | None
    rss_max_mb: float | None
    pss_mb: float | None
    uss_mb: float | None
    kill_to_lost_ms: float | None
    hang_to_lost_ms: float | None
    kill_to_reaward_ms: float | None
    kill_to_offer_ms: float | None
    startup_s: float | None
    wall_s: float
    done: int
    late_bids: int
    security: str = "mTLS+ACL"
    clock: str = "hold"
    rounds: int = 0
    failed: int = 0
    makespan: float | None = None
    """Market seconds to the last task done (the results' ``makespan``)."""
    hub_killed: bool = False
    hub_kill_to_restart_ms: float | None = None
    """From the hub's ``kill -9`` to the launcher's restart of it."""
    hub_restart_to_award_ms: float | None = None
    """From the hub's restart to the first award seen after it: the run resumed."""
    auctioneer_kill_to_restart_ms: float | None = None
    """From the auctioneer's ``kill -9`` to the launcher starting it again on its ledger."""
    auctioneer_restart_to_award_ms: float | None = None
    """From that restart to the first award of the resumed run seen at the hub."""


def run_one(
    robots: int,
    tasks: int,
    window: float,
    time_scale: float,
    seed: int,
    keep_logs: Path | None = None,
    processes: str = "zygote",
    insecure: bool = False,
    free_clock: bool = False,
    kill_robots: bool = True,
    kill_hub_after: float | None = None,
    release_every: float = 0.0,
    kill_auctioneer_after: float | None = None,
) -> Row:
    """One run; ``kill_hub_after`` (a fraction of the tasks): ``kill -9`` the hub once that many
    tasks were awarded, ``kill_auctioneer_after`` the same for the auctioneer; ``release_every``
    (market s) spreads the tasks' releases."""
    from launch_scripts.swarm.launcher import Kill, SwarmOptions, percentile, run_swarm

    with tempfile.TemporaryDirectory(prefix="mmb-") as tmp:
        folder = Path(tmp)
        path = bench_scenario(robots, tasks, window, seed, folder, release_every)
        memory = MemorySampler()
        started = time.time()
        clock_seen: list[float] = []
        hub_kill: list[float] = []
        hub_restart: list[float] = []
        auctioneer_kill: list[float] = []

        def on_update(watch: Any, scenario: Any) -> None:
            if watch.clock is not None and not clock_seen:
                clock_seen.append(time.time())
            awarded = len({a.task_id for a in watch.awards})
            if kill_hub_after is not None and not hub_kill and awarded >= kill_hub_after * tasks:
                hub = watch.children["hub"]
                hub_kill.append(time.time())
                hub.signal(signal.SIGKILL)
            if (
                kill_auctioneer_after is not None
                and not auctioneer_kill
                and awarded >= kill_auctioneer_after * tasks
            ):
                auctioneer_kill.append(time.time())
                watch.children["auctioneer"].signal(signal.SIGKILL)
            robot_pids = []
            for robot_id in scenario.robot_ids:
                child = watch.children.get(robot_id)
                if child is not None and child.running():
                    with contextlib.suppress(AssertionError):
                        robot_pids.append(child.pid)
            memory.sample(robot_pids)

        options = SwarmOptions(
            scenario_path=path,
            time_scale=time_scale,
            # the first robot mid-task is killed, the next one hung (SIGSTOP: only its lease
            # gives it away)
            kills=(Kill("*", None), Kill("*", None, hang=True)) if kill_robots else (),
            wait_robots=300.0,
            robot_processes=processes,
            timeout=900.0,
            log_dir=(
                keep_logs / f"n{robots}{'-insecure' if insecure else ''}{'-hub' if kill_hub_after else ''}"
            )
            if keep_logs
            else folder / "logs",
            insecure=insecure,
            free_clock=free_clock,
        )

        def on_event(text: str) -> None:
            if text.startswith("hub died") and not hub_restart:
                hub_restart.append(time.time())

        outcome = run_swarm(options, on_update=on_update, on_event=on_event)
        wall = time.time() - started
        watch = outcome.watch
        hub_latencies = sorted(watch.latencies())
        sent = announce_times(outcome.log_dir / "auctioneer.log")
        latencies = sorted(a.wall - sent[a.auction_id] for a in watch.awards if a.auction_id in sent)
        clock = watch.clock
        # On a held clock a round's deadline is its opening instant, when the clock stopped.
        closing = sorted(
            a.wall - clock.wall_time(watch.deadlines[a.auction_id])
            for a in watch.awards
            if clock is not None and free_clock and a.auction_id in watch.deadlines
        )
        awards = watch.awards
        first_call = min(watch.announced.values()) if watch.announced else None
        rate = None
        if awards and first_call is not None:
            span = max(a.wall for a in awards) - first_call
            rate = len({a.task_id for a in awards}) / span if span > 0 else None
        victims = [c for c in outcome.children.values() if c.killed_at is not None]
        victim = next((c.name for c in victims if not c.hung), "-")
        hung = next((c.name for c in victims if c.hung), None)
        killed = outcome.children[victim].killed_at if victim != "-" else None
        lost = watch.lost.get(victim)
        reawards = [r for r in watch.reawards() if victim in r["from"]]
        kill_to_reaward = kill_to_offer = None
        if killed is not None and reawards:
            kill_to_reaward = (min(r["wall"] for r in reawards) - killed) * 1000
        if killed is not None:
            held = watch.held_by(victim, killed)
            offers = [w for w, _, ids in watch.calls if w > killed and held & set(ids)]
            if offers:
                kill_to_offer = (min(offers) - killed) * 1000
        alive_pids = [pid for pid in memory.rss if pid != outcome.pids.get(victim)]
        rss = [memory.rss[p] for p in alive_pids]
        results = outcome.results
        statuses = [t["status"] for t in results["tasks"]]
        after_restart = [a.wall for a in awards if hub_restart and a.wall > hub_restart[0]]
        restarted = [float(r["wall"]) for r in watch.auctioneer_restarts]
        after_resume = [a.wall for a in awards if restarted and a.wall > restarted[0]]
        return Row(
            processes=processes,
            robots=robots,
            tasks=tasks,
            window_ms=window * 1000,
            median_ms=percentile(latencies, 50) * 1000 if latencies else None,
            p99_ms=percentile(latencies, 99) * 1000 if latencies else None,
            hub_median_ms=percentile(hub_latencies, 50) * 1000 if hub_latencies else None,
            close_median_ms=percentile(closing, 50) * 1000 if closing else None,
            close_p99_ms=percentile(closing, 99) * 1000 if closing else None,
            tasks_per_s=rate,
            messages_per_task=sum(watch.messages.values()) / max(1, tasks),
            rss_mb=statistics.median(rss) if rss else None,
            rss_max_mb=max(rss) if rss else None,
            pss_mb=statistics.median(memory.pss[p] for p in alive_pids) if alive_pids else None,
            uss_mb=statistics.median(memory.uss[p] for p in alive_pids) if alive_pids else None,
            kill_to_lost_ms=None if killed is None or lost is None else (lost - killed) * 1000,
            hang_to_lost_ms=_delay_ms(outcome.children[hung].killed_at, watch.lost.get(hung))
            if hung
            else None,
            kill_to_reaward_ms=kill_to_reaward,
            kill_to_offer_ms=kill_to_offer,
            startup_s=clock_seen[0] - started if clock_seen else None,
            wall_s=wall,
            done=statuses.count("done"),
            late_bids=late_bids(results),
            security="insecure" if insecure else "mTLS+ACL",
            clock="free" if free_clock else "hold",
            rounds=int(results.get("rounds", 0)),
            failed=statuses.count("failed"),
            makespan=results.get("makespan"),
            hub_killed=bool(hub_kill),
            hub_kill_to_restart_ms=_delay_ms(hub_kill[0], hub_restart[0])
            if hub_kill and hub_restart
            else None,
            hub_restart_to_award_ms=_delay_ms(hub_restart[0], min(after_restart)) if after_restart else None,
            auctioneer_kill_to_restart_ms=_delay_ms(auctioneer_kill[0], restarted[0])
            if auctioneer_kill and restarted
            else None,
            auctioneer_restart_to_award_ms=_delay_ms(restarted[0], min(after_resume))
            if after_resume
            else None,
        )


LATE = ("late_bid", "late_team_reply", "closed_auction")
"""Refusals of bids and team replies that came after their round had cleared."""


def late_bids(results: dict[str, Any]) -> int:
    return sum(n for reason, n in results.get("refusals", {}).items() if reason in LATE)


def announce_times(log: Path) -> dict[str, float]:
    """auction id -> Unix time the auctioneer sent its call for bids (its ``round_open`` line,
    logged right after the put)."""
    out: dict[str, float] = {}
    for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
        if '"round_open"' not in line:
            continue
        try:
            item = json.loads(line)
        except ValueError:
            continue
        out.setdefault(item["auction"], float(item["wall"]))
    return out


def _delay_ms(start: float | None, end: float | None) -> float | None:
    return None if start is None or end is None else (end - start) * 1000


def _fmt(value: float | None, digits: int = 0) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{digits}f}"


COLUMNS = (
    "security",
    "clock",
    "processes",
    "robots",
    "tasks",
    "window ms",
    "median ms",
    "p99 ms",
    "hub median ms",
    "median/window",
    "deadline->award ms (p99)",
    "tasks/s",
    "msgs/task",
    "RSS MB (max)",
    "PSS MB",
    "USS MB",
    "kill->lost ms",
    "hang->lost ms",
    "kill->re-offer ms",
    "kill->re-award ms",
    "startup s",
    "wall s",
    "rounds",
    "done",
    "failed",
    "late bids",
)


def table_rows(rows: list[Row]) -> list[list[str]]:
    out = []
    for r in rows:
        ratio = None if r.median_ms is None else r.median_ms / r.window_ms
        out.append(
            [
                r.security,
                r.clock,
                r.processes,
                str(r.robots),
                str(r.tasks),
                _fmt(r.window_ms),
                _fmt(r.median_ms, 1),
                _fmt(r.p99_ms, 1),
                _fmt(r.hub_median_ms, 1),
                _fmt(ratio, 3),
                f"{_fmt(r.close_median_ms, 1)} ({_fmt(r.close_p99_ms, 1)})",
                _fmt(r.tasks_per_s, 2),
                _fmt(r.messages_per_task, 1),
                f"{_fmt(r.rss_mb)} ({_fmt(r.rss_max_mb)})",
                _fmt(r.pss_mb),
                _fmt(r.uss_mb),
                _fmt(r.kill_to_lost_ms, 1),
                _fmt(r.hang_to_lost_ms),
                _fmt(r.kill_to_offer_ms),
                _fmt(r.kill_to_reaward_ms),
                _fmt(r.startup_s, 1),
                _fmt(r.wall_s, 1),
                str(r.rounds),
                f"{r.done}/{r.tasks}",
                str(r.failed),
                str(r.late_bids),
            ]
        )
    return out


def print_table(rows: list[Row]) -> None:
    """A Markdown table (pastes into a note as is)."""
    body = table_rows(rows)
    widths = [max(len(c), *(len(row[i]) for row in body)) for i, c in enumerate(COLUMNS)]
    line = "| " + " | ".join(c.rjust(w) for c, w in zip(COLUMNS, widths, strict=True)) + " |"
    print(line)
    print("|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|")
    for row in body:
        print("| " + " | ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) + " |")
    sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, nargs="*", default=[10, 20, 50])
    parser.add_argument("--free-clock", action="store_true", help="run the swarms on the free clock")
    parser.add_argument(
        "--warehouse",
        type=int,
        nargs="*",
        default=[],
        metavar="N",
        help="also run `meetmarket run warehouse --robots N` for these N, on the held and the free "
        "clock, against `simulate` (rounds, late bids, failures)",
    )
    parser.add_argument("--tasks-per-robot", type=float, default=1.0)
    parser.add_argument("--window", type=float, default=0.2, help="bid window (wall s)")
    parser.add_argument("--time-scale", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--baseline-spawn",
        type=int,
        nargs="*",
        default=[],
        metavar="N",
        help="also run these robot counts with one `meetmarket agent` subprocess per robot "
        "(the spawn baseline for start-up time and memory)",
    )
    parser.add_argument(
        "--keep-logs",
        type=Path,
        default=None,
        metavar="DIR",
        help="keep every process's log under DIR/n<robots>/",
    )
    parser.add_argument(
        "--hub-restart",
        action="store_true",
        help="instead, run every robot count clean and with the hub killed and restarted mid-run "
        "(no robot kills in either), and print the restart's cost as ratios",
    )
    parser.add_argument(
        "--auctioneer-restart",
        action="store_true",
        help="instead, run every robot count clean and with the auctioneer killed and restarted "
        "from its ledger mid-run (no robot kills in either), and print the restart's cost",
    )
    parser.add_argument(
        "--compare-insecure",
        action="store_true",
        help="run every robot count also without credentials, right after, and print the ratio",
    )
    args = parser.parse_args(argv)
    rows = []
    runs = [(n, "zygote", False) for n in args.robots]
    if args.compare_insecure:
        runs = [(n, "zygote", insecure) for n in args.robots for insecure in (True, False)]
    runs += [(n, "spawn", False) for n in args.baseline_spawn]
    if args.hub_restart or args.auctioneer_restart:
        runs = []  # its own pair of runs per robot count instead
    for n, processes, insecure in runs:
        tasks = max(1, round(n * args.tasks_per_robot))
        how = "without credentials" if insecure else "with credentials"
        print(f"running {n} robots ({processes}, {how}), {tasks} tasks ...", file=sys.stderr, flush=True)
        rows.append(
            run_one(
                n,
                tasks,
                args.window,
                args.time_scale,
                args.seed,
                args.keep_logs,
                processes,
                insecure,
                free_clock=args.free_clock,
            )
        )
        print_table(rows)
    if args.compare_insecure:
        print_auth_cost(rows)
    for piece, wanted in (("hub", args.hub_restart), ("auctioneer", args.auctioneer_restart)):
        if not wanted:
            continue
        pairs = []
        for n in args.robots:
            tasks = max(1, round(n * args.tasks_per_robot))
            pair = []
            for kill in (None, HUB_KILL_AFTER):
                what = f"the {piece} killed and restarted" if kill else "a clean run"
                print(f"running {n} robots, {tasks} tasks: {what} ...", file=sys.stderr, flush=True)
                pair.append(
                    run_one(
                        n,
                        tasks,
                        args.window,
                        args.time_scale,
                        args.seed,
                        args.keep_logs,
                        kill_robots=False,
                        kill_hub_after=kill if piece == "hub" else None,
                        kill_auctioneer_after=kill if piece == "auctioneer" else None,
                        # one task every two rounds: awards go on all run long, so there is
                        # one to wait for after the restart
                        release_every=2 * args.window * args.time_scale,
                    )
                )
            pairs.append((pair[0], pair[1]))
        print_restart(pairs, piece)
    if args.warehouse:
        warehouse_rows(args.warehouse, ["hold", "free"], 10.0)
    return 0


WAREHOUSE_COLUMNS = (
    "robots",
    "clock",
    "rounds",
    "late bids",
    "failed",
    "done",
    "makespan s",
    "simulate s",
    "live / sim",
    "teams differing",
    "re-auctions (robots lost)",
    "wall s",
    "held wall s",
    "hold overruns",
    "load",
)


def warehouse_rows(counts: list[int], clocks: list[str], time_scale: float) -> list[list[str]]:
    """``meetmarket run warehouse --robots N`` for each N and clock, against ``simulate`` of the
    same scenario in the same run: rounds, late bids, failed tasks, makespans."""
    from launch_scripts.bench.tables import print_table as rich_table
    from launch_scripts.drive.sim import simulate
    from launch_scripts.scenario.robot_count import scenario_with_robot_count
    from launch_scripts.scenario.schema import load_scenario, resolve_scenario_path
    from launch_scripts.swarm.launcher import SwarmError, SwarmOptions, run_swarm

    path = resolve_scenario_path("warehouse")
    rows: list[list[str]] = []
    for n in counts:
        sim: dict[str, Any] = dict(simulate(scenario_with_robot_count(load_scenario(path), n)).results)
        sim_teams = {t["id"]: (t["status"], t["team"]) for t in sim["tasks"]}
        for clock in clocks:
            print(f"running warehouse with {n} robots ({clock} clock) ...", file=sys.stderr, flush=True)
            load = os.getloadavg()[0]
            started = time.time()
            with tempfile.TemporaryDirectory(prefix="mmwh-") as tmp:
                options = SwarmOptions(
                    scenario_path=path,
                    robots=n,
                    time_scale=time_scale,
                    free_clock=clock == "free",
                    wait_robots=300.0,
                    timeout=1800.0,
                    progress=False,
                    log_dir=Path(tmp) / "logs",
                )
                try:
                    results: dict[str, Any] | None = dict(run_swarm(options).results)
                except SwarmError as error:
                    print(f"  failed: {error}", file=sys.stderr)
                    results = None
            wall = time.time() - started
            if results is None:
                rows.append([str(n), clock, "-", "-", "-", "-", "-", f"{sim['makespan']:.2f}"] + ["-"] * 4)
                rows[-1] += [f"{wall:.1f}", "-", "-", f"{load:.1f}"]
                continue
            statuses = [t["status"] for t in results["tasks"]]
            differ = sum(1 for t in results["tasks"] if sim_teams.get(t["id"]) != (t["status"], t["team"]))
            hold = results.get("live", {}).get("auctioneer", {}).get("clock_hold")
            rows.append(
                [
                    str(n),
                    clock,
                    str(results.get("rounds", "-")),
                    str(late_bids(results)),
                    str(statuses.count("failed")),
                    f"{statuses.count('done')}/{len(statuses)}",
                    f"{results['makespan']:.2f}",
                    f"{sim['makespan']:.2f}",
                    _fmt(results["makespan"] / sim["makespan"] if sim["makespan"] else None, 4),
                    f"{differ}/{len(statuses)}",
                    f"{len(results.get('reauctions', []))} ({len(results.get('live', {}).get('lost', {}))})",
                    f"{wall:.1f}",
                    "-" if hold is None else f"{hold['held_wall_s']:.1f}",
                    "-" if hold is None else str(hold["overruns"]),
                    f"{load:.1f}",
                ]
            )
            rich_table(
                WAREHOUSE_COLUMNS,
                rows,
                f"meetmarket run warehouse --robots N (time scale {time_scale:g}) vs simulate, "
                f"{os.cpu_count()} cores",
                left=(1,),
            )
    return rows


HUB_KILL_AFTER = 1 / 3
"""The hub (or the auctioneer) is killed once this fraction of the tasks was awarded."""


RESTART_COLUMNS = (
    "robots",
    "kill->restart ms",
    "restart->first award ms",
    "clean tasks/s",
    "restarted tasks/s",
    "throughput ratio",
    "clean wall s",
    "restarted wall s",
    "wall ratio",
    "clean makespan s",
    "restarted makespan s",
    "makespan ratio",
    "done (clean, restarted)",
)


def print_restart(pairs: list[tuple[Row, Row]], piece: str) -> None:
    """The restart's cost of the ``piece`` (``hub`` or ``auctioneer``) per robot count: its
    delays, and the run against a clean one."""
    from launch_scripts.bench.tables import markdown_table

    rows = []
    for clean, hit in pairs:
        rate = None
        if clean.tasks_per_s and hit.tasks_per_s is not None:
            rate = hit.tasks_per_s / clean.tasks_per_s
        rows.append(
            [
                str(clean.robots),
                _fmt(hit.hub_kill_to_restart_ms if piece == "hub" else hit.auctioneer_kill_to_restart_ms),
                _fmt(hit.hub_restart_to_award_ms if piece == "hub" else hit.auctioneer_restart_to_award_ms),
                _fmt(clean.tasks_per_s, 2),
                _fmt(hit.tasks_per_s, 2),
                _fmt(rate, 3),
                _fmt(clean.wall_s, 1),
                _fmt(hit.wall_s, 1),
                _fmt(hit.wall_s / clean.wall_s, 3),
                _fmt(clean.makespan, 1),
                _fmt(hit.makespan, 1),
                _fmt(
                    None if not clean.makespan or hit.makespan is None else hit.makespan / clean.makespan, 3
                ),
                f"{clean.done}/{clean.tasks}, {hit.done}/{hit.tasks}",
            ]
        )
    print()
    print(f"{piece} restart:")
    print(markdown_table(RESTART_COLUMNS, rows))
    sys.stdout.flush()


def print_auth_cost(rows: list[Row]) -> None:
    """Announce -> award and start-up with credentials over without, per robot count."""
    print()
    print(
        "| robots | insecure median ms | mTLS+ACL median ms | ratio | insecure startup s "
        "| mTLS+ACL startup s |"
    )
    print("|---:|---:|---:|---:|---:|---:|")
    for n in sorted({r.robots for r in rows}):
        plain = next((r for r in rows if r.robots == n and r.security == "insecure"), None)
        secure = next(
            (r for r in rows if r.robots == n and r.security != "insecure" and r.processes == "zygote"), None
        )
        if plain is None or secure is None:
            continue
        ratio = None
        if plain.median_ms and secure.median_ms is not None:
            ratio = secure.median_ms / plain.median_ms
        print(
            f"| {n} | {_fmt(plain.median_ms, 1)} | {_fmt(secure.median_ms, 1)} | {_fmt(ratio, 3)} "
            f"| {_fmt(plain.startup_s, 1)} | {_fmt(secure.startup_s, 1)} |"
        )
    sys.stdout.flush()


if __name__ == "__main__":
    raise SystemExit(main())
