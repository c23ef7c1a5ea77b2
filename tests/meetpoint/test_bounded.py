"""Section IV bounded node-pair search: ``box_push(search="bounded")`` == exhaustive, exactly.

200 seeded random worlds of mixed kinds and sizes, then adversarial ones (near-equal bounds in
symmetric worlds, long corridors, k_solo = 0, helper far away or slower than the box, goal
behind walls, joint speed below the solo speed).  Every bounded answer is also checked against
the oracle: an inadmissible bound that prunes the optimal pair shows up as a team finish worse
than exhaustive search, and worse than the brute-force grid where that runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from meetpoint import Mover, PushPlan, World, box_push, rendezvous
from tests.support.oracle import (
    OMover,
    Oracle,
    WorldSpec,
    check_push_plan,
    push_values,
    random_push,
    random_world,
    rect,
    rel_close,
)

N_WORLDS = 200
CHUNK = 25


def _world_spec(i: int) -> WorldSpec:
    size = ("small", "small", "medium", "small", "medium", "large")[i % 6]
    clearance = 0.1 if i % 7 == 3 else 0.0
    return random_world(1000 + i, size=size, clearance=clearance)


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def compare_searches(
    oracle: Oracle,
    world: World,
    box: OMover,
    helper: OMover,
    goal: tuple[float, float],
    joint: float,
) -> tuple[PushPlan, PushPlan]:
    """Bounded and exhaustive agree to 1e-9 and the bounded plan is true at its own point."""
    args = (world, _mover(box), _mover(helper), goal, joint)
    exhaustive = box_push(*args, search="exhaustive")
    bounded = box_push(*args, search="bounded")
    case = (box, helper, goal, joint)
    assert rel_close(bounded.team_finish_time, exhaustive.team_finish_time), (
        case,
        bounded.team_finish_time,
        exhaustive.team_finish_time,
    )
    assert rel_close(bounded.solo_finish_time, exhaustive.solo_finish_time), case
    assert rel_close(bounded.finish_time, exhaustive.finish_time), case
    assert (bounded.meet is None) == (exhaustive.meet is None), case
    if bounded.meet is not None:
        own = push_values(oracle, box, helper, goal, joint, [bounded.meet.point], tolerant=True)
        assert rel_close(float(own[0]), bounded.team_finish_time), (case, own, bounded)
    stats = bounded.stats
    for key in ("pairs_total", "pairs_evaluated", "pairs_pruned", "seconds"):
        assert key in stats, (key, stats)
    assert 0 <= stats["pairs_evaluated"] <= stats["pairs_total"], stats
    assert 0 <= stats["pairs_pruned"] <= stats["pairs_total"], stats
    return bounded, exhaustive


@pytest.mark.parametrize("chunk", range(N_WORLDS // CHUNK))
def test_bounded_equals_exhaustive_on_random_worlds(chunk: int) -> None:
    pruned = 0
    for i in range(chunk * CHUNK, (chunk + 1) * CHUNK):
        spec = _world_spec(i)
        oracle = spec.oracle()
        world = World(**spec.kwargs())
        rng = np.random.default_rng(i)
        for _ in range(2):  # two push problems per world: 400 in all
            case = random_push(oracle, rng, 1e-3 if spec.clearance else 0.0)
            bounded, _ = compare_searches(oracle, world, *case)
            pruned += bounded.stats["pairs_pruned"] > 0
    assert pruned > 0  # the bound does work on these worlds, so agreement is not vacuous


@pytest.mark.parametrize("i", [0, 5, 11, 17, 23, 31])
def test_bounded_beats_the_brute_force_grid(i: int) -> None:
    spec = _world_spec(i)
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    box, helper, goal, joint = random_push(oracle, np.random.default_rng(i))
    plan = box_push(world, _mover(box), _mover(helper), goal, joint, search="bounded")
    problems, _ = check_push_plan(oracle, plan, box, helper, goal, joint)
    assert not problems, problems


# ---------------------------------------------------------------------- adversarial worlds
LATTICE = WorldSpec(
    "lattice",
    [rect(1 + 2.5 * i, 1 + 2.5 * j, 1.5 + 2.5 * i, 1.5 + 2.5 * j) for i in range(4) for j in range(4)],
)
SERPENTINE = WorldSpec(
    "serpentine",
    [
        rect(0, y, 8.5, y + 0.2) if k % 2 == 0 else rect(1.5, y, 10, y + 0.2)
        for k, y in enumerate([1.25, 2.75, 4.25, 5.75, 7.25, 8.75])
    ],
)
POCKET = WorldSpec(  # a U whose opening faces right, away from the box on the left
    "pocket", [[(4, 3), (7, 3), (7, 3.5), (4.5, 3.5), (4.5, 6.5), (7, 6.5), (7, 7), (4, 7)]]
)
WALLS = WorldSpec("walls", [rect(3, 0, 3.25, 8), rect(6, 2, 6.25, 10)])

# regressions: worlds where a sweep once caught the bounded search pruning the optimal pair
U_PAIR_1 = WorldSpec(
    "overlapping U shapes",
    [
        [
            (5.234375, 6.234375),
            (3.078125, 6.234375),
            (3.078125, 3.265625),
            (3.390625, 3.265625),
            (3.390625, 5.9375),
            (4.9375, 5.9375),
            (4.9375, 3.265625),
            (5.234375, 3.265625),
        ],
        [
            (6.328125, 5.328125),
            (3.953125, 5.328125),
            (3.953125, 3.046875),
            (4.390625, 3.046875),
            (4.390625, 4.890625),
            (5.890625, 4.890625),
            (5.890625, 3.046875),
            (6.328125, 3.046875),
        ],
    ],
)
U_PAIR_2 = WorldSpec(
    "stacked U shapes",
    [
        [
            (4.890625, 6.25),
            (7.234375, 6.25),
            (7.234375, 8.5625),
            (6.890625, 8.5625),
            (6.890625, 6.609375),
            (5.234375, 6.609375),
            (5.234375, 8.5625),
            (4.890625, 8.5625),
        ],
        [
            (5.40625, 5.84375),
            (5.40625, 4.390625),
            (7.890625, 4.390625),
            (7.890625, 4.84375),
            (5.859375, 4.84375),
            (5.859375, 5.390625),
            (7.890625, 5.390625),
            (7.890625, 5.84375),
        ],
    ],
)

ADVERSARIAL = [
    (
        "overlapping-U-shapes",
        U_PAIR_1,
        OMover((3.993259080637293, 7.173711963523586), 0.5220730016022046, 1.1013970937698132),
        OMover((2.808671633703962, 0.8280837301451671), 1.9422896983189175, 1.6482858265293672),
        (9.696773650290012, 5.639139600188786),
        1.8570195681430042,
    ),
    (
        "stacked-U-shapes",
        U_PAIR_2,
        OMover((6.369616873214543, 2.697867137638703), 0.9522518422452018, 0.0),
        OMover((0.4097352393619469, 0.16527635528529094), 2.9482554146958213, 2.056625953442084),
        (8.132702392002724, 9.127555772777217),
        2.776607466937357,
    ),
    # symmetric: many node pairs with (nearly) equal bounds
    ("lattice-symmetric", LATTICE, OMover((0.25, 0.25), 1.0), OMover((9.75, 0.25), 1.0), (5.0, 9.75), 2.0),
    ("lattice-centre", LATTICE, OMover((0.25, 5.0), 1.0), OMover((9.75, 5.0), 1.0), (5.0, 5.0), 2.0),
    ("goal-at-a-corner", LATTICE, OMover((0.25, 0.25), 1.0), OMover((9.75, 9.75), 1.0), (6.0, 6.0), 2.0),
    ("lattice-coincident", LATTICE, OMover((2.25, 2.25), 1.0), OMover((2.25, 2.25), 1.0), (8.25, 8.25), 1.5),
    # long corridors
    ("serpentine-end-to-end", SERPENTINE, OMover((0.5, 0.5), 1.0), OMover((9.5, 0.5), 1.5), (0.5, 9.5), 2.5),
    (
        "serpentine-helper-at-goal",
        SERPENTINE,
        OMover((0.5, 0.5), 1.0),
        OMover((1.0, 9.5), 2.0, 3.0),
        (0.5, 9.5),
        3.0,
    ),
    # k_solo = 0: the box waits at its start
    (
        "k_solo-0-serpentine",
        SERPENTINE,
        OMover((9.5, 4.0), 0.0, 2.0),
        OMover((0.5, 0.5), 1.0),
        (0.5, 9.5),
        1.5,
    ),
    ("k_solo-0-lattice", LATTICE, OMover((4.25, 4.25), 0.0), OMover((9.75, 9.75), 2.0), (0.25, 0.25), 1.0),
    # helper far away
    ("helper-far", WALLS, OMover((1.0, 9.0), 1.0), OMover((9.5, 0.5), 1.0), (2.0, 1.0), 3.0),
    (
        "helper-far-late",
        LATTICE,
        OMover((0.25, 0.25), 1.0),
        OMover((9.75, 9.75), 1.0, 50.0),
        (4.25, 0.25),
        3.0,
    ),
    # helper slower than the box
    ("helper-slower", WALLS, OMover((1.0, 1.0), 2.0), OMover((5.0, 9.0), 0.3), (9.0, 9.0), 2.5),
    (
        "helper-slower-lattice",
        LATTICE,
        OMover((0.25, 0.25), 1.5),
        OMover((7.25, 7.25), 0.4),
        (9.75, 9.75),
        2.0,
    ),
    # goal behind walls
    ("goal-in-pocket", POCKET, OMover((1.0, 5.0), 1.0), OMover((9.0, 9.0), 1.2, 1.0), (5.5, 5.0), 2.0),
    ("goal-behind-walls", WALLS, OMover((1.0, 1.0), 1.0), OMover((1.0, 9.0), 1.0), (9.0, 1.0), 2.0),
    # joint speed below solo speed: the team can never win, every pair is hopeless
    (
        "joint-slower-than-solo",
        LATTICE,
        OMover((0.25, 0.25), 2.0),
        OMover((4.25, 0.25), 1.0),
        (9.75, 9.75),
        1.0,
    ),
    # huge ready-time gaps
    ("helper-ready-1e6", WALLS, OMover((1.0, 1.0), 1.0), OMover((2.0, 2.0), 1.0, 1e6), (9.0, 1.0), 2.0),
    (
        "helper-ready-minus-1e6",
        WALLS,
        OMover((1.0, 1.0), 1.0),
        OMover((9.0, 9.0), 1.0, -1e6),
        (9.0, 1.0),
        2.0,
    ),
]


@pytest.mark.parametrize(
    ("spec", "box", "helper", "goal", "joint"),
    [case[1:] for case in ADVERSARIAL],
    ids=[case[0] for case in ADVERSARIAL],
)
def test_bounded_equals_exhaustive_on_adversarial_worlds(
    spec: WorldSpec, box: OMover, helper: OMover, goal: tuple[float, float], joint: float
) -> None:
    oracle = spec.oracle()
    world = World(**spec.kwargs())
    bounded, _ = compare_searches(oracle, world, box, helper, goal, joint)
    problems, _ = check_push_plan(oracle, bounded, box, helper, goal, joint, grid_n=25)
    assert not problems, problems


def test_a_suboptimal_plan_is_caught() -> None:
    """Teeth: a consistent but suboptimal plan (what an inadmissible bound returns) fails."""
    oracle, world = WALLS.oracle(), World(**WALLS.kwargs())
    box, helper, goal = OMover((1.0, 1.0), 1.0), OMover((1.0, 9.0), 1.0), (9.0, 1.0)
    best = box_push(world, _mover(box), _mover(helper), goal, 2.0, search="bounded")
    assert best.meet is not None and best.uses_team
    # a valid team plan that meets near the box's start: true at its own point, not the best
    near_box = [(0.75, 0.75), (1.25, 0.75), (1.25, 1.25), (0.75, 1.25)]
    meet = rendezvous(world, _mover(box), _mover(helper), region=near_box)
    team = meet.time + oracle.distance(meet.point, goal) / 2.0
    assert team > best.team_finish_time * (1 + 1e-6)
    fake = PushPlan(
        solo_finish_time=best.solo_finish_time,
        team_finish_time=team,
        meet=meet,
        box_route=(*meet.path_a, *world.path(meet.point, goal)[1:]),
        stats=dict(best.stats),
    )
    problems, _ = check_push_plan(oracle, fake, box, helper, goal, 2.0, grid_n=25)
    assert problems and all("worse than brute force" in p for p in problems), problems


def test_an_inadmissible_bound_would_be_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Inflate every pair bound by 25 % (no longer admissible): comparing the bounded search with
    the exhaustive one, as the tests above do, must expose it on these seeded worlds."""
    from meetpoint.search import PushSearch

    honest = PushSearch.lower_bounds

    def inflated(self: PushSearch, cap: float = float("inf")) -> np.ndarray:
        return np.asarray(honest(self, cap)) * 1.25

    monkeypatch.setattr(PushSearch, "lower_bounds", inflated)
    caught = 0
    for i in range(24):
        spec = _world_spec(i)
        oracle = spec.oracle()
        world = World(**spec.kwargs())
        box, helper, goal, joint = random_push(oracle, np.random.default_rng(i))
        args = (world, _mover(box), _mover(helper), goal, joint)
        bounded = box_push(*args, search="bounded")
        exhaustive = box_push(*args, search="exhaustive")
        caught += not rel_close(bounded.team_finish_time, exhaustive.team_finish_time)
    assert caught > 0
