"""``meetmarket hub --listen ENDPOINT``: a zenoh router in a Python process, the swarm's hub.

``meetmarket run`` starts one on a private unix socket; run it yourself to let a swarm span
machines without installing ``zenohd``: ``meetmarket hub --listen tcp/0.0.0.0:7447`` here, then
``meetmarket auctioneer --connect tcp/HOST:7447 ...`` and
``meetmarket agent --connect tcp/HOST:7447 ...`` anywhere (``--connect`` alone makes them clients
of the hub).  Exits on SIGINT/SIGTERM
(or when ``--parent-pid`` dies).
"""

from __future__ import annotations

import argparse
import sys
import threading


def configure(parser: argparse.ArgumentParser) -> None:
    from launch_scripts.runtime.zenoh_config import add_zenoh_arguments

    add_zenoh_arguments(parser, default_mode="router", default_listen=["tcp/127.0.0.1:7447"])
    parser.add_argument("--parent-pid", type=int, default=None, help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    from launch_scripts.commands.titles import set_process_title
    from launch_scripts.drive.signals import stop_on_signals
    from launch_scripts.runtime.live import parent_watch
    from launch_scripts.runtime.zenoh_config import ZenohConfigError, config_from_args, open_session

    set_process_title("hub")
    alive = parent_watch(args.parent_pid)
    stop = threading.Event()
    try:
        config = config_from_args(args)
        with open_session(config), stop_on_signals(stop.set):
            print("hub ready", file=sys.stderr, flush=True)
            while not stop.wait(0.1):
                if not alive():
                    break
    except ZenohConfigError as error:
        print(f"meetmarket hub: error: {error}", file=sys.stderr)
        return 2
    return 0
