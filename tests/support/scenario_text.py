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
