"""The auctioneer's choice of compound moves, pure: a recreation (:mod:`auctioneer.recreate`)
and a joint re-auction (:func:`auctioneer.trading.choose_joint_move`) never make the team
objective worse, place every task exactly once, and a joint move gives no robot two tasks."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from auctioneer.bid_book import BookedBid
from auctioneer.config import MarketConfig
from auctioneer.recreate import Recreation
from auctioneer.trading import choose_joint_move, improves, team_objective
from protocol.messages import PlanSummary
from tests.support import kicked_recreation

ROBOTS = ("r1", "r2", "r3")
TEAMS = [(r,) for r in ROBOTS] + list(itertools.combinations(ROBOTS, 2))
ABC = ("a", "b", "c")

# a random recreation: 2-4 tasks, every team's cost for each, who holds each, every robot's value
TASKS = st.integers(2, 4)
COSTS = st.lists(st.floats(0.5, 30.0), min_size=4 * len(TEAMS), max_size=4 * len(TEAMS))
HELD = st.lists(st.sampled_from(TEAMS), min_size=4, max_size=4)
NOW = st.lists(st.floats(0.0, 80.0), min_size=3, max_size=3)


def booked(task_id: str, team: tuple[str, ...], values: tuple[float, ...], auction: str = "p1") -> BookedBid:
    plan = PlanSummary(robots=team, start_time=0.0, finish_time=max(values))
    return BookedBid(
        sender=team[0],
        msg_id="m1",
        auction_id=auction,
        task_id=task_id,
        price=max(values),
        plan=plan,
        values=values,
    )


def makespan_recreation(
    tasks: tuple[str, ...], held: dict[str, tuple[str, ...]], **options: int
) -> Recreation:
    """A recreation of ``tasks`` (held by ``held``) on the makespan from 0 s, that must gain
    1e-3; ``options`` are its search settings (``width``, ``detours``, ...)."""
    return Recreation(tasks=tasks, held=held, objective="makespan", baseline=0.0, threshold=1e-3, **options)


def run(recreation: Recreation, price: dict[tuple[str, tuple[str, ...]], float]) -> int:
    """Drive ``recreation`` to its end: each step, every team bids for every task not placed its
    members' values after it: the largest of their current values plus ``price`` (a robot works
    its tasks one after the other); a step that names its bids (``wanted``) gets those only.
    Each robot asked (of ``repricing``, or a partner a bid names) sends the step one frame, as
    the auctioneer counts them.  Returns the steps priced."""
    steps = 0
    while True:
        current = recreation.values_after(recreation.prefix)
        placed = {p.task_id for p in recreation.prefix}
        repricing = set(recreation.repricing()) or set(ROBOTS)
        wanted = set(recreation.wanted())
        recreation.frames.update(repricing | {r for _, team in wanted for r in team})
        bids = {
            (task, tuple(sorted(team))): booked(
                task, team, tuple(max(current[r] for r in team) + cost for _ in team), f"p{steps + 1}"
            )
            for (task, team), cost in price.items()
            if task not in placed
            and set(team) & repricing
            and (not wanted or (task, tuple(sorted(team))) in wanted)
        }
        steps += 1
        if recreation.step(bids) is None:
            return steps


def check_made(
    recreation: Recreation,
    ids: tuple[str, ...],
    values: dict[str, float],
    price: dict[tuple[str, tuple[str, ...]], float],
    steps: int,
    fresh: int,
) -> None:
    """The recreation made (:meth:`Recreation.result`, not empty) places every task once,
    improves the team objective, and each of its bids was priced after exactly the placements
    before it, within the robots' memory of ``fresh`` calls."""
    best = recreation.result()
    assert sorted(p.task_id for p in best) == list(ids)  # every task once, none twice
    after = team_objective(recreation.values_after(best), "makespan", 0.0)
    assert improves(after, team_objective(values, "makespan", 0.0), 1e-3)
    for k, place in enumerate(best):
        # each bid priced after exactly the placements before it (no stale standing bid)
        current = recreation.values_after(best[:k])
        cost = price[(place.task_id, tuple(sorted(place.team)))]
        assert place.values == tuple(max(current[r] for r in place.team) + cost for _ in place.team)
        # and made within the robots' memory (the calls are p1, p2, ... in order)
        assert steps - int(place.bid.auction_id[1:]) < fresh


@settings(max_examples=60, deadline=None)
@given(
    tasks=TASKS,
    costs=COSTS,
    held=HELD,
    now=NOW,
    width=st.integers(1, 8),
    detours=st.integers(0, 2),
    depth=st.integers(1, 4),
    exchanges=st.integers(0, 40),
    fresh=st.integers(4, 300),
    kicks=st.integers(0, 6),
)
@example(  # a best plan older than `fresh` steps, priced again
    tasks=3,
    costs=[3.0, 2.0, 3.0, 1.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5] + [2.0] + [1.0] * 11,
    held=[("r1",)] * 4,
    now=[0.0, 0.0, 3.0],
    width=1,
    detours=0,
    depth=1,
    exchanges=0,
    fresh=4,
    kicks=0,
)
def test_a_recreation_never_makes_the_objective_worse_and_places_every_task_once(
    tasks: int,
    costs: list[float],
    held: list[tuple[str, ...]],
    now: list[float],
    width: int,
    detours: int,
    depth: int,
    exchanges: int,
    fresh: int,
    kicks: int,
) -> None:
    ids = tuple(f"t{i}" for i in range(tasks))
    price = {(t, team): costs[i * len(TEAMS) + j] for i, t in enumerate(ids) for j, team in enumerate(TEAMS)}
    values = dict(zip(ROBOTS, now, strict=True))

    def recreation_of(detours: int, exchanges: int = 0, fresh: int = 300) -> Recreation:
        made = makespan_recreation(
            ids,
            {t: held[i] for i, t in enumerate(ids)},
            width=width,
            detours=detours,
            detour_depth=depth,
            exchanges=exchanges,
            kicks=kicks if exchanges else 0,
            fresh_steps=fresh,
            max_steps=2 * fresh,
        )
        assert made.start(values, dict.fromkeys(ROBOTS, 0.0))
        return made

    recreation = recreation_of(detours, exchanges, fresh)
    steps = run(recreation, price)
    if not detours and not exchanges:
        bound = 1 + 2 * width * (tasks - 1)
        if fresh <= bound:  # the best plan may be priced again: at most one call per task
            bound += tasks
        assert steps <= bound
    else:
        # detours, exchanges and kicks only add rollouts: the best is never worse than the
        # rollouts' alone, nor than the detours' alone
        for plain in (recreation_of(0), recreation_of(detours)):
            run(plain, price)
            if plain.best is not None and recreation.steps < 2 * fresh:
                assert recreation.best is not None and recreation.best[0] <= plain.best[0]
    if kicks and exchanges:
        # kicks start once everything else converged, within the same steps: never worse
        unkicked = recreation_of(detours, exchanges, fresh)
        unkicked.kicks = 0
        run(unkicked, price)
        if unkicked.best is not None:
            assert recreation.best is not None and recreation.best[0] <= unkicked.best[0]
    assert recreation.steps <= 2 * fresh + tasks  # the search, then the best priced again
    best = recreation.result()
    if best:
        check_made(recreation, ids, values, price, steps, fresh)
    else:
        assert recreation.best is None or not improves(
            recreation.best[0], team_objective(values, "makespan", 0.0), 1e-3
        )


def test_a_recreation_needs_every_holder_to_let_go() -> None:
    recreation = makespan_recreation(("a", "b"), {"a": ("r1", "r2"), "b": ("r2",)}, width=4)
    assert not recreation.start({"r1": 5.0, "r2": 9.0, "r3": 0.0}, {"r1": 0.0})


def test_the_rollout_finds_the_compound_move_plain_ssi_misses() -> None:
    """Two pushes: ``a`` by r2 + r3 is the cheapest first award (SSI takes it), and then ``b``
    by r1 + r3 must wait for r3; the optimum gives ``a`` to r2 alone and ``b`` to r1 + r3 at
    once.  The recreation finds it from its rollout that starts with ``a`` by r2 alone."""
    price = {
        ("a", ("r2", "r3")): 15.0,
        ("a", ("r2",)): 16.5,
        ("b", ("r1", "r3")): 24.0,
        ("b", ("r1",)): 60.0,
    }
    recreation = makespan_recreation(("a", "b"), {"a": ("r2", "r3"), "b": ("r1", "r3")}, width=8)
    assert recreation.start({"r1": 39.0, "r2": 15.0, "r3": 39.0}, dict.fromkeys(ROBOTS, 0.0))
    run(recreation, price)
    best = recreation.result()
    assert [(p.task_id, p.team) for p in best] == [("a", ("r2",)), ("b", ("r1", "r3"))]


def test_a_detour_frees_a_robot_the_rollouts_keep_busy() -> None:
    """Every rollout that starts with ``a`` by r1 + r3 then gives ``c`` to r1 (done at 5 s, the
    cheapest step), so ``b`` by r1 ends at 9 s; a detour at that step gives ``c`` to r2 instead
    (done at 6 s) and leaves r1 free for ``b`` (done at 7 s)."""
    price = {
        ("a", ("r1", "r2")): 17.0,
        ("a", ("r1", "r3")): 3.0,
        ("a", ("r1",)): 26.0,
        ("b", ("r1",)): 4.0,
        ("b", ("r2",)): 25.0,
        ("b", ("r1", "r3")): 17.0,
        ("c", ("r2",)): 6.0,
        ("c", ("r1",)): 2.0,
        ("c", ("r1", "r2")): 28.0,
    }
    found = {}
    for detours in (0, 1):
        recreation = makespan_recreation(
            ABC, dict.fromkeys(ABC, ("r1", "r2")), width=8, detours=detours, detour_depth=3
        )
        assert recreation.start({"r1": 3.0, "r2": 10.0, "r3": 10.0}, dict.fromkeys(ROBOTS, 0.0))
        run(recreation, price)
        found[detours] = recreation.result()
    assert team_objective(Recreation.values_after(recreation, found[0]), "makespan", 0.0)[0] == 9.0
    assert [(p.task_id, p.team) for p in found[1]] == [("a", ("r1", "r3")), ("c", ("r2",)), ("b", ("r1",))]


def test_an_exchange_keeps_the_rest_of_the_plan_a_detour_re_decides() -> None:
    """Every rollout and detour ends at 19 s (``c`` by r2, the cheapest first award, then ``b``
    by r1 + r3 and ``a`` by r2 after ``c``); giving ``c`` to r1 + r3 instead is worse at that
    step, and the SSI steps after it then give ``b`` to r2 + r3, so a detour there ends later.
    The exchange keeps ``b`` with r1 + r3 after ``c`` and ``a`` with r2: 16 s."""
    price = {
        ("a", ("r1",)): 20.0,
        ("a", ("r3",)): 18.0,
        ("a", ("r2",)): 16.0,
        ("b", ("r2", "r3")): 6.0,
        ("b", ("r3",)): 18.0,
        ("b", ("r1", "r3")): 7.0,
        ("c", ("r3",)): 12.0,
        ("c", ("r2",)): 3.0,
        ("c", ("r1", "r3")): 9.0,
    }
    found = {}
    for exchanges in (0, 30):
        recreation = makespan_recreation(
            ABC, dict.fromkeys(ABC, ("r1", "r2")), width=8, detours=1, detour_depth=3, exchanges=exchanges
        )
        assert recreation.start(dict.fromkeys(ROBOTS, 30.0), dict.fromkeys(ROBOTS, 0.0))
        run(recreation, price)
        found[exchanges] = recreation.result()
    assert team_objective(Recreation.values_after(recreation, found[0]), "makespan", 0.0)[0] == 19.0
    assert [(p.task_id, p.team) for p in found[30]] == [
        ("c", ("r1", "r3")),
        ("b", ("r1", "r3")),
        ("a", ("r2",)),
    ]
    assert team_objective(Recreation.values_after(recreation, found[30]), "makespan", 0.0)[0] == 16.0


@settings(max_examples=80, deadline=None)
@given(
    values=st.lists(st.floats(0.0, 60.0), min_size=3, max_size=3),
    release=st.lists(st.floats(0.0, 60.0), min_size=3, max_size=3),
    after=st.lists(st.floats(0.0, 90.0), min_size=2 * len(TEAMS), max_size=2 * len(TEAMS)),
    held=st.sampled_from([(TEAMS[3], TEAMS[4]), (TEAMS[3], TEAMS[5]), (TEAMS[4], TEAMS[5])]),
)
def test_a_joint_move_never_makes_things_worse_and_gives_no_robot_two_tasks(
    values: list[float], release: list[float], after: list[float], held: tuple[tuple[str, ...], ...]
) -> None:
    now = dict(zip(ROBOTS, values, strict=True))
    bids = {
        (task, team): tuple(after[i * len(TEAMS) + j] for _ in team)
        for i, task in enumerate(("a", "b"))
        for j, team in enumerate(TEAMS)
    }
    moves = choose_joint_move(
        now,
        dict(zip(ROBOTS, release, strict=True)),
        bids,
        {"a": held[0], "b": held[1]},
        "makespan",
        0.0,
        1e-3,
    )
    if not moves:
        return
    assert sorted(m.task_id for m in moves) == ["a", "b"]
    members = [r for m in moves for r in m.team]
    assert len(members) == len(set(members))
    trial = dict(now)
    for robot in {r for team in held for r in team}:
        trial[robot] = release[ROBOTS.index(robot)]
    for move in moves:
        trial.update(zip(move.team, move.values, strict=True))
    assert improves(team_objective(trial, "makespan", 0.0), team_objective(now, "makespan", 0.0), 1e-3)


def test_joint_team_trades_need_team_trading() -> None:
    with pytest.raises(ValueError, match="joint_team_trades = true needs team_trading = true"):
        MarketConfig(joint_team_trades=True)
    assert MarketConfig(joint_team_trades=True, team_trading=True).joint_team_trades


def test_recreations_are_on_wherever_trades_run_unless_set() -> None:
    assert MarketConfig().recreate_in_use
    assert not MarketConfig(trading=False).recreate_in_use
    assert not MarketConfig(recreate=False).recreate_in_use
    assert MarketConfig(recreate=True).recreate_in_use
    with pytest.raises(ValueError, match="recreate = true needs trading = true"):
        MarketConfig(recreate=True, trading=False)


def test_only_a_kick_gets_out_of_the_local_optimum() -> None:
    """Every rollout, detour and exchange (plain and wide) of this recreation ends at 18 s: the
    plan is a local optimum of them all.  Its tail relabelled (d and e handed to other robots)
    is no better, but the exchanges that go on from it reach 17 s: d by r3 alone, a by r1."""
    found = {}
    for kicks in (0, 24):
        made = kicked_recreation.recreation(kicks)
        kicked_recreation.drive(made)
        found[kicks] = made.result()
    assert team_objective(Recreation.values_after(made, found[0]), "makespan", 0.0)[0] == 18.0
    best = found[24]
    assert team_objective(Recreation.values_after(made, best), "makespan", 0.0)[0] == 17.0
    assert sorted(p.task_id for p in best) == sorted(kicked_recreation.TASKS)  # every task once
    assert [(p.task_id, p.team) for p in best] == [
        ("d", ("r3",)),
        ("c", ("r2",)),
        ("b", ("r2",)),
        ("e", ("r1",)),
        ("a", ("r1",)),
    ]


def _steps_of(made: Recreation) -> list[kicked_recreation.Asked]:
    """Drive ``made`` as :func:`kicked_recreation.drive` does; what each step asked."""
    asked: list[kicked_recreation.Asked] = []
    kicked_recreation.drive(made, asked=asked)
    return asked


def test_a_kick_keeps_the_plan_before_its_middle_step() -> None:
    """A kick relabels the best plan's tail from its middle step on: every step a kick's replay
    prices comes after at least the first half of the plan's placements, kept as they were."""
    steps = _steps_of(kicked_recreation.recreation(24))
    kicked = [placed for order, placed, _, _ in steps if order.startswith("kick")]
    assert kicked, "no kick was replayed"
    assert min(kicked) >= len(kicked_recreation.TASKS) // 2


def test_a_named_pair_bid_is_asked_of_the_robot_that_invites() -> None:
    """A replayed step that names its bids asks, for each, the robot that makes it: the robot
    alone, or the pair's smaller id, which invites the other (protocol 13); the other is not
    asked to price."""
    steps = _steps_of(kicked_recreation.recreation(24))
    named = [(repricing, wanted) for _, _, repricing, wanted in steps if wanted]
    assert any(len(team) == 2 for _, wanted in named for _, team in wanted), "no pair bid was named"
    for repricing, wanted in named:
        assert set(repricing) == {min(team) for _, team in wanted}


def test_the_search_stops_once_a_robot_sent_its_frames() -> None:
    """The steps' frames come out of the gate's burst per sender (the simulator delivers a
    whole recreation at one instant): once a robot sent ``max_frames`` to the recreation, it
    searches no more, and makes the best plan found so far, never one worse than the plan."""
    free = kicked_recreation.recreation(24)
    run(free, kicked_recreation.PRICE)
    most = max(free.frames.values())
    capped = kicked_recreation.recreation(24)
    capped.max_frames = most // 3
    run(capped, kicked_recreation.PRICE)
    assert capped.steps < free.steps
    # a step under way when the cap is reached, then at most a call per task to price the best again
    assert max(capped.frames.values()) <= capped.max_frames + 1 + len(kicked_recreation.TASKS)
    best = capped.result()
    assert best and sorted(p.task_id for p in best) == sorted(kicked_recreation.TASKS)
    assert improves(team_objective(capped.values_after(best), "makespan", 0.0), capped.before, 1e-3)


@pytest.mark.parametrize("share", [2, 3, 5])
def test_the_frame_cap_is_exact_no_step_starts_once_a_robot_reached_it(share: int) -> None:
    """``max_frames`` is what a robot may send, not one more: a step is asked of a robot only
    while every robot sent fewer, so (with no repricing of the best plan afterwards: its bids
    never go stale here) the robot that sent most sent exactly the cap.  Each step asks a robot
    for one frame (the driver here, as protocol 14's later steps), so a search that starts one
    step too many ends one frame over."""
    free = kicked_recreation.recreation(24)
    free.fresh_steps = 10**6
    run(free, kicked_recreation.PRICE)
    most = max(free.frames.values())
    capped = kicked_recreation.recreation(24)
    capped.fresh_steps = 10**6
    capped.max_frames = most // share
    assert capped.max_frames > 1
    run(capped, kicked_recreation.PRICE)
    assert max(capped.frames.values()) == capped.max_frames


def test_a_kicked_recreation_is_the_same_under_any_hash_seed() -> None:
    """The relabellings, their descents and the plan made do not depend on the order of sets
    or dicts of strings: processes with different hash seeds price the same steps in the same
    order and make the same plan."""
    printed = set()
    for hashseed in ("1", "2", "3"):
        done = subprocess.run(
            [sys.executable, "-m", "tests.support.kicked_recreation"],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONHASHSEED": hashseed},
        )
        printed.add(done.stdout)
    assert len(printed) == 1
    assert "('a', ('r1',)" in printed.pop()


def test_a_seeded_recreation_replays_its_seed_and_exchanges_go_on_from_it() -> None:
    """A line shift's recreation (:mod:`auctioneer.line_shifts`): no rollout (``width`` 0), only
    the seeded plan replayed (r3 takes both tasks: 24 s against the plan's 30 s), and the
    exchanges go on from it to a better plan (a to r2, b to r3: 22 s)."""
    price = {
        ("a", ("r1",)): 20.0,
        ("a", ("r2",)): 12.0,
        ("a", ("r3",)): 10.0,
        ("b", ("r2",)): 15.0,
        ("b", ("r3",)): 14.0,
        ("b", ("r1",)): 30.0,
    }
    seed = (("a", ("r3",)), ("b", ("r3",)))

    def seeded(seeds: tuple[tuple[tuple[str, tuple[str, ...]], ...], ...]) -> Recreation:
        made = makespan_recreation(("a", "b"), {"a": ("r1",), "b": ("r2",)}, width=0, exchanges=16)
        made.seeds = seeds
        assert made.start({"r1": 30.0, "r2": 25.0, "r3": 0.0}, {"r1": 10.0, "r2": 10.0})
        return made

    unseeded = seeded(())
    run(unseeded, price)
    assert unseeded.result() == ()  # no rollout, no seed: nothing to make
    recreation = seeded((seed,))
    run(recreation, price)
    best = recreation.result()
    assert sorted((p.task_id, p.team) for p in best) == [("a", ("r2",)), ("b", ("r3",))]
    assert team_objective(recreation.values_after(best), "makespan", 0.0)[0] == pytest.approx(22.0)


@settings(max_examples=60, deadline=None)
@given(
    tasks=TASKS,
    costs=COSTS,
    held=HELD,
    now=NOW,
    seed_teams=st.lists(st.sampled_from(TEAMS), min_size=4, max_size=4),
    order=st.permutations(range(4)),
    width=st.integers(0, 2),
    exchanges=st.integers(0, 40),
)
def test_a_seeded_recreation_never_makes_the_objective_worse_and_places_every_task_once(
    tasks: int,
    costs: list[float],
    held: list[tuple[str, ...]],
    now: list[float],
    seed_teams: list[tuple[str, ...]],
    order: list[int],
    width: int,
    exchanges: int,
) -> None:
    ids = tuple(f"t{i}" for i in range(tasks))
    price = {(t, team): costs[i * len(TEAMS) + j] for i, t in enumerate(ids) for j, team in enumerate(TEAMS)}
    values = dict(zip(ROBOTS, now, strict=True))
    seed = tuple((ids[i], tuple(sorted(seed_teams[i]))) for i in order if i < tasks)
    recreation = makespan_recreation(
        ids, {t: held[i] for i, t in enumerate(ids)}, width=width, exchanges=exchanges, max_steps=200
    )
    recreation.seeds = (seed,)
    assert recreation.start(values, dict.fromkeys(ROBOTS, 0.0))
    steps = run(recreation, price)
    best = recreation.result()
    seeded = dict.fromkeys(ROBOTS, 0.0)  # every robot's value with the tasks released
    for task, team in seed:
        seeded.update(dict.fromkeys(team, max(seeded[r] for r in team) + price[(task, team)]))
    seed_beats = improves(
        team_objective(seeded, "makespan", 0.0), team_objective(values, "makespan", 0.0), 1e-3
    )
    if width == 0 and not seed_beats:
        assert not best  # no rollout: only the seed and the exchanges around a better one
    elif width == 0:
        assert best  # the seed beats the plan: made, or a better plan the exchanges found
    if best:
        check_made(recreation, ids, values, price, steps, recreation.fresh_steps)
