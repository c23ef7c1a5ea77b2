"""The conformance rules' checks on hand-made records: each one fails on the breach it names and
passes on the conforming frames (prices worked out by hand, not by the pricing it checks)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from launch_scripts.runtime.live import MarketClock
from launch_scripts.scenario.schema import load_scenario
from launch_scripts.testing.conformance import rules
from launch_scripts.testing.conformance.stage import Record, Seen
from protocol import keys
from protocol.messages import (
    AUCTIONEER_ID,
    Award,
    AwardAck,
    Bid,
    Bids,
    CallForBids,
    CancelTask,
    Message,
    PlanSummary,
    RobotState,
    TaskProgress,
    TeamAnswer,
    TeamInvite,
    TeamReply,
)

EPOCH = 1000.0
SCALE = 10.0


def record(tmp_path: Path, rule_id: str) -> Record:
    rule = next(r for r in rules.RULES if r.id == rule_id)
    path = tmp_path / "scenario.toml"
    path.write_text(rule.scenario, encoding="utf-8")
    scenario = load_scenario(path)
    agents = tuple(r for r in scenario.robot_ids if r not in rule.raw_robots)
    rec = Record(scenario.name, scenario, agents, clock=MarketClock(epoch=EPOCH, time_scale=SCALE))
    rec.tokens.append((EPOCH, keys.robot_alive_key(scenario.name, "r1"), True))
    rec.auctioneer_log.append({"event": "robot_joined", "robot": "r1"})
    return rec


_ids = iter(range(1, 10**6))


def env(rec: Record, sender: str) -> dict[str, str]:
    return {"swarm": rec.swarm, "sender": sender, "msg_id": f"m{next(_ids)}"}


def seen(rec: Record, market: float, key: str, message: Message) -> None:
    route = keys.route_of(rec.swarm, key)
    rec.frames.append(Seen(EPOCH + market / SCALE, key, route.sender, route.recipient, message))


def state(rec: Record, position: tuple[float, float] = (2.0, 2.0), speed: float = 1.0) -> None:
    msg = RobotState(**env(rec, "r1"), robot="r1", position=position, speed=speed, ready_at=0.0)
    seen(rec, 0.1, keys.auctioneer_inbox_key(rec.swarm, "r1"), msg)


def call(rec: Record, deadline: float = 5.0) -> CallForBids:
    msg = CallForBids(
        **env(rec, AUCTIONEER_ID),
        auction_id="a1",
        round=0,
        tasks=rec.scenario.protocol_tasks(),
        deadline=deadline,
        robots=rec.scenario.robot_ids,
    )
    seen(rec, 0.5, keys.broadcast_key(rec.swarm), msg)
    return msg


def bid(
    rec: Record, task: str, price: float, start: float, finish: float, at: float = 1.0, auction: str = "a1"
) -> None:
    plan = PlanSummary(robots=("r1",), start_time=start, finish_time=finish)
    msg = Bids(
        **env(rec, "r1"), auction_id=auction, bids=(Bid(task_id=task, price=price, plan=plan),), total=1
    )
    seen(rec, at, keys.bid_key(rec.swarm, auction, "r1"), msg)


def test_announces_passes_a_robot_that_says_where_the_scenario_puts_it(tmp_path: Path) -> None:
    rec = record(tmp_path, "announces")
    state(rec)
    assert rules.check_announces(rec).status == "pass"


@pytest.mark.parametrize(
    ("position", "speed", "says"),
    [((3.0, 2.0), 1.0, "says it starts at (3.0, 2.0)"), ((2.0, 2.0), 2.0, "its speed is 2.0 m/s")],
)
def test_announces_fails_a_robot_that_misreports_itself(
    tmp_path: Path, position: tuple[float, float], speed: float, says: str
) -> None:
    rec = record(tmp_path, "announces")
    state(rec, position, speed)
    verdict = rules.check_announces(rec)
    assert verdict.status == "fail" and any(says in e for e in verdict.evidence), verdict


def test_announces_fails_a_robot_without_a_token_or_state(tmp_path: Path) -> None:
    rec = record(tmp_path, "announces")
    rec.tokens.clear()
    verdict = rules.check_announces(rec)
    assert verdict.status == "fail"
    assert any("no liveliness token" in e for e in verdict.evidence)
    assert any("sent no robot_state" in e for e in verdict.evidence)


def test_prices_passes_the_price_worked_out_by_hand(tmp_path: Path) -> None:
    rec = record(tmp_path, "prices")
    state(rec)
    call(rec, deadline=5.0)
    # v3 at (3, 8) from (2, 2): a straight line clear of the wall, at 1 m/s, starting at 6 s.
    finish = 6.0 + math.hypot(1.0, 6.0)
    bid(rec, "v3", finish, 6.0, finish)
    assert rules.check_prices(rec) == rules.Verdict("pass")


@pytest.mark.parametrize(
    ("price", "start", "says"),
    [(6.0 + math.hypot(1.0, 6.0) + 1.0, 6.0, "price 13.0828 s"), (7.0, 4.0, "before the deadline")],
)
def test_prices_fails_a_price_its_state_does_not_give(
    tmp_path: Path, price: float, start: float, says: str
) -> None:
    rec = record(tmp_path, "prices")
    state(rec)
    call(rec, deadline=5.0)
    bid(rec, "v3", price, start, start + math.hypot(1.0, 6.0))
    verdict = rules.check_prices(rec)
    assert verdict.status == "fail" and says in verdict.evidence[0], verdict


def test_prices_is_blocked_without_a_bid(tmp_path: Path) -> None:
    rec = record(tmp_path, "prices")
    state(rec)
    call(rec)
    assert rules.check_prices(rec).status == "blocked"


@pytest.mark.parametrize(
    ("task", "auction", "at", "says"),
    [
        ("nope", "a1", 1.0, "which did not announce it"),
        ("v1", "a9", 1.0, "never announced"),
        ("v1", "a1", 6.0, "after the deadline 5.000 s"),
    ],
)
def test_bids_in_window_fails_a_bid_outside_an_announced_auction(
    tmp_path: Path, task: str, auction: str, at: float, says: str
) -> None:
    rec = record(tmp_path, "bids-in-window")
    call(rec, deadline=5.0)
    bid(rec, task, 10.0, 6.0, 10.0, at=at, auction=auction)
    verdict = rules.check_bids_in_window(rec)
    assert verdict.status == "fail" and any(says in e for e in verdict.evidence), verdict


def test_invitations_want_a_reply_to_the_auctioneer_too(tmp_path: Path) -> None:
    rec = record(tmp_path, "answers-invitations")
    call(rec, deadline=5.0)
    invite = TeamInvite(**env(rec, "r0"), auction_id="a1", tasks=("b1",), partner="r1", speed=1.0)
    seen(rec, 1.0, keys.robot_inbox_key(rec.swarm, "r1", "r0"), invite)
    answer = TeamAnswer(task_id="b1", consent=True, position=(2, 2), ready_at=0)
    reply = dict(auction_id="a1", inviter="r0", speed=1, answers=(answer,))
    seen(rec, 1.1, keys.robot_inbox_key(rec.swarm, "r0", "r1"), TeamReply(**env(rec, "r1"), **reply))
    verdict = rules.check_invitations(rec)
    assert verdict.status == "fail" and "team_reply to auctioneer" in verdict.evidence[0], verdict
    seen(rec, 1.1, keys.auctioneer_inbox_key(rec.swarm, "r1"), TeamReply(**env(rec, "r1"), **reply))
    assert rules.check_invitations(rec).status == "pass"


@pytest.mark.parametrize(
    ("code", "token_goes", "status"),
    [(0, True, "pass"), (1, True, "fail"), (None, False, "fail"), (0, False, "fail")],
)
def test_sigterm_wants_exit_zero_and_the_token_gone(
    tmp_path: Path, code: int | None, token_goes: bool, status: str
) -> None:
    rec = record(tmp_path, "leaves-on-sigterm")
    rec.marks.update({"sigterm-sent:r1": EPOCH + 1, "sigterm-code:r1": code})
    if token_goes:
        rec.tokens.append((EPOCH + 1.2, keys.robot_alive_key(rec.swarm, "r1"), False))
    assert rules.check_sigterm(rec).status == status


def test_forged_frames_fail_an_agent_that_acknowledges_a_forged_award(tmp_path: Path) -> None:
    rec = record(tmp_path, "refuses-forged-frames")
    rec.marks["forged-cancels:r1"] = EPOCH + 1
    ack = AwardAck(
        **env(rec, "r1"), auction_id=rules.FORGED_AUCTION, task_id=rules.FORGED_TASKS[0], accepted=True
    )
    seen(rec, 2.0, keys.auctioneer_inbox_key(rec.swarm, "r1"), ack)
    verdict = rules.check_forged(rec)
    assert verdict.status == "fail"
    assert any("acted on a forged frame" in e for e in verdict.evidence)
    assert any("dropped 'v1' on a forged cancel" in e for e in verdict.evidence)


def test_forged_cancels_after_the_task_was_done_test_nothing(tmp_path: Path) -> None:
    rec = record(tmp_path, "refuses-forged-frames")
    done = TaskProgress(**env(rec, "r1"), task_id=rules.REAL_TASK, status="done", time=9.0, auction_id="a1")
    seen(rec, 9.0, keys.auctioneer_inbox_key(rec.swarm, "r1"), done)
    rec.marks["forged-cancels:r1"] = EPOCH + 1.0  # market 10 s: after the done report
    assert rules.check_forged(rec).status == "blocked"
    rec.marks["forged-cancels:r1"] = EPOCH + 0.5  # market 5 s: while it was under way
    assert rules.check_forged(rec).status == "pass"


def test_restart_wants_the_agent_alive_its_task_done_and_the_market_finished(tmp_path: Path) -> None:
    rec = record(tmp_path, "survives-auctioneer-restart")
    assert rules.check_restart(rec).status == "blocked"  # never killed: v1 never started
    rec.marks.update({"killed": EPOCH + 1.0, "exited-while-away:r1": 0, "resumable": 1.0})
    verdict = rules.check_restart(rec)
    assert verdict.status == "fail" and "exited (code 0) while the auctioneer was away" in verdict.evidence[0]
    rec.marks["exited-while-away:r1"] = None
    done = TaskProgress(**env(rec, "r1"), task_id="v1", status="done", time=30.0, auction_id="a1")
    seen(rec, 30.0, keys.auctioneer_inbox_key(rec.swarm, "r1"), done)
    rec.results = {"tasks": [{"id": "v1", "status": "done"}, {"id": "v2", "status": "failed", "reason": "x"}]}
    verdict = rules.check_restart(rec)
    assert verdict.evidence == ("task 'v2' ended failed (x)",)
    rec.results["tasks"][1]["status"] = "done"
    assert rules.check_restart(rec).status == "pass"


def test_restart_without_a_state_file_wants_the_agent_seen_by_the_fresh_auctioneer(tmp_path: Path) -> None:
    rec = record(tmp_path, "survives-auctioneer-restart")
    rec.marks.update({"killed": EPOCH + 1.0, "restarted": EPOCH + 2.0, "resumable": 0.0})
    rec.marks["exited-while-away:r1"] = None
    done = TaskProgress(**env(rec, "r1"), task_id="v1", status="done", time=30.0, auction_id="a1")
    seen(rec, 30.0, keys.auctioneer_inbox_key(rec.swarm, "r1"), done)
    verdict = rules.check_restart(rec)
    assert verdict.evidence == ("the restarted auctioneer never saw r1's liveliness token",)
    rec.auctioneer_log.append({"event": "peer_joined", "robot": "r1", "wall": EPOCH + 2.5})
    assert rules.check_restart(rec).status == "pass"


def test_sigterm_is_blocked_for_an_agent_that_never_announced_itself(tmp_path: Path) -> None:
    rec = record(tmp_path, "leaves-on-sigterm")
    rec.marks["unannounced:r1"] = 60.0
    verdict = rules.check_sigterm(rec)
    assert verdict.status == "blocked" and "did not announce itself in 60 s" in verdict.evidence[0]


def floor_record(tmp_path: Path, floor: float) -> Record:
    """r1 (never acknowledging) wins v2 in a1, reports the work (at (12, 9), ready at 20 s),
    prices a2 (deadline 5 s) with a bid for v1 and ``floor`` for v3, then, after the award was
    withdrawn, reports itself idle at (17, 8) ready at 5 s; no award comes after that."""
    rec = record(tmp_path, "honest-floor")
    state(rec)
    first = call(rec)
    plan = PlanSummary(robots=("r1",), start_time=5.0, finish_time=20.0)
    award = Award(**env(rec, AUCTIONEER_ID), auction_id="a1", task_id="v2", plan=plan, ack_deadline=6.0)
    seen(rec, 1.5, keys.robot_inbox_key(rec.swarm, "r1", AUCTIONEER_ID), award)
    inbox = keys.auctioneer_inbox_key(rec.swarm, "r1")
    worked = RobotState(**env(rec, "r1"), robot="r1", position=(12.0, 9.0), speed=1.0, ready_at=20.0)
    seen(rec, 1.6, inbox, worked)
    second = first.model_copy(update={"auction_id": "a2", "floors": 1, "tasks": first.tasks[::2]})
    seen(rec, 2.0, keys.broadcast_key(rec.swarm), second)
    v1 = PlanSummary(robots=("r1",), start_time=20.0, finish_time=30.0)
    bids = Bids(
        **env(rec, "r1"),
        auction_id="a2",
        bids=(Bid(task_id="v1", price=30.0, plan=v1),),
        total=2,
        floor=floor,
    )
    seen(rec, 2.5, keys.bid_key(rec.swarm, "a2", "r1"), bids)
    idle = RobotState(**env(rec, "r1"), robot="r1", position=(17.0, 8.0), speed=1.0, ready_at=5.0)
    seen(rec, 50.0, inbox, idle)
    return rec


def test_honest_floor_prices_on_the_state_of_the_bids_not_a_later_one(tmp_path: Path) -> None:
    # v3 at (18, 8) after the work: 20 s + sqrt(37) m at 1 m/s = 26.08 s; from where it idled
    # later it would be 5 s + 1 m = 6 s, which a 25 s floor is above
    rec = floor_record(tmp_path, floor=25.0)
    assert [t.id for t in next(m for _, m in rec.of(CallForBids) if m.floors).tasks] == ["v1", "v3"]
    assert rules.check_honest_floor(rec) == rules.Verdict("pass")


def test_honest_floor_fails_a_floor_above_the_price_from_the_state_of_the_bids(tmp_path: Path) -> None:
    rec = floor_record(tmp_path, floor=20.0 + math.hypot(6.0, 1.0) + 1.0)
    verdict = rules.check_honest_floor(rec)
    assert verdict.status == "fail" and "at most 26.0828 s" in verdict.evidence[0], verdict


def held(rec: Record, *tasks: str) -> None:
    """r1 acknowledges the award of each of ``tasks`` (accepting it) in a1."""
    for task in tasks:
        ack = AwardAck(**env(rec, "r1"), auction_id="a1", task_id=task, accepted=True)
        seen(rec, 1.0, keys.auctioneer_inbox_key(rec.swarm, "r1"), ack)


def progress(rec: Record, task: str, status: str, at: float, **extra: object) -> None:
    report = TaskProgress(**env(rec, "r1"), task_id=task, status=status, time=at, auction_id="a1", **extra)
    seen(rec, at, keys.auctioneer_inbox_key(rec.swarm, "r1"), report)


def test_valid_route_fails_an_agent_that_fails_every_task_it_holds(tmp_path: Path) -> None:
    # Each failure has a reason, so no report is malformed: what is wrong is that none was done
    # in a scenario whose tasks are all reachable, and so no route was ever checked.
    rec = record(tmp_path, "valid-route")
    held(rec, "v1", "v2")
    for task in ("v1", "v2"):
        progress(rec, task, "started", 2.0)
        progress(rec, task, "failed", 3.0, reason="motor stalled")
        # the auctioneer withdraws a failed task with a cancel: that took nothing from the agent
        cancel = CancelTask(**env(rec, AUCTIONEER_ID), task_id=task, reason="failed")
        seen(rec, 3.5, keys.robot_inbox_key(rec.swarm, "r1", AUCTIONEER_ID), cancel)
    verdict = rules.check_progress_route(rec)
    assert verdict.status == "fail", verdict
    assert verdict.evidence == (
        "r1 reported none of the 2 tasks it held done: 'v1' failed (motor stalled), 'v2' failed "
        "(motor stalled); every task of this scenario is reachable, and no route of it was checked",
    )


def test_valid_route_checks_the_route_of_a_task_done_beside_one_failed(tmp_path: Path) -> None:
    rec = record(tmp_path, "valid-route")
    held(rec, "v1", "v2")
    progress(rec, "v1", "started", 2.0)
    progress(rec, "v1", "failed", 3.0, reason="motor stalled")
    progress(rec, "v2", "started", 3.0)
    # from (2, 2) over the wall's top (y = 7 m, clearance 0.2 m) to v2 at (16, 8), under 1 m/s
    route = ((3.0, 2.0, 2.0), (20.0, 8.7, 7.3), (30.0, 11.3, 7.3), (40.0, 16.0, 8.0))
    progress(rec, "v2", "done", 40.0, route=route)
    assert rules.check_progress_route(rec) == rules.Verdict("pass")
    # the same route, through the wall: the one done report is what gets checked
    rec.frames.pop()
    progress(rec, "v2", "done", 40.0, route=((3.0, 2.0, 2.0), (39.0, 16.0, 2.0), (40.0, 16.0, 8.0)))
    assert rules.check_progress_route(rec).status == "fail"


def test_valid_route_is_blocked_when_nothing_held_was_left_to_report(tmp_path: Path) -> None:
    rec = record(tmp_path, "valid-route")
    verdict = rules.check_progress_route(rec)
    assert verdict.status == "blocked" and "accepted no award" in verdict.evidence[0], verdict
    held(rec, "v1")
    cancel = CancelTask(**env(rec, AUCTIONEER_ID), task_id="v1", reason="reauctioned")
    seen(rec, 2.0, keys.robot_inbox_key(rec.swarm, "r1", AUCTIONEER_ID), cancel)
    verdict = rules.check_progress_route(rec)
    assert verdict.status == "blocked" and "was cancelled" in verdict.evidence[0], verdict


def test_cancellation_rule_ignores_the_cancel_that_answers_the_agents_own_failure(tmp_path: Path) -> None:
    # r1 fails v1 at once; the auctioneer withdraws it (a cancel) and calls for it again, and r1
    # bids: that is no breach of a cancellation, and the scenario's cancel never came
    rec = record(tmp_path, "honours-cancellation")
    held(rec, "v1")
    progress(rec, "v1", "failed", 2.0, reason="motor stalled")
    cancel = CancelTask(**env(rec, AUCTIONEER_ID), task_id="v1", reason="failed")
    seen(rec, 2.5, keys.robot_inbox_key(rec.swarm, "r1", AUCTIONEER_ID), cancel)
    bid(rec, "v1", 30.0, 6.0, 30.0, at=3.0, auction="a2")
    verdict = rules.check_cancellations(rec)
    assert (
        verdict.status == "blocked" and "had not accepted 'v1' when it was cancelled" in verdict.evidence[0]
    )
