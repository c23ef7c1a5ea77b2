"""Two (or three) robot agents driven by hand over a bus of encoded bytes; the test is the
auctioneer.  Routes reported in ``TaskProgress`` are checked by an independent checker
(``tests/support/agents.py``: speeds per phase, shapely for obstacles)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest

from agents.robot import RobotAgent, timer_name
from auctioneer.bid_book import BookedBid
from protocol.actions import BROADCAST, PeerLost, TimerFired
from protocol.messages import (
    AUCTIONEER_ID,
    AwardAck,
    CallForBids,
    CancelTask,
    PushTask,
    RendezvousTask,
    TaskProgress,
    TeamAnswer,
    TeamInvite,
    TeamReply,
    VisitTask,
)
from tests.support.agents import (
    SPEC,
    SPEEDS,
    STARTS,
    WORLD,
    Bus,
    Phase,
    award_of,
    call_for_bids,
    position_on,
    route_problems,
)
from tests.support.oracle import Oracle

PUSH = PushTask(id="b", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.2, joint_speed=1.0)
FAR = VisitTask(id="far", location=(17.0, 17.0))


def make_bus(*names: str, **kwargs: Any) -> Bus:
    robots = {n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n], **kwargs) for n in names}
    bus = Bus(robots=robots)
    bus.start()
    return bus


def call(bus: Bus, *tasks: Any, to: str = BROADCAST, window: float = 0.2, **kw: Any) -> str:
    auction = bus.next_id()
    bus.send(to, call_for_bids(bus, auction, tasks, window, **kw))
    return auction


def bids(bus: Bus, auction: str, task_id: str, team_size: int | None = None) -> list[BookedBid]:
    found = bus.bids(auction_id=auction, task_id=task_id)
    return [b for b in found if team_size is None or len(b.plan.robots) == team_size]


def award(bus: Bus, bid: BookedBid, ack_within: float = 1.0) -> dict[str, AwardAck]:
    """Award ``bid`` to its robots at the current time; returns each robot's acknowledgement."""
    msg = award_of(bus, bid, ack_within)
    before = len(bus.to_auctioneer)
    for robot in bid.plan.robots:
        bus.send(robot, msg)
    acks = [m for m in bus.to_auctioneer[before:] if isinstance(m, AwardAck)]
    return {a.sender: a for a in acks}


def progress(bus: Bus, task_id: str, robot: str) -> list[TaskProgress]:
    return [
        m
        for m in bus.to_auctioneer
        if isinstance(m, TaskProgress) and m.task_id == task_id and m.sender == robot
    ]


def done_route(bus: Bus, task_id: str, robot: str) -> TaskProgress:
    (done,) = [p for p in progress(bus, task_id, robot) if p.status == "done"]
    return done


# --------------------------------------------------------------------------- pair bids


def test_a_pair_bid_is_sent_only_after_the_partner_consents() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, PUSH)
    invites = [m for _, to, m in bus.sent if isinstance(m, TeamInvite)]
    assert [(m.sender, m.partner) for m in invites] == [("r1", "r2")], "only the smaller id invites"
    kinds = [(m.kind, m.sender) for m in bus.to_auctioneer if m.kind in ("team_reply", "bids")]
    (pair,) = bids(bus, auction, "b", team_size=2)
    replies = bus.answers(auction_id=auction, task_id="b", consent=True)
    assert len(replies) == 1 and replies[0][0].sender == "r2" and replies[0][0].inviter == "r1"
    assert bus.to_auctioneer.index(replies[0][0]) < bus.frame_of(pair), kinds
    assert pair.sender == "r1" and pair.plan.robots == ("r1", "r2")
    assert pair.plan.meet_point is not None and pair.plan.meet_time is not None
    # The reply carries r2's availability: where it is, and no earlier than the award time.
    assert (replies[0][1].position, replies[0][1].ready_at) == (STARTS["r2"], pytest.approx(0.2))
    singles = bids(bus, auction, "b", team_size=1)
    assert {b.sender for b in singles} == {"r1", "r2"}
    assert pair.price < min(b.price for b in singles), "the team beats pushing alone"


def test_a_robot_numbers_its_messages_under_the_incarnation_it_was_given() -> None:
    """A live driver gives each life of a robot an incarnation prefix (``msg_prefix``) so that
    its message ids never repeat an earlier life's, which the receivers' gates would refuse as
    duplicates: every frame the robot sends, to the auctioneer or to a partner, carries it, and
    no two the same id."""
    robots = {n: RobotAgent(n, "s", WORLD, STARTS[n], SPEEDS[n]) for n in ("r1", "r2")}
    robots["r1"].msg_prefix = "i1700000000500.m"
    bus = Bus(robots=robots)
    bus.start()
    call(bus, PUSH, FAR)
    by_id: dict[str, Any] = {}
    for sender, _, message in bus.sent:
        if sender == "r1":  # one message sent to several receivers keeps its id, no other has it
            assert by_id.setdefault(message.msg_id, message) == message
    assert len(by_id) >= 3  # its state, an invitation and its bids
    assert all(i.startswith("i1700000000500.m") for i in by_id)
    assert all(not m.msg_id.startswith("i") for sender, _, m in bus.sent if sender == "r2")


def test_a_partner_gets_one_invitation_and_answers_once_per_call() -> None:
    bus = make_bus("r1", "r2")
    meet = RendezvousTask(id="m")
    auction = call(bus, PUSH, FAR, meet)
    (invite,) = [m for _, _, m in bus.sent if isinstance(m, TeamInvite)]
    assert (invite.sender, invite.partner, invite.tasks) == ("r1", "r2", ("b", "m")), "the call's order"
    replies = [m for _, to, m in bus.sent if isinstance(m, TeamReply) and to == "r1"]
    assert len(replies) == 1 and [a.task_id for a in replies[0].answers] == ["b", "m"]
    assert all(a.consent for a in replies[0].answers)
    assert bus.received("team_reply") == replies, "the auctioneer gets the same frame"
    (push,) = bids(bus, auction, "b", team_size=2)
    (rendezvous,) = bids(bus, auction, "m", team_size=2)
    assert bus.frame_of(push) == bus.frame_of(rendezvous), "one frame of bids for the one reply"


def test_a_task_for_three_or_more_is_invited_to_in_a_frame_of_its_own() -> None:
    bus = make_bus("r1", "r2", "r3")
    crowd = PushTask(
        id="c", box=(2.0, 9.0), goal=(18.0, 9.0), solo_speed=0.0, joint_speed=0.5, team_speeds=(0.8,)
    )
    meet = RendezvousTask(id="m")
    call(bus, meet, crowd, PUSH)
    frames = [(m.partner, m.tasks) for _, _, m in bus.sent if isinstance(m, TeamInvite) and m.sender == "r1"]
    assert sorted(frames) == [("r2", ("c",)), ("r2", ("m", "b")), ("r3", ("c",)), ("r3", ("m", "b"))]
    alone = [p for p, tasks in frames if tasks == ("c",)]
    assert len(alone) == 2, frames


def test_a_refused_invitation_yields_no_pair_bid() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, PUSH, to="r1")  # r2 has not heard of the auction: it keeps the invite
    assert not bus.received("team_reply")
    bus.run_until(0.5)  # the call reaches r2 after bidding closed: it answers, refusing
    cfb = CallForBids(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id=bus.next_id(),
        auction_id=auction,
        round=0,
        tasks=(PUSH,),
        deadline=0.2,
        robots=("r1", "r2"),
    )
    bus.send("r2", cfb)
    ((reply, answer),) = bus.answers()
    assert answer.consent is False and reply.inviter == "r1"
    assert not bids(bus, auction, "b", team_size=2)
    assert any(log.event == "partner_declined" for rid, log in bus.logs if rid == "r1")


def test_a_consent_nobody_asked_for_yields_no_pair_bid() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, PUSH, team_bids=False)
    assert not [m for _, _, m in bus.sent if isinstance(m, TeamInvite)]
    forged = TeamReply(
        swarm="s",
        sender="r2",
        msg_id="x1",
        auction_id=auction,
        inviter="r1",
        speed=1.5,
        answers=(TeamAnswer(task_id="b", consent=True, position=STARTS["r2"], ready_at=0.2),),
    )
    bus.send("r1", forged)
    assert not bids(bus, auction, "b", team_size=2)
    assert len(bids(bus, auction, "b", team_size=1)) == 2


def test_an_invitation_for_work_one_robot_does_is_refused() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, FAR)
    invite = TeamInvite(
        swarm="s", sender="r1", msg_id="x1", auction_id=auction, tasks=("far",), partner="r2", speed=1.0
    )
    bus.send("r2", invite)
    ((_, answer),) = bus.answers()
    assert answer.consent is False
    assert not bids(bus, auction, "far", team_size=2)


def test_max_partners_limits_the_invitations() -> None:
    bus = make_bus("r1", "r2", "r3", max_partners=1)
    call(bus, RendezvousTask(id="m"))
    invites = sorted((m.sender, m.partner) for _, _, m in bus.sent if isinstance(m, TeamInvite))
    # r1 invites one of r2/r3 (the nearer by its estimate), r2 invites r3, r3 nobody.
    assert invites == [("r1", "r2"), ("r2", "r3")]


def test_robots_missing_from_the_call_are_not_invited() -> None:
    bus = make_bus("r1", "r2", "r3")
    call(bus, RendezvousTask(id="m"), robots=("r1", "r3"))  # r2 is gone, as far as the market knows
    invites = [m.partner for _, _, m in bus.sent if isinstance(m, TeamInvite) and m.sender == "r1"]
    assert invites == ["r3"]


# --------------------------------------------------------------------------- awards and progress


def phases_for(task: Any, role: str, robot: str, p: TaskProgress) -> list[Phase]:
    speed = SPEEDS[robot]
    if isinstance(task, PushTask) and role == "pusher":
        assert p.box_route
        meet_time = p.box_route[-1][0] if p.meet_point is None else None
        phases = [Phase(-math.inf, speed), Phase(p.box_route[0][0], task.solo_speed)]
        if p.meet_point is not None:
            meet_time = next(t for t, x, y in p.box_route if (x, y) == p.meet_point)
            phases.append(Phase(meet_time, task.joint_speed))
        return phases
    if isinstance(task, PushTask):
        assert p.meet_point is not None
        meet_time = next(t for t, x, y in p.route if (x, y) == p.meet_point)
        return [Phase(-math.inf, speed), Phase(meet_time, task.joint_speed)]
    return [Phase(-math.inf, speed)]


def test_an_awarded_pair_push_and_visit_run_to_done_with_valid_routes() -> None:
    bus = make_bus("r1", "r2")
    first = call(bus, PUSH)
    bus.run_until(0.2)
    (pair,) = bids(bus, first, "b", team_size=2)
    acks = award(bus, pair)
    assert {r: a.accepted for r, a in acks.items()} == {"r1": True, "r2": True}
    for robot in ("r1", "r2"):
        timers = bus.timers_of(robot)
        assert timers[timer_name("b", "done")] == pytest.approx(pair.plan.finish_time)
        states = [m for m in bus.received("robot_state", robot=robot)]
        assert states[-1].ready_at == pytest.approx(pair.plan.finish_time)
        assert states[-1].position == pytest.approx(PUSH.goal)
    second = call(bus, FAR)
    bus.run_until(0.4)
    best = min(bids(bus, second, "far"), key=lambda b: b.price)
    assert best.plan.start_time == pytest.approx(pair.plan.finish_time), "after the pair anchor"
    assert award(bus, best)[best.plan.robots[0]].accepted
    bus.run_until(1000.0)

    for robot in ("r1", "r2"):
        statuses = [p.status for p in progress(bus, "b", robot)]
        assert statuses == ["started", "done"]
        assert {p.auction_id for p in progress(bus, "b", robot)} == {pair.auction_id}
        done = done_route(bus, "b", robot)
        assert done.time == pytest.approx(pair.plan.finish_time)
        assert done.meet_point == pair.plan.meet_point
        role = "pusher" if robot == pair.plan.robots[0] else "helper"
        assert bool(done.box_route) == (role == "pusher")
        problems = route_problems(
            done.route, phases_for(PUSH, role, robot, done), SPEC["obstacles"], SPEC["clearance"]
        )
        assert not problems
        assert done.route[0][1:] == STARTS[robot] and done.route[0][0] == 0.0
        assert position_on(done.route, pair.plan.meet_time) == pytest.approx(pair.plan.meet_point)
        assert done.route[-1][1:] == pytest.approx(PUSH.goal)
    box = done_route(bus, "b", pair.plan.robots[0]).box_route
    assert box[0][1:] == PUSH.box and box[-1][1:] == pytest.approx(PUSH.goal)
    assert not route_problems(
        box,
        [Phase(-math.inf, PUSH.solo_speed), Phase(pair.plan.meet_time, PUSH.joint_speed)],
        SPEC["obstacles"],
        SPEC["clearance"],
    )
    who = best.plan.robots[0]
    visit = done_route(bus, "far", who)
    assert visit.route[0] == done_route(bus, "b", who).route[-1], "routes join up"
    assert visit.route[-1][1:] == FAR.location
    assert visit.time == pytest.approx(best.plan.finish_time)
    assert not route_problems(
        visit.route, [Phase(-math.inf, SPEEDS[who])], SPEC["obstacles"], SPEC["clearance"]
    )
    assert not any(bus.timers_of(r) for r in bus.robots)


def test_a_pair_pushes_no_faster_than_its_slower_robot_and_both_time_it_alike() -> None:
    # r1 (0.5 m/s) is slower than the box's joint speed (1.0): the pair pushes at 0.5.  The helper
    # (1.5 m/s) learns r1's speed from the invitation; both finish at the plan's time.
    speeds = {"r1": 0.5, "r2": 1.5}
    bus = Bus(robots={n: RobotAgent(n, "s", WORLD, STARTS[n], k) for n, k in speeds.items()})
    bus.start()
    auction = call(bus, PUSH)
    bus.run_until(0.2)
    (invite,) = [m for _, _, m in bus.sent if isinstance(m, TeamInvite)]
    assert invite.speed == 0.5
    (pair,) = bids(bus, auction, "b", team_size=2)
    assert all(a.accepted for a in award(bus, pair).values())
    bus.run_until(1000.0)
    assert pair.plan.meet_point is not None and pair.plan.meet_time is not None
    oracle = Oracle(SPEC["obstacles"], SPEC["bounds"], SPEC["clearance"])
    together = oracle.distance(pair.plan.meet_point, PUSH.goal) / 0.5
    assert pair.plan.finish_time == pytest.approx(pair.plan.meet_time + together, rel=1e-6)
    for robot in speeds:
        done = done_route(bus, "b", robot)
        assert done.time == pytest.approx(pair.plan.finish_time)
        legs = zip(done.route, done.route[1:], strict=False)
        fastest = max(math.dist(p[1:], q[1:]) / (q[0] - p[0]) for p, q in legs if q[0] > p[0])
        assert fastest <= speeds[robot] * (1 + 1e-9)


def test_a_rendezvous_is_done_when_both_are_at_the_meeting_point() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, RendezvousTask(id="m"), objective="total-time")
    bus.run_until(0.2)
    (pair,) = bids(bus, auction, "m", team_size=2)
    assert pair.price == pytest.approx(pair.plan.finish_time) == pytest.approx(pair.plan.meet_time)
    assert all(a.accepted for a in award(bus, pair).values())
    bus.run_until(100.0)
    for robot in ("r1", "r2"):
        done = done_route(bus, "m", robot)
        assert done.route[-1] == pytest.approx((pair.plan.meet_time, *pair.plan.meet_point))
        assert not route_problems(
            done.route, [Phase(-math.inf, SPEEDS[robot])], SPEC["obstacles"], SPEC["clearance"]
        )


# --------------------------------------------------------------------------- refusals


def test_an_award_that_no_longer_fits_is_refused_with_a_reason() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, PUSH, FAR)
    bus.run_until(0.2)
    (pair,) = bids(bus, auction, "b", team_size=2)
    (far,) = [b for b in bids(bus, auction, "far") if b.sender == "r2"]
    assert award(bus, far)["r2"].accepted  # r2 now goes far away first
    acks = award(bus, pair)
    assert acks["r2"].accepted is False
    assert "no longer fits" in acks["r2"].reason and "meeting" in acks["r2"].reason
    assert bus.robots["r2"].schedule.leg("b") is None, "not double-booked"


def test_an_award_without_a_bid_or_after_its_ack_deadline_is_refused() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, FAR, RendezvousTask(id="m"), team_bids=False)
    bus.run_until(0.2)
    (r1_far,) = [b for b in bids(bus, auction, "far") if b.sender == "r1"]
    late = award(bus, r1_far, ack_within=-0.1)
    assert late["r1"].accepted is False and "deadline" in late["r1"].reason
    forged = dataclasses.replace(
        r1_far,
        task_id="m",
        plan=r1_far.plan.model_copy(
            update={"robots": ("r1", "r2"), "meet_point": (4.0, 4.0), "meet_time": 9.0}
        ),
    )
    acks = award(bus, forged)
    assert acks["r1"].accepted is False and "no consent or bid" in acks["r1"].reason
    assert acks["r2"].accepted is False
    assert bus.robots["r1"].schedule.legs == [] and bus.robots["r2"].schedule.legs == []


def test_a_repeated_award_is_acknowledged_again_without_committing_twice() -> None:
    bus = make_bus("r1")
    auction = call(bus, FAR)
    bus.run_until(0.2)
    (bid,) = bids(bus, auction, "far")
    assert award(bus, bid)["r1"].accepted
    assert award(bus, bid)["r1"].accepted
    assert len(bus.robots["r1"].schedule.legs) == 1


# --------------------------------------------------------------------------- cancellation


def two_visits(bus: Bus) -> tuple[BookedBid, BookedBid]:
    first = call(bus, VisitTask(id="v1", location=(2.0, 17.0)))
    bus.run_until(0.2)
    (b1,) = bids(bus, first, "v1")
    assert award(bus, b1)["r1"].accepted
    second = call(bus, VisitTask(id="v2", location=(2.0, 3.0)))
    bus.run_until(0.4)
    (b2,) = bids(bus, second, "v2")
    assert award(bus, b2)["r1"].accepted
    return b1, b2


def cancel(bus: Bus, task_id: str, to: str = "r1") -> None:
    bus.send(
        to,
        CancelTask(
            swarm="s", sender=AUCTIONEER_ID, msg_id=bus.next_id(), task_id=task_id, reason="withdrawn"
        ),
    )


def test_cancelling_a_task_not_yet_started_drops_it_and_its_timers() -> None:
    bus = make_bus("r1")
    b1, b2 = two_visits(bus)
    assert b2.plan.start_time == pytest.approx(b1.plan.finish_time)
    assert timer_name("v2", "start") in bus.timers_of("r1")
    cancel(bus, "v2")
    assert set(bus.timers_of("r1")) == {timer_name("v1", "done")}
    state = bus.received("robot_state", robot="r1")[-1]
    assert state.ready_at == pytest.approx(b1.plan.finish_time)
    bus.run_until(100.0)
    assert not progress(bus, "v2", "r1")
    assert [p.status for p in progress(bus, "v1", "r1")] == ["started", "done"]


def test_cancelling_a_started_task_stops_the_robot_and_retimes_the_rest() -> None:
    bus = make_bus("r1")
    _, b2 = two_visits(bus)
    bus.run_until(3.2)  # on its way to v1 since 0.2: 3 m done
    cancel(bus, "v1")
    (failed,) = [p for p in progress(bus, "v1", "r1") if p.status == "failed"]
    assert "cancelled" in failed.reason and failed.time == pytest.approx(3.2)
    assert failed.route[-1] == pytest.approx((3.2, 2.0, 10.0))
    bus.run_until(100.0)
    v2 = done_route(bus, "v2", "r1")
    assert v2.route[0] == failed.route[-1], "the next task starts where the robot stopped"
    assert v2.time == pytest.approx(3.2 + 7.0) and v2.time < b2.plan.finish_time
    for route in (failed.route, v2.route):
        assert not route_problems(route, [Phase(-math.inf, 1.0)], SPEC["obstacles"], SPEC["clearance"])


def test_cancelling_a_pair_task_releases_the_partner() -> None:
    bus = make_bus("r1", "r2")
    auction = call(bus, RendezvousTask(id="m"))
    bus.run_until(0.2)
    (pair,) = bids(bus, auction, "m", team_size=2)
    award(bus, pair)
    cancel(bus, "m", to="r2")  # e.g. r1 was lost: the auctioneer releases r2
    bus.robots["r2"].handle(PeerLost(robot="r1"), bus.now)
    assert bus.robots["r2"].schedule.legs == []
    assert "r1" not in bus.robots["r2"].peers


def test_a_robot_told_it_was_lost_gives_up_all_its_work_and_never_reports_it_done() -> None:
    bus = make_bus("r1")
    two_visits(bus)
    bus.run_until(3.2)  # on its way to v1 since 0.2: 3 m done; v2 not started
    bus._perform("r1", bus.robots["r1"].handle(PeerLost(robot="r1"), bus.now))
    assert bus.robots["r1"].schedule.legs == [] and not bus.timers_of("r1")
    (v1,) = [p for p in progress(bus, "v1", "r1") if p.status == "failed"]
    assert v1.time == pytest.approx(3.2) and v1.route[-1] == pytest.approx((3.2, 2.0, 10.0))
    (v2,) = progress(bus, "v2", "r1")
    assert v2.status == "failed" and v2.route == ()
    assert "lost" in v1.reason and "lost" in v2.reason
    state = bus.received("robot_state", robot="r1")[-1]
    assert state.position == pytest.approx((2.0, 10.0)) and state.ready_at == pytest.approx(3.2)
    bus.run_until(100.0)
    assert all(p.status != "done" for p in progress(bus, "v1", "r1") + progress(bus, "v2", "r1"))
    cancel(bus, "v2")  # the auctioneer's cancel of the re-auctioned work finds nothing to drop
    assert not [p for p in progress(bus, "v2", "r1") if p.status != "failed"]


# --------------------------------------------------------------------------- odds and ends


def test_stale_timers_and_foreign_messages_are_ignored() -> None:
    bus = make_bus("r1")
    r1 = bus.robots["r1"]
    assert r1.handle(TimerFired(name=timer_name("ghost", "done")), 1.0) == []
    foreign = CancelTask(swarm="other", sender=AUCTIONEER_ID, msg_id="x", task_id="v")
    (log,) = r1.handle(foreign, 1.0)
    assert log.event == "foreign_swarm"  # type: ignore[union-attr]
    fake = CancelTask(swarm="s", sender="r2", msg_id="x", task_id="v")
    (log,) = r1.handle(fake, 1.0)
    assert log.event == "not_from_auctioneer"  # type: ignore[union-attr]


def test_bad_construction_is_refused_with_a_clear_error() -> None:
    with pytest.raises(ValueError, match="inside an obstacle"):
        RobotAgent("r1", "s", WORLD, (10.0, 9.0), 1.0)
    with pytest.raises(ValueError, match="speed"):
        RobotAgent("r1", "s", WORLD, (1.0, 1.0), 0.0)
    with pytest.raises(ValueError, match="reserved"):
        RobotAgent(AUCTIONEER_ID, "s", WORLD, (1.0, 1.0), 1.0)
    with pytest.raises(RuntimeError, match="start"):
        RobotAgent("r1", "s", WORLD, (1.0, 1.0), 1.0).handle(TimerFired(name="x"), 0.0)
