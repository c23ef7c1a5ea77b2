"""The screen of :func:`auctioneer.trading.choose_moves` (a trial ruled out in a few float
operations) never changes the moves chosen: with the screen and with every trial built, the same
moves, on random values full of ties and near-ties, under both objectives."""

from __future__ import annotations

from unittest import mock

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer import trading
from tests.support.strategies import trade_quotes


@st.composite
def rounds(draw: st.DrawFn) -> tuple[object, ...]:
    values, release, insert, holders = draw(trade_quotes())
    objective = draw(st.sampled_from(["makespan", "total-time"]))
    baseline = draw(st.sampled_from([0.0, 5.0, 30.0]))
    threshold = draw(st.sampled_from([0.0, 1e-3, 1e-12]))
    return values, release, insert, holders, objective, baseline, threshold


@settings(max_examples=400)
@given(rounds())
def test_the_screen_changes_no_move(case: tuple[object, ...]) -> None:
    with mock.patch.object(trading._MoveScreen, "min_robots", 0):  # on for these five robots
        screened = trading.choose_moves(*case, indexed=False)  # type: ignore[arg-type]
    with mock.patch.object(trading._MoveScreen, "rules_out", return_value=False):
        built = trading.choose_moves(*case, indexed=False)  # type: ignore[arg-type]
    assert screened == built


def test_the_screen_is_off_for_a_small_swarm() -> None:
    current = {"r1": 30.0, "r2": 10.0, "r3": 10.0}
    before = trading.team_objective(current, "makespan", 0.0)
    assert not trading._MoveScreen(current, "makespan", 0.0, 1e-3, before).rules_out("r2", 5.0, "r3", 31.0)


@mock.patch.object(trading._MoveScreen, "min_robots", 0)
def test_the_screen_rules_out_what_cannot_improve_and_keeps_what_may() -> None:
    current = {"r1": 30.0, "r2": 10.0, "r3": 10.0}
    before = trading.team_objective(current, "makespan", 0.0)
    screen = trading._MoveScreen(current, "makespan", 0.0, 1e-3, before)
    assert screen.rules_out("r2", 5.0, "r3", 31.0)  # a new makespan
    assert not screen.rules_out("r1", 20.0, "r2", 15.0)  # lowers it: built and judged
    assert screen.rules_out("r2", 9.0, "r3", 12.0)  # same makespan, more total time
    assert not screen.rules_out("r2", 5.0, "r3", 12.0)  # same makespan, less total time


@mock.patch.object(trading._MoveScreen, "min_robots", 0)
def test_an_improvement_of_a_rounding_is_still_built_and_judged() -> None:
    # r2 gives its task to r3, whose value grows by a hair less than r2's falls (r1 keeps the
    # makespan): the sum falls by 1e-12, an improvement at threshold 0 under both objectives
    current = {"r1": 30.0, "r2": 10.0, "r3": 10.0}
    trial = {"r1": 30.0, "r2": 0.0, "r3": 20.0 - 1e-12}
    for objective in ("makespan", "total-time"):
        before = trading.team_objective(current, objective, 0.0)  # type: ignore[arg-type]
        after = trading.team_objective(trial, objective, 0.0)  # type: ignore[arg-type]
        assert trading.improves(after, before, 0.0)
        screen = trading._MoveScreen(current, objective, 0.0, 0.0, before)  # type: ignore[arg-type]
        assert not screen.rules_out("r2", 0.0, "r3", 20.0 - 1e-12)
