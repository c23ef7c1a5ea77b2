"""The exchanges a recreation replays (:mod:`auctioneer.exchanges`): each neighbour is a whole
plan of the same tasks, each placed once, that changes some robot's route, offered once, the
latest first change first."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer.exchanges import Script, neighbours, routes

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


@settings(max_examples=60, deadline=None)
@given(
    teams=st.lists(st.sampled_from(TEAMS), min_size=1, max_size=6),
    offered=st.lists(st.sampled_from(TEAMS), max_size=4),
)
def test_every_neighbour_places_each_task_once_and_changes_a_route(
    teams: list[tuple[str, ...]], offered: list[tuple[str, ...]]
) -> None:
    plan: Script = tuple((f"t{i}", team) for i, team in enumerate(teams))
    found = neighbours(plan, {"t0": offered})
    keys = [routes(script) for _, script in found]
    assert len(set(keys)) == len(keys)  # each once
    assert routes(plan) not in keys
    firsts = [first for first, _ in found]
    assert firsts == sorted(firsts, reverse=True)  # the cheapest replays first
    for first, script in found:
        assert sorted(t for t, _ in script) == sorted(t for t, _ in plan)
        assert script[:first] == plan[:first] and script[first] != plan[first]
