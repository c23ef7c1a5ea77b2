"""The scripted scenarios of the rules: small worlds, short windows, one behaviour each.

Every scenario has the same world (20 x 10 m, a wall from the floor to y = 7 m between the
robot's start and the far side) and the robot ``r1`` the agent command plays.  ``r0``, when
present, is a raw robot the runner drives itself (an inviter, a forger); its id is the smaller,
so it is the one of the pair that invites.  Market times are seconds; the ``[market]`` windows
are wall seconds of the live run (see ``docs/CONTRACTS.md``).
"""

from __future__ import annotations

from collections.abc import Sequence

WORLD = """
[world]
bounds = [0, 0, 20, 10]
clearance = 0.2
obstacles = [[[9, 0], [11, 0], [11, 7], [9, 7]]]
"""

AGENT_ROBOT = 'id = "r1"\nposition = [2, 2]\nspeed = 1.0\n'
SECOND_AGENT_ROBOT = 'id = "r2"\nposition = [18, 8]\nspeed = 1.0\n'
RAW_ROBOT = 'id = "r0"\nposition = [18, 8]\nspeed = 1.0\n'

MARKET = """
[market]
objective = "makespan"
clearing = "sequential"
team_bids = true
bid_window = 0.5
ack_timeout = 0.5
join_timeout = 3.0
max_idle_rounds = 2
max_award_attempts = 2
"""


def visit(task_id: str, x: float, y: float, **extra: float) -> str:
    """A ``[[tasks]]`` entry for a visit at ``(x, y)`` (m); ``extra``: ``release_at``,
    ``cancel_at``, ``service_time`` (s)."""
    more = "".join(f"{key} = {value}\n" for key, value in extra.items())
    return f'id = "{task_id}"\nkind = "visit"\nlocation = [{x}, {y}]\n{more}'


def pair_push(task_id: str) -> str:
    """A push no robot can do alone (``solo_speed = 0``): only a team bids for it."""
    return (
        f'id = "{task_id}"\nkind = "push"\nbox = [4, 5]\ngoal = [7, 8]\nsolo_speed = 0.0\njoint_speed = 0.5\n'
    )


def scenario_text(
    name: str, tasks: Sequence[str], *, raw_robot: bool = False, market: str = "", traders: bool = False
) -> str:
    """The TOML text of scenario ``name`` (also the swarm id) with these ``[[tasks]]`` (``market``:
    more ``[market]`` lines, e.g. ``"floors = 1\n"``).  ``traders``: a second robot the agent
    command plays, ``r2`` on the far side, and trade rounds on (off otherwise)."""
    robots = [RAW_ROBOT] if raw_robot else []
    robots.append(AGENT_ROBOT)
    if traders:
        robots.append(SECOND_AGENT_ROBOT)
    market = f"trading = {'true' if traders else 'false'}\n" + market
    parts = [f'name = "{name}"\nseed = 1\n', WORLD]
    parts += [f"\n[[robots]]\n{robot}" for robot in robots]
    parts += [f"\n[[tasks]]\n{task}" for task in tasks]
    parts.append(MARKET + market)
    return "".join(parts)
