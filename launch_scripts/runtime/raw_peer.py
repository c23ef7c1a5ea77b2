"""A zenoh peer remote-controlled through stdin/stdout, for protocol tests (the pytest plugin's
raw robot client, :mod:`launch_scripts.testing.raw_client`, drives it).

The test process never opens a zenoh session itself (a process that did must never fork, and
other tests in the same worker might); it drives this process instead, one JSON command per line
on stdin, and reads one JSON event per line on stdout:

    {"op": "token", "key": K}            declare a liveliness token
    {"op": "sub", "key": K}              subscribe; samples come back as
                                         {"event": "sample", "key": K, "data": BASE64}
                                         (``"in_link_order": true``: on the thread that received
                                         them, as the market's processes subscribe)
    {"op": "put", "key": K, "data": B64} put raw bytes (CongestionControl.BLOCK)
    {"op": "get", "key": K}              query; each reply comes back as a sample event
    {"op": "watch", "key": K}            watch liveliness tokens (with history); each change comes
                                         back as {"event": "token", "key": K, "up": BOOL, "t": T}
    {"op": "quit"}

Each command is answered with {"event": "ok", "n": <command number>}.  Sample and token events
carry ``t``, the Unix time (s) this process received them.
Usage: ``python -m launch_scripts.runtime.raw_peer ENDPOINT``, or ``... --config FILE.json5`` (e.g.
one identity's config from ``meetmarket keys``).  When the session cannot be opened (no hub, or
the hub refused us) it emits {"event": "refused", "error": TEXT} and exits with code 3.
"""

from __future__ import annotations

import base64
import json
import sys
import threading
import time
from pathlib import Path

import zenoh

from launch_scripts.runtime.callbacks import in_link_order
from launch_scripts.runtime.zenoh_config import ZenohSettings, build_config

_lock = threading.Lock()


def emit(event: dict[str, object]) -> None:
    with _lock:
        sys.stdout.write(json.dumps(event) + "\n")
        sys.stdout.flush()


def on_sample(sample: zenoh.Sample) -> None:
    data = base64.b64encode(sample.payload.to_bytes()).decode()
    emit({"event": "sample", "key": str(sample.key_expr), "data": data, "t": time.time()})


def on_token(sample: zenoh.Sample) -> None:
    up = sample.kind == zenoh.SampleKind.PUT
    emit({"event": "token", "key": str(sample.key_expr), "up": up, "t": time.time()})


def main(argv: list[str]) -> int:
    if argv[0] == "--config":
        config = build_config(ZenohSettings(config_file=Path(argv[1])))
    else:
        config = build_config(ZenohSettings(mode="client", connect=(argv[0],), connect_timeout=3.0))
    held: list[object] = []
    try:
        session = zenoh.open(config)
    except zenoh.ZError as error:
        emit({"event": "refused", "error": str(error)})
        return 3
    with session:
        emit({"event": "ready"})
        for n, line in enumerate(sys.stdin):
            command = json.loads(line)
            op = command["op"]
            if op == "quit":
                break
            if op == "token":
                held.append(session.liveliness().declare_token(command["key"]))
            elif op == "sub":
                handler = in_link_order(on_sample) if command.get("in_link_order") else on_sample
                held.append(session.declare_subscriber(command["key"], handler))
            elif op == "watch":
                held.append(session.liveliness().declare_subscriber(command["key"], on_token, history=True))
            elif op == "get":
                for reply in session.get(command["key"], timeout=2.0):
                    if reply.ok is not None:
                        on_sample(reply.ok)
            elif op == "put":
                session.put(
                    command["key"],
                    base64.b64decode(command["data"]),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
            emit({"event": "ok", "n": n})
        for entity in reversed(held):
            entity.undeclare()  # type: ignore[attr-defined]
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
