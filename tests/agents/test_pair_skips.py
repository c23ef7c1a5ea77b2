"""The inviter skips a pair of slots whose price cannot beat the best one so far
(``RobotAgent._pair_loses``): the pair bid must be the one of pricing every pair of slots, to
the bit, and the skip must actually happen.

Each case builds two identical robots, one of which prices every pair (its ``_pair_loses``
always says no), on random worlds, schedules of committed visits, partners and the partner's
offered earlier slots, for rendezvous and push tasks under both objectives.
"""

from __future__ import annotations

import random
from typing import Any

from agents.kinds import pricing_for
from agents.pair_insertion import least_tail, slots, with_tail
from agents.pricing import Availability, NoBid
from agents.robot import RobotAgent, _Auction
from agents.schedule import single_job
from meetpoint import World
from protocol.messages import Objective, PushTask, RendezvousTask, TeamSlot, VisitTask
from tests.support.oracle import rect


class _Counting(RobotAgent):
    skipped = 0

    def _pair_loses(self, *args: Any, **kwargs: Any) -> bool:
        skip = super()._pair_loses(*args, **kwargs)
        _Counting.skipped += skip
        return skip


class _PricingEvery(RobotAgent):
    def _pair_loses(self, *args: Any, **kwargs: Any) -> bool:
        return False


def _world(rng: random.Random) -> World:
    obstacles = [rect(x, y, x + 2.0, y + 1.5) for x, y in ((5.0, 5.0), (12.0, 9.0), (7.0, 14.0))]
    return World(obstacles=obstacles[: rng.randint(0, 3)], bounds=(0.0, 0.0, 20.0, 20.0))


def _point(rng: random.Random, world: World) -> tuple[float, float]:
    while True:
        p = (round(rng.uniform(0.5, 19.5), 3), round(rng.uniform(0.5, 19.5), 3))
        if world.is_free(p):
            return p


def _robot(cls: type[RobotAgent], world: World, rng: random.Random, visits: list[VisitTask]) -> RobotAgent:
    agent = cls("r1", "s", world, (1.0, 1.0), round(rng.uniform(0.6, 1.4), 3), pair_slots=4)
    agent.start(0.0)
    for task in visits:
        job = single_job(task, "r1", 0.0)
        assert job is not None
        agent.schedule.commit(agent.schedule.best_insertion(job, "makespan", 0.0))
    return agent


def _case(seed: int) -> tuple[Any, Any]:
    """The pair bid (or the refusal) of both robots for one random case."""
    rng = random.Random(seed)
    world = _world(rng)
    visits = [VisitTask(id=f"v{i}", location=_point(rng, world)) for i in range(rng.randint(1, 4))]
    objective: Objective = rng.choice(["makespan", "total-time"])
    task: RendezvousTask | PushTask
    if rng.random() < 0.5:
        task = RendezvousTask(id="m")
    else:
        solo = rng.choice([0.0, round(rng.uniform(0.1, 0.5), 3)])
        task = PushTask(
            id="b", box=_point(rng, world), goal=_point(rng, world), solo_speed=solo, joint_speed=1.0
        )
    partner = Availability(
        robot="r2",
        position=_point(rng, world),
        speed=round(rng.uniform(0.6, 1.4), 3),
        ready_at=round(rng.uniform(0.0, 30.0), 3),
    )
    offered = tuple(
        TeamSlot(
            position=_point(rng, world),
            ready_at=round(rng.uniform(0.0, partner.ready_at), 3),
            tail=round(rng.uniform(0.0, 20.0), 3),
            tail_legs=rng.randint(1, 3),
            tail_offset=round(rng.uniform(-60.0, 20.0), 3),
        )
        for _ in range(rng.randint(0, 3))
    )
    answers = []
    for cls in (_Counting, _PricingEvery):
        agent = _robot(cls, world, random.Random(seed), visits)
        auction = _Auction(
            auction_id="a1", tasks={task.id: task}, deadline=0.0, objective=objective, earliest_start=0.0
        )
        try:
            answers.append(agent._best_pair_quote(auction, task, partner, offered))
        except NoBid as exc:
            answers.append(str(exc))
    return answers[0], answers[1]


def test_skipping_pairs_of_slots_that_cannot_win_gives_the_bid_of_pricing_every_pair() -> None:
    _Counting.skipped = 0
    for seed in range(30):
        skipping, every = _case(seed)
        assert skipping == every, seed
    assert _Counting.skipped > 0, "no case skipped a pair: the test checks nothing"


def test_the_least_tail_is_no_costlier_than_the_tail_from_any_end() -> None:
    rng = random.Random(7)
    world = _world(rng)
    visits = [VisitTask(id=f"v{i}", location=_point(rng, world)) for i in range(4)]
    agent = _robot(RobotAgent, world, rng, visits)
    task = RendezvousTask(id="m")
    checked = 0
    for slot in slots(agent.schedule, task, not_before=0.0, now=0.0, limit=4, known_end=False):
        least = least_tail(agent.schedule, slot, pricing_for(task.kind).team_end(task))
        for _ in range(20):
            real = with_tail(agent.schedule, slot, _point(rng, world))
            assert least.tail <= real.tail and least.tail_offset <= real.tail_offset
            checked += 1
    assert checked >= 20, "no earlier slot to check"
