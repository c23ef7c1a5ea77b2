"""Protocol-level testing against real processes on loopback: the pytest plugin (registered as
``meetmarket`` through the ``pytest11`` entry point) and what its fixtures return.

The pytest process never opens a zenoh session itself (a process that did must never fork): the
hub, the auctioneer, the swarm and every raw robot client are child processes.
"""
