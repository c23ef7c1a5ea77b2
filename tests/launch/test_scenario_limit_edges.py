"""The accepted ranges of a scenario file (README.md's table, ``launch_scripts/scenario/limits.py``)
pinned at their edges: the documented value loads and the next one is refused, naming the field.

The other limit tests take values far outside a range (1e9 m/s, 1e12 s, a 50 MB file), which a
limit loosened tenfold still refuses; these take the documented numbers themselves, written out
rather than read from the constants, so a limit that drifts from its documentation fails here.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from launch_scripts.scenario.schema import Scenario, ScenarioError, bundled_scenario_path, load_scenario

SMALL = bundled_scenario_path("small").read_text()
OBSTACLE = "obstacles = [[[4, 2], [6, 2], [6, 5], [4, 5]]]"
MIB = 1024 * 1024


def load_text(tmp_path: Path, text: str) -> Scenario:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return load_scenario(path)


def refused(tmp_path: Path, text: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_text(tmp_path, text)
    assert "\n" not in str(info.value)
    return info.value


def replaced(old: str, new: str) -> str:
    assert old in SMALL
    return SMALL.replace(old, new, 1)


@pytest.mark.parametrize(
    ("old", "inside", "outside", "field"),
    [
        ("speed = 1.0", "speed = 1000.0", "speed = 1000.5", "robots[0].speed"),
        ("joint_speed = 0.8", "joint_speed = 1000.0", "joint_speed = 1000.5", "tasks[1].joint_speed"),
        ("speed = 1.0", "speed = 0.001", "speed = 0.0009", "robots[0].speed"),
        ("service_time = 0.5", "service_time = 1e6", "service_time = 1.000001e6", "tasks[0].service_time"),
        (
            "service_time = 0.5",
            "service_time = 0.5\nrelease_at = 1e6",
            "service_time = 0.5\nrelease_at = 1.000001e6",
            "tasks[0].release_at",
        ),
    ],
)
def test_speeds_and_times_load_at_the_documented_limit_and_not_beyond(
    tmp_path: Path, old: str, inside: str, outside: str, field: str
) -> None:
    load_text(tmp_path, replaced(old, inside))
    assert refused(tmp_path, replaced(old, outside)).field == field


def polygon(vertices: int) -> str:
    """A regular polygon of ``vertices`` corners, counter-clockwise, where small's obstacle is."""
    corners = (
        (5.0 + 1.2 * math.cos(2 * math.pi * k / vertices), 3.5 + 1.2 * math.sin(2 * math.pi * k / vertices))
        for k in range(vertices)
    )
    return "obstacles = [[" + ", ".join(f"[{x!r}, {y!r}]" for x, y in corners) + "]]"


def test_an_obstacle_of_500_vertices_loads_and_one_of_501_is_refused(tmp_path: Path) -> None:
    assert len(load_text(tmp_path, replaced(OBSTACLE, polygon(500))).world_spec.obstacles[0]) == 500
    assert refused(tmp_path, replaced(OBSTACLE, polygon(501))).field == "world.obstacles[0]"


def nested(depth: int) -> str:
    return 'name = "n"\nx = ' + "[" * depth + "]" * depth + "\n"


def test_arrays_nested_8_deep_reach_the_schema_and_9_deep_are_refused_before_parsing(tmp_path: Path) -> None:
    assert "nested" not in refused(tmp_path, nested(8)).reason
    err = refused(tmp_path, nested(9))
    assert err.value == 9 and "nested too deeply" in err.reason


def test_a_file_of_2_mib_loads_and_one_byte_more_is_refused_for_its_size(tmp_path: Path) -> None:
    def padded(size: int) -> str:  # small.toml and a comment, ``size`` bytes in all
        return SMALL + "#" * (size - len(SMALL.encode()) - 1) + "\n"

    assert len(padded(2 * MIB).encode()) == 2 * MIB
    load_text(tmp_path, padded(2 * MIB))
    err = refused(tmp_path, padded(2 * MIB + 1))
    assert err.value == 2 * MIB + 1 and "too large" in err.reason


def thin_world(height: float) -> str:
    """One robot and one visit in a 10 m x ``height`` m world without obstacles or clearance."""
    mid = height / 2
    return (
        f'name = "thin"\n[world]\nbounds = [0, 0, 10, {height!r}]\nclearance = 0.0\nobstacles = []\n'
        f'[[robots]]\nid = "r1"\nposition = [1, {mid!r}]\nspeed = 1.0\n'
        f'[[tasks]]\nid = "v1"\nkind = "visit"\nlocation = [8, {mid!r}]\n'
    )


def test_a_world_1_mm_high_loads_and_a_thinner_one_is_refused(tmp_path: Path) -> None:
    load_text(tmp_path, thin_world(1e-3))
    assert refused(tmp_path, thin_world(9e-4)).field == "world.bounds"
