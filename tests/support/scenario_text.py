"""TOML text of the small scenarios that the live tests write out: the ``[[robots]]`` and visit
``[[tasks]]`` blocks, one line per robot or visit instead of four (the rest of a scenario, its
world, pushes and market, stays written out in each test)."""

from __future__ import annotations

Point = tuple[float, float]


def _number(value: float) -> str:
    return str(value) if isinstance(value, int) else repr(float(value))


def _point(point: Point) -> str:
    return f"[{_number(point[0])}, {_number(point[1])}]"


def robots(*specs: tuple[str, Point, float]) -> str:
    """``[[robots]]`` blocks, one per ``(id, position (m), speed (m/s))``."""
    return "\n".join(
        f'[[robots]]\nid = "{robot}"\nposition = {_point(position)}\nspeed = {_number(speed)}'
        for robot, position, speed in specs
    )


def visits(*specs: tuple[str, Point] | tuple[str, Point, float]) -> str:
    """Visit ``[[tasks]]`` blocks, one per ``(id, location (m))`` or ``(id, location (m),
    service time (s))``."""
    blocks = []
    for task, location, *service in specs:
        block = f'[[tasks]]\nid = "{task}"\nkind = "visit"\nlocation = {_point(location)}'
        blocks.append(block + "".join(f"\nservice_time = {_number(s)}" for s in service))
    return "\n".join(blocks)


def two_robot_swarm(name: str, seed: int) -> str:
    """The live attack tests' swarm: robots r1 at (1, 1) and r2 at (9, 9) in a 10 m world, three
    visits, single-robot bids only, a 0.6 s bid window and a 3 s ack timeout."""
    return f"""
name = "{name}"
seed = {seed}
[world]
bounds = [0, 0, 10, 10]
{robots(("r1", (1, 1), 1.0), ("r2", (9, 9), 1.0))}
{visits(("v1", (2, 2)), ("v2", (8, 8)), ("v3", (2, 7)))}
[market]
team_bids = false
bid_window = 0.6
ack_timeout = 3.0
"""
