"""``meetmarket hub --listen ENDPOINT``: a zenoh router in a Python process, the swarm's hub.

``meetmarket run`` starts one; run it yourself to let a swarm span machines without installing
``zenohd``: ``meetmarket keys SCENARIO --out keys --hub tls/HOST:7447`` once, then
``meetmarket hub --keys keys`` here (it listens where the keys say, TLS with client certificates,
and applies the swarm's access control: each identity may put only on its own keys), and
``meetmarket auctioneer --keys keys ...`` / ``meetmarket agent --keys keys --id r1 ...`` anywhere
(copy each machine only its own ``<id>.*`` files and ``ca.pem``; they are clients of the hub).
Without credentials it refuses to start unless ``--insecure`` (then ``--listen tcp/0.0.0.0:7447``
here and ``--insecure --connect tcp/HOST:7447`` elsewhere).  Exits on SIGINT/SIGTERM (or when
``--parent-pid`` dies).
"""

from __future__ import annotations

import argparse
import sys
import threading


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.runtime.security import add_security_arguments
    from launch_scripts.runtime.zenoh_config import add_zenoh_arguments

    add_zenoh_arguments(parser, default_mode="router", default_listen=["tcp/127.0.0.1:7447"])
    add_security_arguments(parser)
    parser.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.titles import set_process_title
    from launch_scripts.drive.signals import stop_on_signals
    from launch_scripts.runtime.credentials import HUB_ID, CredentialsError
    from launch_scripts.runtime.parent import parent_watch
    from launch_scripts.runtime.security import INSECURE_WARNING, apply_credentials
    from launch_scripts.runtime.zenoh_config import ZenohConfigError, config_from_args, open_session

    set_process_title("hub")
    alive = parent_watch(args.parent_pid)
    stop = threading.Event()
    try:
        insecure = apply_credentials(args, HUB_ID, None) is None
        config = config_from_args(args)
        if insecure:  # after every flag is checked: a bad one is the only line printed
            print(f"meetmarket hub: {INSECURE_WARNING}", file=sys.stderr)
        with open_session(config), stop_on_signals(stop.set):
            print("hub ready", file=sys.stderr, flush=True)
            while not stop.wait(0.1):
                if not alive():
                    break
    except (ZenohConfigError, CredentialsError) as error:
        print(f"meetmarket hub: error: {error}", file=sys.stderr)
        return 2
    return 0
