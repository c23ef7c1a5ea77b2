"""The multi-host commands without credentials (``meetmarket hub`` docs), run as a user would:

    meetmarket hub --insecure --listen tcp/0.0.0.0:P
    meetmarket auctioneer --insecure --scenario F --connect tcp/HUB:P
    meetmarket agent --insecure --id rN --scenario F --connect tcp/HUB:P

once with the three pieces in three network namespaces ("hosts" that reach each other only
through the hub's veth links: the auctioneer's and the robots' hosts cannot reach each other),
where the machine allows it (root and ``ip netns``), and once over loopback everywhere.  Also:
a piece that hears nothing says so, and what to check.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from launch_scripts.scenario.schema import bundled_scenario_path, load_scenario
from launch_scripts.testing.processes import Proc, free_tcp_port
from launch_scripts.testing.processes import meetmarket_argv as meetmarket

pytestmark = pytest.mark.integration

SCENARIO = "small"
PORT = 7447


@dataclass(frozen=True)
class Hosts:
    """Three namespaces: ``hub`` reaches ``market`` at ``hub_for_market`` and ``robots`` at
    ``hub_for_robots``; ``market`` and ``robots`` have no route to each other."""

    hub: str
    market: str
    robots: str
    hub_for_market: str = "10.213.1.1"
    hub_for_robots: str = "10.213.2.1"

    def run(self, host: str, argv: list[str]) -> list[str]:
        return ["ip", "netns", "exec", host, *argv]


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    if shutil.which("ip") is None:
        pytest.skip("the `ip` command (iproute2) is not installed: cannot make network namespaces")
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (`ip netns add`); the loopback test covers the rest")
    tag = f"mm{os.getpid()}"
    made = Hosts(hub=f"{tag}-hub", market=f"{tag}-mkt", robots=f"{tag}-bots")
    created: list[str] = []

    def cleanup() -> None:
        for name in created:
            _ip("netns", "delete", name)  # deleting a namespace deletes its veth ends

    try:
        for name in (made.hub, made.market, made.robots):
            done = _ip("netns", "add", name)
            if done.returncode != 0:
                pytest.skip(f"`ip netns add` is not permitted here: {done.stderr.strip()}")
            created.append(name)
            _ip("-n", name, "link", "set", "lo", "up")
        for side, host, hub_addr, host_addr in (
            ("a", made.market, made.hub_for_market, "10.213.1.2"),
            ("b", made.robots, made.hub_for_robots, "10.213.2.2"),
        ):
            hub_end, host_end = f"{tag}h{side}", f"{tag}{side}"
            steps = [
                ("link", "add", hub_end, "type", "veth", "peer", "name", host_end),
                ("link", "set", hub_end, "netns", made.hub),
                ("link", "set", host_end, "netns", host),
                ("-n", made.hub, "addr", "add", f"{hub_addr}/24", "dev", hub_end),
                ("-n", host, "addr", "add", f"{host_addr}/24", "dev", host_end),
                ("-n", made.hub, "link", "set", hub_end, "up"),
                ("-n", host, "link", "set", host_end, "up"),
            ]
            for step in steps:
                done = _ip(*step)
                if done.returncode != 0:
                    pytest.skip(f"cannot make a veth link ({' '.join(step)}): {done.stderr.strip()}")
        yield made
    finally:
        cleanup()


@pytest.fixture
def start(meetmarket_dir: Path) -> Iterator[Callable[[str, list[str]], Proc]]:
    started: list[Proc] = []

    def launch(name: str, argv: list[str]) -> Proc:
        proc = Proc(name, argv, meetmarket_dir)
        started.append(proc)
        return proc

    yield launch
    for proc in reversed(started):
        proc.stop()


def wait_for_line(proc: Proc, text: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in proc.log():
        assert proc.process.poll() is None, proc.log()
        assert time.monotonic() < deadline, f"{proc.name}: no {text!r} in\n{proc.log()}"
        time.sleep(0.05)


def run_market(
    start: Callable[[str, list[str]], Proc],
    meetmarket_dir: Path,
    *,
    hub_argv: list[str],
    market_argv: Callable[[list[str]], list[str]],
    robot_argv: Callable[[list[str]], list[str]],
    market_hub: str,
    robots_hub: str,
) -> None:
    """Start hub, auctioneer and robots with the README's commands; the market must finish."""
    robots = load_scenario(bundled_scenario_path(SCENARIO)).robot_ids
    hub = start("hub", hub_argv)
    wait_for_line(hub, "hub ready")
    out = meetmarket_dir / "results.json"
    market = start(
        "auctioneer",
        market_argv(
            meetmarket(
                "auctioneer", "--insecure", "--scenario", SCENARIO, "--connect", market_hub, "--out", str(out)
            )
        ),
    )
    wait_for_line(market, '"auctioneer_up"')  # the README's order: its token is up from here on
    agents = [
        start(
            robot,
            robot_argv(
                meetmarket(
                    "agent", "--insecure", "--id", robot, "--scenario", SCENARIO, "--connect", robots_hub
                )
            ),
        )
        for robot in robots
    ]
    assert market.wait(timeout=120) == 0, market.log()
    results = json.loads(out.read_text())
    assert {t["status"] for t in results["tasks"]} == {"done"}, results["tasks"]
    assert {r["id"] for r in results["robots"] if r["route"]} == set(robots)
    for agent in agents:  # each leaves when the auctioneer's token goes
        assert agent.wait(timeout=30) == 0, agent.log()
    # Every robot heard the auctioneer through the hub.  One may still have said, after 5 s
    # without a clock, that the auctioneer waits for the other robots: on a loaded machine the
    # robot processes can start that far apart (a wall-clock matter, not a connection's).
    hints = [line for agent in agents for line in agent.log_lines() if line.get("event") == "no_clock_yet"]
    for hint in hints:
        assert hint["routers"] == 1 and "the auctioneer is up" in str(hint["hint"]), hint


def test_the_readme_commands_work_across_three_hosts(
    hosts: Hosts, start: Callable[[str, list[str]], Proc], meetmarket_dir: Path
) -> None:
    run_market(
        start,
        meetmarket_dir,
        hub_argv=hosts.run(hosts.hub, meetmarket("hub", "--insecure", "--listen", f"tcp/0.0.0.0:{PORT}")),
        market_argv=lambda argv: hosts.run(hosts.market, argv),
        robot_argv=lambda argv: hosts.run(hosts.robots, argv),
        market_hub=f"tcp/{hosts.hub_for_market}:{PORT}",
        robots_hub=f"tcp/{hosts.hub_for_robots}:{PORT}",
    )


def test_the_readme_commands_work_over_loopback(
    start: Callable[[str, list[str]], Proc], meetmarket_dir: Path
) -> None:
    port = free_tcp_port()
    run_market(
        start,
        meetmarket_dir,
        hub_argv=meetmarket("hub", "--insecure", "--listen", f"tcp/127.0.0.1:{port}"),
        market_argv=lambda argv: argv,
        robot_argv=lambda argv: argv,
        market_hub=f"tcp/127.0.0.1:{port}",
        robots_hub=f"tcp/127.0.0.1:{port}",
    )


def warnings_named(proc: Proc, event: str) -> list[dict[str, object]]:
    return [
        line for line in proc.log_lines() if line.get("event") == event and line.get("level") == "warning"
    ]


def test_a_robot_that_hears_no_auctioneer_says_so_and_what_to_check(
    start: Callable[[str, list[str]], Proc],
) -> None:
    port = free_tcp_port()
    hub = start("hub", meetmarket("hub", "--insecure", "--listen", f"tcp/127.0.0.1:{port}"))
    wait_for_line(hub, "hub ready")
    robot = start(
        "r1",
        meetmarket(
            "agent",
            "--insecure",
            "--id",
            "r1",
            "--scenario",
            SCENARIO,
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--clock-timeout",
            "8",
        ),
    )
    assert robot.wait(timeout=60) == 1, robot.log()
    (hint,) = warnings_named(robot, "no_clock_yet")
    assert hint["routers"] == 1, "connected to the hub, as a client"
    assert "no auctioneer of swarm 'small' heard" in str(hint["hint"])
    assert "--connect" in str(hint["hint"])


def test_an_auctioneer_that_hears_no_robots_names_them_and_what_to_check(
    start: Callable[[str, list[str]], Proc],
) -> None:
    port = free_tcp_port()
    hub = start("hub", meetmarket("hub", "--insecure", "--listen", f"tcp/127.0.0.1:{port}"))
    wait_for_line(hub, "hub ready")
    market = start(
        "auctioneer",
        meetmarket(
            "auctioneer",
            "--insecure",
            "--scenario",
            SCENARIO,
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--wait-robots",
            "30",
        ),
    )
    deadline = time.monotonic() + 25
    while not warnings_named(market, "robots_not_heard"):
        assert market.process.poll() is None, market.log()
        assert time.monotonic() < deadline, market.log()
        time.sleep(0.1)
    (hint,) = warnings_named(market, "robots_not_heard")
    assert hint["robots"] == ["r1", "r2"]
    assert "meetmarket agent --id ID" in str(hint["hint"])
