"""``meetmarket run`` waits for its own hub: the hub it started says it is ready, not merely
"something answers on the hub's port" (a port picked free can be taken before the hub binds it,
by another swarm's hub, say; the swarm's children would then talk to a stranger)."""

from __future__ import annotations

import socket
import threading
from pathlib import Path

import pytest

from launch_scripts.swarm.launcher import Supervisor, SwarmError, _wait_for_hub, meetmarket_argv

pytestmark = pytest.mark.integration


def test_a_hub_that_cannot_bind_its_port_stops_the_run_though_the_port_answers(tmp_path: Path) -> None:
    supervisor = Supervisor(tmp_path)
    try:
        with socket.socket() as squatter:
            squatter.bind(("127.0.0.1", 0))
            squatter.listen()
            endpoint = f"tcp/127.0.0.1:{squatter.getsockname()[1]}"
            hub = supervisor.start("hub", meetmarket_argv("hub", "--insecure", "--listen", endpoint))
            with pytest.raises(SwarmError, match=r"(?s)the hub exited with .*Address already in use"):
                _wait_for_hub(hub, [endpoint], threading.Event(), timeout=60)
    finally:
        supervisor.shutdown()


def test_a_hub_that_binds_is_waited_for_until_ready(tmp_path: Path) -> None:
    supervisor = Supervisor(tmp_path)
    try:
        endpoint = f"unixsock-stream/{tmp_path / 'hub.sock'}"
        hub = supervisor.start("hub", meetmarket_argv("hub", "--insecure", "--listen", endpoint))
        _wait_for_hub(hub, [endpoint], threading.Event(), timeout=60)
        assert hub.running() and "hub ready" in hub.log_text()
    finally:
        supervisor.shutdown()
