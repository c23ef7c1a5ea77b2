"""The exchanges a recreation replays (:mod:`auctioneer.exchanges`): each neighbour is a whole
plan of the same tasks, each placed once, that changes some robot's route, offered once, the
latest first change first; the wide neighbourhood adds member swaps, segment swaps and
relocations; a relabelling (a kick) hands a plan's tail to other robots."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer.exchanges import Script, neighbours, relabellings, routes

TEAMS = [
    ("r1",),
    ("r2",),
    ("r3",),
    ("r4",),
    ("r1", "r2"),
    ("r3", "r4"),
    ("r1", "r3"),
    ("r2", "r4"),
    ("r1", "r4"),
    ("r2", "r3"),
]


def test_two_pairs_are_re_formed_either_way_round() -> None:
    plan: Script = (("a", ("r1", "r2")), ("b", ("r3", "r4")))
    found = {script for _, script in neighbours(plan, {})}
    for x, y in ((("r1", "r3"), ("r2", "r4")), (("r1", "r4"), ("r2", "r3"))):
        assert (("a", x), ("b", y)) in found
        assert (("a", y), ("b", x)) in found
    assert (("a", ("r3", "r4")), ("b", ("r1", "r2"))) in found  # the teams swapped
    # placing b first leaves every route as it was (disjoint teams): not offered
    assert (("b", ("r3", "r4")), ("a", ("r1", "r2"))) not in found


def test_a_task_goes_to_each_team_that_bid_for_it() -> None:
    plan: Script = (("a", ("r1", "r2")), ("b", ("r1",)))
    found = {script for _, script in neighbours(plan, {"b": [("r1",), ("r2",), ("r2", "r3")]})}
    assert (("a", ("r1", "r2")), ("b", ("r2",))) in found
    assert (("a", ("r1", "r2")), ("b", ("r2", "r3"))) in found
    assert (("b", ("r1",)), ("a", ("r1", "r2"))) in found  # b before a: r1's route changes


def test_a_push_and_a_visit_swap_robots_in_the_wide_neighbourhood_only() -> None:
    plan: Script = (("b", ("r1", "r2")), ("v", ("r3",)))
    wide = {script for _, script in neighbours(plan, {}, wide=True)}
    swaps = {(("b", ("r2", "r3")), ("v", ("r1",))), (("b", ("r1", "r3")), ("v", ("r2",)))}
    assert swaps <= wide
    assert not swaps & {script for _, script in neighbours(plan, {})}


def test_a_segment_swap_re_forms_the_pairs_of_every_later_push() -> None:
    plan: Script = (
        ("a", ("r1", "r2")),
        ("b", ("r3", "r4")),
        ("c", ("r1", "r2")),
        ("d", ("r3", "r4")),
    )
    found = dict((script, first) for first, script in neighbours(plan, {}, wide=True))
    tail = (*plan[:2], ("c", ("r1", "r3")), ("d", ("r2", "r4")))  # r2 and r3 traded from c on
    assert found[tail] == 2
    # every push re-paired at once: no exchange of one or two placements makes that
    every = tuple((task, ("r1", "r3") if task in "ac" else ("r2", "r4")) for task, _ in plan)
    assert found[every] == 0
    assert every not in {script for _, script in neighbours(plan, {})}


def test_a_relocation_moves_a_task_to_another_team_and_another_place() -> None:
    plan: Script = (("a", ("r1",)), ("b", ("r2",)), ("c", ("r2",)))
    moved = (("b", ("r2",)), ("c", ("r2",)), ("a", ("r2",)))  # a after r2's b and c
    assert moved in {script for _, script in neighbours(plan, {"a": [("r1",), ("r2",)]}, wide=True)}
    assert moved not in {script for _, script in neighbours(plan, {"a": [("r1",), ("r2",)]})}


@settings(max_examples=60, deadline=None)
@given(
    teams=st.lists(st.sampled_from(TEAMS), min_size=1, max_size=6),
    offered=st.lists(st.sampled_from(TEAMS), max_size=4),
    wide=st.booleans(),
)
def test_every_neighbour_places_each_task_once_and_changes_a_route(
    teams: list[tuple[str, ...]], offered: list[tuple[str, ...]], wide: bool
) -> None:
    plan: Script = tuple((f"t{i}", team) for i, team in enumerate(teams))
    found = neighbours(plan, {"t0": offered}, wide=wide)
    keys = [routes(script) for _, script in found]
    assert len(set(keys)) == len(keys)  # each once
    assert routes(plan) not in keys
    firsts = [first for first, _ in found]
    assert firsts == sorted(firsts, reverse=True)  # the cheapest replays first
    for first, script in found:
        assert sorted(t for t, _ in script) == sorted(t for t, _ in plan)
        assert script[:first] == plan[:first] and script[first] != plan[first]
        for _, team in script:
            assert len(set(team)) == len(team) and list(team) == sorted(team)
    # the plain neighbourhood is part of the wide one
    if wide:
        assert {routes(s) for _, s in neighbours(plan, {"t0": offered})} <= set(keys)


def test_a_relabelling_hands_the_tail_to_other_robots() -> None:
    """Two pairs' chains: from step 2 on, r1 + r3 / r2 + r4 become r3 + r4 / r1 + r2 (r1 -> r4,
    r2 -> r1, r4 -> r2 applied to every team of the tail), the first two steps kept."""
    plan: Script = (
        ("a", ("r1", "r2")),
        ("v", ("r3",)),
        ("b", ("r1", "r3")),
        ("c", ("r2", "r4")),
    )
    found = relabellings(plan, 2, 100)
    assert (("a", ("r1", "r2")), ("v", ("r3",)), ("b", ("r3", "r4")), ("c", ("r1", "r2"))) in found
    # two pairs of four robots: 3 pairings x 2 ways round, less the plan itself
    assert len(found) == 5
    assert all(script[:2] == plan[:2] for script in found)
    assert len(relabellings(plan, 2, 2)) == 2


@settings(max_examples=60, deadline=None)
@given(
    teams=st.lists(st.sampled_from(TEAMS), min_size=1, max_size=7),
    start=st.integers(0, 6),
    limit=st.integers(0, 30),
)
def test_every_relabelling_is_the_plan_with_its_tail_permuted_each_once(
    teams: list[tuple[str, ...]], start: int, limit: int
) -> None:
    plan: Script = tuple((f"t{i}", team) for i, team in enumerate(teams))
    start = min(start, len(plan))
    found = relabellings(plan, start, limit)
    assert len(found) <= limit
    keys = [routes(script) for script in found]
    assert len(set(keys)) == len(keys)  # each once, up to equal routes
    assert routes(plan) not in keys  # each changes some route
    robots = sorted({r for _, team in plan[start:] for r in team})
    # in a fixed order (the permutations of the sorted robot ids), not the order of a set
    order = []
    for image in itertools.permutations(robots):
        rename = dict(zip(robots, image, strict=True))
        key = routes(
            (*plan[:start], *((t, tuple(sorted(rename[r] for r in team))) for t, team in plan[start:]))
        )
        if key != routes(plan) and key not in order:
            order.append(key)
    assert keys == order[:limit]
    for script in found:
        assert [task for task, _ in script] == [task for task, _ in plan]  # every task once
        assert script[:start] == plan[:start]
        # one permutation of the tail's robots maps every team of the tail
        assert any(
            all(
                team == tuple(sorted(dict(zip(robots, image, strict=True))[r] for r in old))
                for (_, old), (_, team) in zip(plan[start:], script[start:], strict=True)
            )
            for image in itertools.permutations(robots)
        )
