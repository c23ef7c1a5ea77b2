"""Hostile clients against a swarm with credentials: real processes, loopback TLS, a free port.

The same market runs twice with the same keys (``meetmarket keys``, then ``meetmarket run --keys``):
once clean, while a recorder with the launcher's read-only identity captures every frame, and once
under attack.  The attackers replay every attack of the threat model:

- without credentials: a plain TCP client, and a client whose certificate comes from another CA
  (even with the common name ``r1``): neither can open a session;
- with robot ``r1``'s credentials (while the real ``r1`` runs): a made-up robot ``evil`` with a
  token, a state and price-0 bids; a ``done`` in ``r2``'s name; a cancel, an award and a call for
  bids as the auctioneer, directly and on ``r1``'s own keys; a 957 kB call for bids three times; a
  clock with a NaN epoch and deep JSON on the clock and on ``r1``'s keys; ``r2``'s and the
  auctioneer's liveliness tokens; every frame of the clean run replayed on the key it was seen on;
  1,000 fuzz frames (:mod:`tests.support.fuzz`) on every key of the swarm; and an eavesdropper
  with ``r1``'s credentials listening to everyone else's keys.

Nothing forged may be accepted: the run exits 0 with every task done by the same robots as in the
clean run, the auctioneer and ``r2`` log and count the refusals that reach them (the rest the hub
drops), and the eavesdropper hears nothing.
"""

from __future__ import annotations

import json
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from launch_scripts.runtime.live import MarketClock
from launch_scripts.testing.processes import Proc, free_tcp_port
from launch_scripts.testing.raw_client import RawPeer
from protocol import keys
from protocol.codec import ProtocolError, decode, encode
from protocol.messages import (
    AUCTIONEER_ID,
    Award,
    Bid,
    Bids,
    CallForBids,
    CancelTask,
    PlanSummary,
    RobotState,
    TaskProgress,
    VisitTask,
)
from tests.support.fuzz import every_key, hostile_frames, keys_sender
from tests.support.hostile_swarm import (
    FORGED_TERM,
    Forger,
    allocation,
    log_lines,
    make_keys,
    peer,
    refused_reasons,
    robot_received,
    start_peer,
    start_run,
    wait_for_clock,
    wait_for_hub,
)
from tests.support.scenario_text import two_robot_swarm

pytestmark = pytest.mark.integration

SWARM = "hostile"
FUZZ_FRAMES = 1000
SCENARIO = two_robot_swarm("hostile", 5)


ATTACK_END = "attack-end"
"""The sender named by the frames that mark the end of an attack (:func:`put_end_of_attack`)."""


def put_end_of_attack(put: Callable[[str, bytes], None]) -> None:
    """The last frames of an attack, on r1's own chunks of the auctioneer's and r2's inboxes
    (where the hub lets r1's identity put, with or without its access control), naming a sender
    that the receiver refuses and logs (``sender_mismatch``).  One session's frames reach a
    receiver in the order they were put, and it handles them in that order: once it has logged
    this refusal (:func:`attack_handled`), it has handled the whole attack."""
    for key in (keys.auctioneer_inbox_key(SWARM, "r1"), keys.robot_inbox_key(SWARM, "r2", "r1")):
        end = TaskProgress(
            **Forger(SWARM).env(ATTACK_END), task_id="v1", status="done", time=0.0, auction_id="a1"
        )
        put(key, encode(end))


def attack_handled(log: Path) -> bool:
    """Whether the process writing ``log`` has refused the end-of-attack frame."""
    return log.exists() and any(
        line.get("event") == "refused_on_arrival" and f"{ATTACK_END!r}" in str(line.get("why"))
        for line in log_lines(log)
    )


@dataclass(frozen=True)
class HeavyFrames:
    """The frames of an attack that need no market clock, made before the market starts (on a
    loaded machine, making them took seconds of the market's time): what to put before the
    stolen tokens, and what after."""

    first: list[tuple[str, bytes]]
    last: list[tuple[str, bytes]]


def heavy_frames(replays: list[tuple[str, bytes]]) -> HeavyFrames:
    """A 957 kB call for bids three times, a NaN clock and deep JSON; then every frame of the
    clean run again and the fuzz (see :func:`attack`)."""
    p = keys.swarm_prefix(SWARM)
    first: list[tuple[str, bytes]] = []
    big = tuple(VisitTask(id=f"t{i}", location=(1.0, 1.0)) for i in range(11_000))
    # its deadline is no matter: it is refused for its size before anyone looks at it
    huge = CallForBids(
        **Forger(SWARM).env(AUCTIONEER_ID),
        term=FORGED_TERM,
        auction_id="a8",
        round=8,
        tasks=big,
        deadline=1.0,
    )
    frame = encode(huge)
    assert 900_000 < len(frame) < 1 << 20
    for _ in range(3):
        first.append((keys.broadcast_key(SWARM), frame))
        first.append((keys.robot_inbox_key(SWARM, "r2", "r1"), frame))
    # The clock: a NaN epoch; deep JSON there and on r1's own keys.
    first.append((keys.clock_key(SWARM), b'{"swarm": "hostile", "epoch": NaN, "time_scale": 1}'))
    deep = b"[" * 100_000 + b"]" * 100_000
    for key in (keys.clock_key(SWARM), keys.auctioneer_inbox_key(SWARM, "r1"), f"{p}/robot/r2/inbox/r1"):
        first.append((key, deep))
    # Every frame of the clean run, again, on the key it travelled on.
    last = list(replays)
    # Fuzz on every key; leaving out what could be r1 itself speaking (its key, its name).
    targets = every_key(SWARM, ["r1", "r2"])
    fuzz = hostile_frames(random.Random(7), replays, targets, FUZZ_FRAMES, SWARM) if replays else ()
    for key, data, forged in fuzz:
        if forged or keys_sender(SWARM, key) != "r1" or not _names_r1(data):
            last.append((key, data))
    return HeavyFrames(first, last)


def attack(attacker: RawPeer, clock: MarketClock, heavy: HeavyFrames) -> None:
    """Everything robot ``r1``'s credentials might try (see the module docstring), then
    :func:`put_end_of_attack`.  The frames go in batches (:meth:`RawPeer.put_all`): put one by
    one, a thousand of them took longer than the market on a loaded machine."""
    f = Forger(SWARM)
    now = clock.now()
    plan = PlanSummary(robots=("evil",), start_time=now + 1, finish_time=now + 1)
    frames: list[tuple[str, bytes]] = []

    def put(key: str, data: bytes) -> None:
        frames.append((key, data))

    def token(key: str) -> None:
        attacker.put_all(frames)  # what was put before the token goes first
        frames.clear()
        attacker.token(key)

    # A made-up robot: its token, its state and price-0 bids, on its keys and on r1's.
    token(keys.robot_alive_key(SWARM, "evil"))
    evil_state = RobotState(**f.env("evil"), robot="evil", position=(5, 5), speed=9.0, ready_at=0.0)
    put(keys.auctioneer_inbox_key(SWARM, "evil"), encode(evil_state))
    put(keys.auctioneer_inbox_key(SWARM, "r1"), encode(evil_state))
    for auction in ("a1", "a2", "a3"):
        for task in ("v1", "v2", "v3"):
            evil_bid = Bids(
                **f.env("evil"),
                auction_id=auction,
                bids=(Bid(task_id=task, price=0.0, plan=plan),),
                total=1,
            )
            put(keys.bid_key(SWARM, auction, "evil"), encode(evil_bid))
            put(keys.bid_key(SWARM, auction, "r1"), encode(evil_bid))
    # A done in r2's name, on r2's inbox chunk and on r1's.
    for task in ("v1", "v2", "v3"):
        done = TaskProgress(**f.env("r2"), task_id=task, status="done", time=now, auction_id="a1")
        put(keys.auctioneer_inbox_key(SWARM, "r2"), encode(done))
        put(keys.auctioneer_inbox_key(SWARM, "r1"), encode(done))
    # The auctioneer's messages: cancel, award, calls for bids (50 fake tasks; a 957 kB one).
    fake = tuple(VisitTask(id=f"fake{i}", location=(9.0, 1.0)) for i in range(50))
    award_plan = PlanSummary(robots=("r2",), start_time=now + 1, finish_time=now + 9)
    forged = [
        CancelTask(**f.env(AUCTIONEER_ID), term=FORGED_TERM, task_id=task, reason="forged")
        for task in ("v1", "v2", "v3")
    ] + [
        Award(
            **f.env(AUCTIONEER_ID),
            term=FORGED_TERM,
            auction_id="a9",
            task_id="fake1",
            plan=award_plan,
            ack_deadline=now + 99,
        ),
        CallForBids(
            **f.env(AUCTIONEER_ID), term=FORGED_TERM, auction_id="a9", round=9, tasks=fake, deadline=now + 1
        ),
    ]
    for message in forged:
        put(keys.broadcast_key(SWARM), encode(message))
        put(keys.robot_inbox_key(SWARM, "r2", AUCTIONEER_ID), encode(message))
        put(keys.robot_inbox_key(SWARM, "r2", "r1"), encode(message))  # r1's own chunk
        mine = message.model_copy(update={"sender": "r1", "msg_id": f.env("r1")["msg_id"]})
        put(keys.robot_inbox_key(SWARM, "r2", "r1"), encode(mine))
    frames += heavy.first
    # Other identities' liveliness.
    token(keys.robot_alive_key(SWARM, "r2"))
    token(keys.auctioneer_alive_key(SWARM))
    frames += heavy.last
    put_end_of_attack(put)
    attacker.put_all(frames)


def _names_r1(data: bytes) -> bool:
    try:
        return decode(data).sender == "r1"
    except ProtocolError:
        return False


@pytest.mark.timeout(240)
def test_nothing_forged_is_accepted_and_the_allocation_is_the_clean_one(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    scenario = meetmarket_dir / "hostile.toml"
    scenario.write_text(SCENARIO)
    port = free_tcp_port()
    hub = f"tls/127.0.0.1:{port}"
    key_dir, other_ca = meetmarket_dir / "keys", meetmarket_dir / "other-ca"
    make_keys(key_dir, scenario, hub)
    make_keys(other_ca, scenario, hub)  # same names, another CA

    # The clean run, recorded by a second holder of the read-only watch identity.  The recorder
    # can join only once the run's hub is up; on a loaded machine the run may be nearly over by
    # then, so a recording too short to replay is made again (it is the attack's material, not
    # what is under test).
    clean_out = meetmarket_dir / "clean.json"
    replays: list[tuple[str, bytes]] = []
    for attempt in range(3):
        logs = meetmarket_dir / f"clean-logs-{attempt}"
        clean = start_run(meetmarket_procs, f"clean-{attempt}", scenario, key_dir, clean_out, logs)
        wait_for_hub(clean, logs)
        recorder = peer(meetmarket_procs, f"recorder-{attempt}", "--config", str(key_dir / "watch.json5"))
        recorder.subscribe(keys.swarm_pattern(SWARM))
        assert clean.wait(timeout=120) == 0, clean.log()
        # market frames only: the clock and market-closed keys carry clock frames (no sender)
        clock_keys = {keys.clock_key(SWARM), keys.market_closed_key(SWARM)}
        replays = [(k, d) for k, d in recorder.drain() if k not in clock_keys]
        recorder.proc.stop()
        if len(replays) > 20:
            break
    assert len(replays) > 20

    # The attacked run.
    out = meetmarket_dir / "attacked.json"
    logs = meetmarket_dir / "attacked-logs"
    heavy = heavy_frames(replays)
    attacked = start_run(meetmarket_procs, "attacked", scenario, key_dir, out, logs)
    wait_for_hub(attacked, logs)
    attacker = peer(meetmarket_procs, "attacker", "--config", str(key_dir / "r1.json5"))
    # While the hub is up (the attacker just connected): clients without credentials.
    tcp = start_peer(meetmarket_procs, "no-credentials", f"tcp/127.0.0.1:{port}")
    stranger = start_peer(meetmarket_procs, "other-ca", "--config", str(other_ca / "r1.json5"))
    eavesdropper = peer(meetmarket_procs, "eavesdropper", "--config", str(key_dir / "r1.json5"))
    for pattern in (
        keys.bid_pattern(SWARM),
        keys.auctioneer_inbox_pattern(SWARM),
        keys.robot_inbox_pattern(SWARM, "r2"),
        keys.swarm_pattern(SWARM),
    ):
        eavesdropper.subscribe(pattern)
    attacker.subscribe(keys.clock_key(SWARM))
    clock = wait_for_clock(attacker, SWARM)
    attack(attacker, clock, heavy)
    assert attacked.wait(timeout=120) == 0, attacked.log() + _diagnosis(out, logs)
    # The checks below need the market to outlast the attack (see start_run): if not, say so.
    for receiver in ("auctioneer", "r2"):
        assert attack_handled(logs / f"{receiver}.log"), f"{receiver} stopped before the attack was over"
    assert RawPeer(tcp, expect_refusal=True).refused
    assert RawPeer(stranger, expect_refusal=True).refused

    clean_results = json.loads(clean_out.read_text())
    results = json.loads(out.read_text())
    assert {s for s, _ in allocation(clean_results).values()} == {"done"}
    assert allocation(results) == allocation(clean_results)
    assert [r["id"] for r in results["robots"]] == ["r1", "r2"]  # no "evil"

    # What reached the auctioneer on r1's keys was refused, logged and counted.
    refusals = results["refusals"]
    assert refusals.get("sender_mismatch", 0) >= 1 + 9 + 3  # evil's state and bids, r2's dones
    assert refusals.get("too_deep", 0) >= 1
    assert refusals.get("stale", 0) >= 1  # the clean run's frames from r1
    auctioneer_log = logs / "auctioneer.log"
    assert sorted(refusals.items()) == sorted(_count(refused_reasons(auctioneer_log)).items())
    assert not [
        line
        for line in log_lines(auctioneer_log)
        if line.get("event") == "robot_joined" and line.get("robot") == "evil"
    ]
    # ...and at r2, on r1's chunk of its inbox: nothing in r1's name may act for the auctioneer.
    r2_reasons = set(refused_reasons(logs / "r2.log"))
    assert {"sender_mismatch", "auctioneer_only", "too_deep"} <= r2_reasons
    # Every award and cancel a robot admitted is one the auctioneer sent it (a busy machine may
    # make an award time out and go round again: the auctioneer's own log says so).
    auctioneer_lines = log_lines(auctioneer_log)
    for robot in ("r1", "r2"):
        got = robot_received(logs / f"{robot}.log")
        awarded = sum(
            robot in team
            for line in auctioneer_lines
            if line.get("event") == "round_cleared"
            for _, team, _ in line["awards"]
        )
        withdrawn = sum(
            robot in line["robots"] for line in auctioneer_lines if line.get("event") == "reauction"
        )
        assert got.get("award", 0) == awarded, (robot, got, refusals)
        assert got.get("cancel", 0) == withdrawn, (robot, got, refusals)
    # No process crashed or hit a handler error on anything it was sent.
    for log in logs.glob("*.log"):
        bad = [line for line in log_lines(log) if line.get("event") in ("handler_error", "worker_crashed")]
        assert not bad, (log.name, bad[:2])
    # The eavesdropper with r1's credentials heard nothing meant for others.
    overheard = {k for k, _ in eavesdropper.drain()}
    allowed = {keys.broadcast_key(SWARM), keys.clock_key(SWARM)}
    assert all(
        k in allowed or k.startswith(keys.robot_inbox_pattern(SWARM, "r1")[:-1]) or k.endswith("/broadcast")
        for k in overheard
    ), overheard
    assert not [k for k in overheard if "/bid/" in k or "/auctioneer/inbox/" in k or "/robot/r2/inbox/" in k]


def _diagnosis(out: Path, logs: Path) -> str:
    text = ""
    if out.exists():
        results = json.loads(out.read_text())
        text += f"\n{allocation(results)}\n{results['refusals']}\n{results.get('reauctions')}"
    for log in sorted(logs.glob("*.log")):
        lines = [ln for ln in log_lines(log) if ln.get("level") in ("warning", "error")]
        text += f"\n{log.name}: " + "\n  ".join(json.dumps(ln)[:300] for ln in lines[-12:])
    return text


def _count(items: list[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for item in items:
        counts[item] = counts.get(item, 0) + 1
    return counts


@pytest.mark.timeout(240)
def test_control_without_the_hubs_access_control_the_same_attack_gets_through(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    """The check above can fail: with mTLS but the hub's access control removed, r1's forged
    frames in the auctioneer's name on the auctioneer's own keys are consistent with their keys,
    so the application alone cannot refuse them (the fencing term follows the highest term, and
    a forger claims a high one), and r2 acts on forged cancels or awards.

    The attacked market need not end: a forged cancel that reaches a robot before it starts a
    committed task makes it drop the task without a report (a cancel is the auctioneer taking
    the task back), while the real auctioneer, which cancelled nothing, waits for that task for
    as long as the robot is alive; and the robots, following the forger's higher term, refuse
    the real auctioneer's frames as ``fenced``.  So the test waits until r2 has handled the
    whole attack, then stops the run (the robots log what they admitted as they stop)."""
    scenario = meetmarket_dir / "hostile.toml"
    scenario.write_text(SCENARIO)
    key_dir = meetmarket_dir / "keys"
    hub = f"tls/127.0.0.1:{free_tcp_port()}"
    make_keys(key_dir, scenario, hub)
    hub_config = key_dir / "hub.json5"
    config = json.loads(hub_config.read_text())
    del config["access_control"]
    hub_config.write_text(json.dumps(config))
    out, logs = meetmarket_dir / "control.json", meetmarket_dir / "control-logs"
    heavy = heavy_frames(replays=[])
    run = start_run(meetmarket_procs, "control", scenario, key_dir, out, logs)
    wait_for_hub(run, logs)
    attacker = peer(meetmarket_procs, "attacker", "--config", str(key_dir / "r1.json5"))
    attacker.subscribe(keys.clock_key(SWARM))
    attack(attacker, wait_for_clock(attacker, SWARM), heavy)
    deadline = time.monotonic() + 120
    while run.process.poll() is None and not attack_handled(logs / "r2.log"):
        assert time.monotonic() < deadline, "r2 did not handle the attack:" + _diagnosis(out, logs)
        time.sleep(0.1)
    run.stop(grace=30)
    # 130: stopped here (SIGTERM); 3: the market ended by itself, with the forged-away tasks failed
    assert run.process.returncode in (3, 130), run.log()
    got = robot_received(logs / "r2.log")
    withdrawn = sum(
        "r2" in line["robots"]
        for line in log_lines(logs / "auctioneer.log")
        if line.get("event") == "reauction"
    )
    # r2 admitted the forged cancels (three, for v1..v3): more cancels than the auctioneer sent it
    # (one per withdrawal; those sent after the attack r2 refuses as fenced, following the
    # forger's higher term, so they need not add to its count: a task r2 had started when the
    # forged cancel came is reported failed and withdrawn, and its real cancel is refused).
    assert got.get("cancel", 0) >= 3 and got["cancel"] > withdrawn, (got, withdrawn)
    # ...and acted on the forged award: it answered the forger about a task of no market of ours
    answered = [line for line in log_lines(logs / "r2.log") if line.get("event") == "award_refused"]
    assert "fake1" in [line["task"] for line in answered], answered
