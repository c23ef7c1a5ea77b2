"""Forged frames no other live test sends, on robot r1's own keys with r1's credentials, against
a real auctioneer: real processes, loopback mTLS, a free port (``meetmarket keys``, then
``meetmarket run --keys``, and a raw zenoh client holding r1's key while the real r1 runs).

- frames of another swarm (a capture from another deployment with the same robot names): a state
  and a done report whose ``swarm`` is not this one;
- ids outside the id alphabet: a fullwidth digit in a task id (raw UTF-8 and as a JSON ``\\u``
  escape), a zero-width space in an auction id, a Unicode roman numeral for the ``m`` of a
  message id;
- a parser differential: a second ``kind``, ``sender`` or ``swarm`` key spelled with a JSON
  escape (``"k\\u0069nd"``), which a scanner of raw bytes would not see and a JSON parser would
  take as the last value;

Each is refused (``wrong_swarm``, ``invalid_message``, ``duplicate_key``) and counted; the
market ends with every task done once, by r1 or r2, and no process logs a handler error.  None
of these frames may move the freshness of r1's message ids (they carry a newer incarnation than
the real r1's): the real r1's frames must go on being admitted, or its tasks would not be done.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from launch_scripts.testing.processes import Proc, free_tcp_port
from protocol import keys
from protocol.codec import encode
from protocol.messages import AwardAck, RobotState, TaskProgress
from tests.support.hostile_swarm import (
    Forger,
    log_lines,
    make_keys,
    peer,
    start_run,
    wait_for_clock,
    wait_for_hub,
)
from tests.support.scenario_text import two_robot_swarm

pytestmark = pytest.mark.integration

SWARM = "heldout"
SCENARIO = two_robot_swarm("heldout", 5)


def forged_frames(f: Forger, now: float) -> tuple[list[tuple[str, bytes]], dict[str, int]]:
    """The frames, on r1's keys, and the refusals each reason must count at least."""
    inbox = keys.auctioneer_inbox_key(SWARM, "r1")

    def ack(**changes: object) -> bytes:
        return encode(AwardAck(**{**f.env("r1"), **changes}, auction_id="a1", task_id="v1", accepted=True))

    def done(**changes: object) -> bytes:
        fields = {**f.env("r1"), **changes}
        return encode(TaskProgress(**fields, task_id="v1", status="done", time=now, auction_id="a1"))

    other_swarm = [
        encode(
            RobotState(
                **f.env("r1") | {"swarm": "elsewhere"}, robot="r1", position=(1, 1), speed=1.0, ready_at=0.0
            )
        ),
        done(swarm="elsewhere"),
    ]
    bad_ids = [
        done().replace(b'"v1"', '"v\uff11"'.encode()),
        done().replace(b'"v1"', b'"v\\uff11"'),
        ack().replace(b'"a1"', '"a1\u200b"'.encode()),
        ack().replace(b".m", ".\u217f".encode(), 1),
    ]
    escaped_twice = [
        ack().replace(b'"auction_id"', b'"k\\u0069nd":"award","auction_id"'),
        ack().replace(b'"auction_id"', b'"s\\u0065nder":"auctioneer","auction_id"'),
        ack().replace(b'"auction_id"', b'"sw\\u0061rm":"elsewhere","auction_id"'),
    ]
    frames = [(inbox, d) for d in [*other_swarm, *bad_ids, *escaped_twice]]
    return frames, {
        "wrong_swarm": len(other_swarm),
        "invalid_message": len(bad_ids),
        "duplicate_key": len(escaped_twice),
    }


@pytest.mark.timeout(240)
def test_frames_of_another_swarm_odd_ids_and_escaped_duplicate_keys_are_refused_and_counted(
    meetmarket_dir: Path, meetmarket_procs: Callable[..., Proc]
) -> None:
    scenario = meetmarket_dir / "heldout.toml"
    scenario.write_text(SCENARIO)
    hub = f"tls/127.0.0.1:{free_tcp_port()}"
    key_dir = meetmarket_dir / "keys"
    make_keys(key_dir, scenario, hub)
    out, logs = meetmarket_dir / "results.json", meetmarket_dir / "logs"
    run = start_run(meetmarket_procs, "run", scenario, key_dir, out, logs)
    wait_for_hub(run, logs)
    attacker = peer(meetmarket_procs, "attacker", "--config", str(key_dir / "r1.json5"))
    attacker.subscribe(keys.clock_key(SWARM))
    clock = wait_for_clock(attacker, SWARM)
    frames, expected = forged_frames(Forger(SWARM), clock.now())
    attacker.put_all(frames)
    assert run.wait(timeout=180) == 0, run.log()

    results = json.loads(out.read_text())
    assert {t["id"]: t["status"] for t in results["tasks"]} == {"v1": "done", "v2": "done", "v3": "done"}
    assert all(len(t["team"]) == 1 and t["team"][0] in ("r1", "r2") for t in results["tasks"])
    refusals = results["refusals"]
    for reason, at_least in expected.items():
        assert refusals.get(reason, 0) >= at_least, (reason, refusals)
    for log in logs.glob("*.log"):
        bad = [line for line in log_lines(log) if line.get("event") in ("handler_error", "worker_crashed")]
        assert not bad, (log.name, bad[:2])
