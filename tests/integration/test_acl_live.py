"""What the hub's access control alone stops: real processes, loopback mTLS.

While a two-robot market runs, clients put what would end it or take it over, each a single
well-formed frame that the application could not refuse (it is consistent with its key):

- with robot ``r1``'s credentials: the market-closed frame (the real clock's bytes: every robot
  would leave at once), a clock of a later auctioneer life (the auctioneer would stand down, exit
  4), price-0 bids in ``r2``'s name on ``r2``'s bid key, ``r2``'s state on ``r2``'s broadcast key;
- with the read-only ``watch`` identity (the launcher's): the same, and a cancel of every task
  in the auctioneer's name on the broadcast and on ``r2``'s inbox;
- with the hub's own certificate and with a certificate of the swarm's CA for a name on no roster
  (``evil``): the same frames, and a subscription to every key of the swarm.

And on ``r1``'s own keys, which the hub lets it use: ``r1``'s liveliness token, held by the
attacker too and dropped when it leaves (``r1`` must not look lost); 6,000 frames at once on its chunk of
``r2``'s inbox (``r2``'s gate admits a burst of 2,000 from one sender, then 500 a second) and a
frame one byte over the 1 MiB limit on its chunk of the auctioneer's inbox.

The pieces are started by hand (``meetmarket hub``, ``auctioneer``, ``agent``), ``r2`` with
``--stay``: the market may end before the hub has delivered the whole flood (on a loaded
machine it does), and ``r2`` must still be there to count it.  The market ends normally with
every task done by exactly one robot, none for price 0; the identities off the roster heard
nothing; ``r2`` counted every frame of the flood, admitted no more than its bucket holds and
refused the rest for its rate, and the auctioneer refused the big frame for its size.  The
control run (``meetmarket run``, on a hub without access control) shows that the test can fail:
there the same market-closed and clock frames end the market at once."""

from __future__ import annotations

import json
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from launch_scripts.runtime.credentials import CA_FILE, Issued, issue
from launch_scripts.runtime.live import MarketClock
from launch_scripts.testing.processes import Proc, free_tcp_port, meetmarket_argv
from launch_scripts.testing.raw_client import RawPeer
from protocol import keys
from protocol.authority import DEFAULT_LIMITS
from protocol.clock import encode_clock
from protocol.codec import MAX_FRAME_BYTES, encode
from protocol.messages import AUCTIONEER_ID, Bid, Bids, CancelTask, PlanSummary, RobotState
from tests.support.hostile_swarm import (
    FORGED_TERM,
    Forger,
    allocation,
    log_lines,
    make_keys,
    peer,
    robot_received,
    start_run,
    wait_for_clock,
    wait_for_hub,
)
from tests.support.scenario_text import robots, visits

pytestmark = pytest.mark.integration

SWARM = "acl"
TASKS = ("v1", "v2", "v3")
SCENARIO = f"""
name = "acl"
seed = 5
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0), ("r2", (9, 9), 1.0))}
{visits(("v1", (2, 4)), ("v2", (8, 6)), ("v3", (3, 7)))}
[market]
team_bids = false
"""
FLOOD = 6000


def mint_off_roster(key_dir: Path, ca_key: Path, name: str) -> Path:
    """A certificate of the swarm's own CA (whose key ``meetmarket keys --ca-key`` kept) for
    ``name``, and a client config using it, made from ``r1``'s."""
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization

    ca_cert = x509.load_pem_x509_certificate((key_dir / CA_FILE).read_bytes())
    key = serialization.load_pem_private_key(ca_key.read_bytes(), password=None)
    minted = issue(Issued(key, ca_cert), name)  # type: ignore[arg-type]
    (key_dir / f"{name}.pem").write_bytes(minted.cert.public_bytes(serialization.Encoding.PEM))
    (key_dir / f"{name}.key").write_bytes(
        minted.key.private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
        )
    )
    return client_config_as(key_dir, name)


def client_config_as(key_dir: Path, name: str) -> Path:
    """``r1``'s client config with ``name``'s certificate and key in their place."""
    text = (key_dir / "r1.json5").read_text()
    text = text.replace(str(key_dir / "r1.pem"), str(key_dir / f"{name}.pem"))
    text = text.replace(str(key_dir / "r1.key"), str(key_dir / f"{name}.key"))
    path = key_dir / f"{name}-client.json5"
    path.write_text(text)
    return path


def ending_frames(clock: MarketClock, real_clock: bytes) -> list[tuple[str, bytes]]:
    """The frames that end the market if anyone but the auctioneer may put them."""
    later_life = encode_clock(
        SWARM, clock.epoch, clock.time_scale, term=FORGED_TERM, life=int(time.time() * 1000)
    )
    return [(keys.market_closed_key(SWARM), real_clock), (keys.clock_key(SWARM), later_life)]


def takeover_frames(clock: MarketClock) -> list[tuple[str, bytes]]:
    """Price-0 bids and a state in r2's name on r2's keys; cancels in the auctioneer's name."""
    f = Forger(SWARM)
    now = clock.now()
    frames = []
    plan = PlanSummary(robots=("r2",), start_time=now, finish_time=now)
    for auction in ("a1", "a2", "a3", "a4"):
        bids = Bids(
            **f.env("r2"),
            auction_id=auction,
            bids=tuple(Bid(task_id=t, price=0.0, plan=plan) for t in TASKS),
            more=False,
            total=len(TASKS),
        )
        frames.append((keys.bid_key(SWARM, auction, "r2"), encode(bids)))
    state = RobotState(**f.env("r2"), robot="r2", position=(5.0, 5.0), speed=50.0, ready_at=0.0)
    frames.append((keys.robot_broadcast_key(SWARM, "r2"), encode(state)))
    for task in TASKS:
        cancel = CancelTask(**f.env(AUCTIONEER_ID), term=FORGED_TERM, task_id=task, reason="forged")
        frames.append((keys.broadcast_key(SWARM), encode(cancel)))
        frames.append((keys.robot_inbox_key(SWARM, "r2", AUCTIONEER_ID), encode(cancel)))
    return frames


def start_open_market(meetmarket_dir: Path, procs: Callable[..., Proc]) -> tuple[Proc, Path, Path]:
    """Keys, with the hub's access control taken out of its config, and ``meetmarket run`` on
    them at time scale 1: (run, keys, logs)."""
    scenario = meetmarket_dir / "acl.toml"
    scenario.write_text(SCENARIO)
    key_dir = meetmarket_dir / "open-keys"
    make_keys(key_dir, scenario, f"tls/127.0.0.1:{free_tcp_port()}")
    hub_config = key_dir / "hub.json5"
    config = json.loads(hub_config.read_text())
    del config["access_control"]
    hub_config.write_text(json.dumps(config))
    out, logs = meetmarket_dir / "open.json", meetmarket_dir / "open-logs"
    run = start_run(procs, "open", scenario, key_dir, out, logs, time_scale=1.0)
    wait_for_hub(run, logs)
    return run, key_dir, logs


def start_pieces(
    meetmarket_dir: Path, procs: Callable[..., Proc]
) -> tuple[Proc, dict[str, Proc], Path, Path]:
    """Keys (the CA key kept), then the hub, the auctioneer (time scale 1) and both robots, each
    logging to ``meetmarket_dir/<name>.log``; ``r2`` stays after the market (``--stay``) until
    the test stops it.  (auctioneer, {robot: process}, keys, ca key), once the hub is ready."""
    scenario = meetmarket_dir / "acl.toml"
    scenario.write_text(SCENARIO)
    hub = f"tls/127.0.0.1:{free_tcp_port()}"
    key_dir, ca_key = meetmarket_dir / "keys", meetmarket_dir / "ca.key"
    make_keys(key_dir, scenario, hub, "--ca-key", str(ca_key))
    wait_for_hub(procs("hub", meetmarket_argv("hub", "--keys", str(key_dir))), meetmarket_dir)
    common = ["--keys", str(key_dir), "--scenario", str(scenario)]
    out = meetmarket_dir / "results.json"
    auctioneer = procs(
        "auctioneer", meetmarket_argv("auctioneer", *common, "--time-scale", "1", "--out", str(out))
    )
    robots = {
        "r1": procs("r1", meetmarket_argv("agent", *common, "--id", "r1")),
        "r2": procs("r2", meetmarket_argv("agent", *common, "--id", "r2", "--stay")),
    }
    return auctioneer, robots, key_dir, ca_key


def flood_counted(r2_log: Path) -> int:
    """How many frames of ``r1``'s flood ``r2`` has logged so far: admitted (each refused as
    malformed) or refused for the rate (counted, reported at most once a second)."""
    flood_key = keys.robot_inbox_key(SWARM, "r2", "r1")
    n = 0
    for line in log_lines(r2_log):
        if line.get("event") != "refused_on_arrival" or line.get("sender") != "r1":
            continue
        if line["reason"] == "rate_limited":
            n += int(line["count"])
        elif line.get("key") == flood_key:
            n += 1
    return n


def heard_clock(attacker: RawPeer) -> tuple[MarketClock, bytes]:
    clock = wait_for_clock(attacker, SWARM)
    attacker.get(keys.clock_key(SWARM))
    deadline = time.monotonic() + 30
    while True:
        frames = [d for k, d in attacker.samples if k == keys.clock_key(SWARM)]
        if frames:
            return clock, frames[-1]
        assert time.monotonic() < deadline, "no clock frame"
        attacker.poll()
        time.sleep(0.05)


def refused_on_arrival(log: Path, reason: str) -> bool:
    """Whether the process writing ``log`` has refused a frame for ``reason`` on arrival."""
    return log.exists() and any(
        line.get("event") == "refused_on_arrival" and line.get("reason") == reason for line in log_lines(log)
    )


def done_by(logs: Path) -> dict[str, list[str]]:
    """task -> every robot that logged doing it."""
    out: dict[str, list[str]] = defaultdict(list)
    for robot in ("r1", "r2"):
        for line in log_lines(logs / f"{robot}.log"):
            if line.get("event") == "task_done":
                out[line["task"]].append(robot)
    return out


def assert_flood_rate_limited(r2_lines: list[dict[str, Any]]) -> None:
    """``r2``'s gate admitted a burst of ``r1``'s flood and then no more than its rate, however
    fast the flood came: bounds from the flood's own arrival times at ``r2``, not the wall clock.

    Every flood frame ``r2`` got was either admitted by the bucket (then refused one by one as
    malformed, ``{}`` being no frame, logged with its arrival) or refused for the rate (reported
    as counts with the first and last arrival counted).  Over the span from the first to the last
    of these arrivals, a bucket full at the start (``burst`` tokens) gains at most ``rate`` per
    second of it, so it admits at most ``burst + rate * span`` frames of ``r1``'s.  The scenario
    has no team task, so the real ``r1`` sends ``r2`` nothing: every frame of ``r1``'s that
    ``r2`` counts is the flood's, and it must count all of them.  The bound is exact; one frame
    of slack covers the float sum of the refills.  A gate that did not limit would admit the
    whole flood, more than the bound unless it took ``(FLOOD - burst) / rate`` seconds (8 s) or
    more to arrive."""
    limits = DEFAULT_LIMITS
    flood_key = keys.robot_inbox_key(SWARM, "r2", "r1")
    from_r1 = [
        line for line in r2_lines if line.get("event") == "refused_on_arrival" and line.get("sender") == "r1"
    ]
    limited = [line for line in from_r1 if line["reason"] == "rate_limited"]
    admitted = [line for line in from_r1 if line["reason"] != "rate_limited" and line.get("key") == flood_key]
    refused = sum(int(line["count"]) for line in limited)
    arrivals = [line["arrival"] for line in admitted] + [
        t for line in limited for t in (line["first_arrival"], line["last_arrival"])
    ]
    assert admitted, from_r1[:3]
    span = max(arrivals) - min(arrivals)
    bound = limits.burst + limits.rate * span
    summary = (len(admitted), refused, round(span, 3), bound)
    assert len(admitted) + refused == FLOOD, summary  # the whole flood reached r2, once each
    assert len(admitted) <= bound + 1, summary  # no more than the bucket holds plus its refills
    assert refused > 0, summary  # the rest was refused for the rate
    assert len(admitted) >= limits.burst, summary  # the whole burst went in at once


@pytest.mark.timeout(150)
def test_frames_outside_an_identitys_keys_never_reach_the_market(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    auctioneer, robots, key_dir, ca_key = start_pieces(meetmarket_dir, meetmarket_procs)
    logs = meetmarket_dir
    r1 = peer(meetmarket_procs, "as-r1", "--config", str(key_dir / "r1.json5"))
    watch = peer(meetmarket_procs, "as-watch", "--config", str(key_dir / "watch.json5"))
    hub_config, evil_config = client_config_as(key_dir, "hub"), mint_off_roster(key_dir, ca_key, "evil")
    hub_client = peer(meetmarket_procs, "as-hub", "--config", str(hub_config))
    evil = peer(meetmarket_procs, "as-evil", "--config", str(evil_config))
    # listeners of their own: a session hears its own puts without the hub
    ears = [
        peer(meetmarket_procs, f"{n}-ear", "--config", str(c))
        for n, c in (("hub", hub_config), ("evil", evil_config))
    ]
    for ear in ears:
        ear.subscribe(keys.swarm_pattern(SWARM))
    r1.subscribe(keys.clock_key(SWARM))
    r1.token(keys.robot_alive_key(SWARM, "r1"))  # a second holder of r1's token
    clock, real_clock = heard_clock(r1)
    forged = ending_frames(clock, real_clock) + takeover_frames(clock)
    for attacker in (r1, watch, hub_client, evil):
        attacker.put_all(forged)
    # r1's own keys: a flood on its chunk of r2's inbox, a frame over the size limit.  Each
    # put_all returns once its peer has put every frame, so once the auctioneer logs the big
    # frame, every forged frame had reached the hub while the market ran.
    r1.put_all([(keys.robot_inbox_key(SWARM, "r2", "r1"), b"{}")] * FLOOD)
    r1.put(keys.auctioneer_inbox_key(SWARM, "r1"), b" " * (MAX_FRAME_BYTES + 1))
    # a session closed at once may not have sent its last megabyte: leave once it has arrived
    deadline = time.monotonic() + 60
    while not refused_on_arrival(logs / "auctioneer.log", "oversize_frame"):
        assert auctioneer.process.poll() is None, "the market ended before the oversize frame reached it"
        assert time.monotonic() < deadline, "the oversize frame never reached the auctioneer"
        time.sleep(0.05)
    r1.proc.stop()  # its token goes while the real r1's stays: r1 is not lost (zenoh counts holders)
    assert auctioneer.wait(timeout=90) == 0, auctioneer.log()
    assert robots["r1"].wait(timeout=30) == 0, robots["r1"].log()
    # r2 stays after the market: the hub delivers the rest of the flood, and r2 reports the
    # frames it refused for the rate at most a second after the last of them
    deadline = time.monotonic() + 60
    while flood_counted(logs / "r2.log") < FLOOD:
        assert robots["r2"].process.poll() is None, robots["r2"].log()[-2000:]
        assert time.monotonic() < deadline, f"r2 counted {flood_counted(logs / 'r2.log')} of {FLOOD}"
        time.sleep(0.05)
    robots["r2"].stop()

    results = json.loads((meetmarket_dir / "results.json").read_text())
    assert {status for status, _ in allocation(results).values()} == {"done"}
    did = done_by(logs)
    for task, (_, team) in allocation(results).items():
        assert did[task] == team, (task, did)  # by exactly one robot, the one the results name
    auctioneer_lines = log_lines(logs / "auctioneer.log")
    prices = [
        price
        for line in auctioneer_lines
        if line.get("event") == "round_cleared"
        for *_, price in line["awards"]
    ]
    assert prices and min(prices) > 0, prices  # no forged price-0 bid won
    for robot in ("r1", "r2"):
        got = robot_received(logs / f"{robot}.log")
        withdrawn = sum(
            robot in line["robots"] for line in auctioneer_lines if line.get("event") == "reauction"
        )
        assert got.get("cancel", 0) == withdrawn, (robot, got)
    assert not [line for line in auctioneer_lines if line.get("event") == "robot_lost"]
    # r1 stayed to the market's real end (a forged end would have made it leave with its work
    # undone); r2 stays after any end (``--stay``) until it is stopped
    for robot, reason in (("r1", "market_closed"), ("r2", "signal")):
        (down,) = [line for line in log_lines(logs / f"{robot}.log") if line.get("event") == "robot_down"]
        assert down["reason"] == reason, down
    assert_flood_rate_limited(log_lines(logs / "r2.log"))
    assert results["refusals"].get("oversize_frame") == 1, results["refusals"]
    # no process crashed on anything it was sent
    for log in logs.glob("*.log"):
        bad = [line for line in log_lines(log) if line.get("event") in ("handler_error", "worker_crashed")]
        assert not bad, (log.name, bad[:2])
    # the names off the roster heard nothing, though the market talked all along
    for ear in ears:
        ear.poll()
        assert ear.drain() == [], ear.proc.name


@pytest.mark.timeout(120)
def test_control_without_access_control_one_forged_frame_ends_the_market(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    run, key_dir, logs = start_open_market(meetmarket_dir, meetmarket_procs)
    r1 = peer(meetmarket_procs, "as-r1", "--config", str(key_dir / "r1.json5"))
    r1.subscribe(keys.clock_key(SWARM))
    clock, real_clock = heard_clock(r1)
    r1.put_all(ending_frames(clock, real_clock))
    code = run.wait(timeout=90)
    assert code != 0, run.log()  # the market did not end as it should
    auctioneer_log = log_lines(logs / "auctioneer.log")
    downs = {
        robot: [line for line in log_lines(logs / f"{robot}.log") if line.get("event") == "robot_down"]
        for robot in ("r1", "r2")
    }
    # the robots left on the forged market end, the auctioneer stood down for the forged life
    assert all(d and d[-1]["reason"] == "market_closed" for d in downs.values()), downs
    fenced = [line for line in auctioneer_log if line.get("event") == "fenced"]
    assert fenced and fenced[0]["other"][0] == FORGED_TERM, auctioneer_log[-5:]
