"""The auctioneer driven by hand-made messages: rounds, awards, recovery, results."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from auctioneer.auctioneer import Auctioneer
from auctioneer.config import MarketConfig
from auctioneer.lifecycle import RoundState, TaskState
from protocol.actions import BROADCAST, PeerJoined, PeerLost, Rejected, StartTimer
from protocol.codec import LocalProtocolError
from protocol.messages import Award, CallForBids, CancelTask, RobotState
from protocol.tasks.gather import GatherTask
from tests.support.auctioneer import SWARM, Market, logs, one_bid, push, refusals, rendezvous, sends, visit

# --------------------------------------------------------------------------- config


def test_market_config_defaults_and_validation() -> None:
    config = MarketConfig()
    assert (config.objective, config.clearing, config.team_bids, config.bid_window) == (
        "makespan",
        "sequential",
        True,
        0.2,
    )
    with pytest.raises(ValidationError, match="bid_window"):
        MarketConfig(bid_window=-0.1)
    with pytest.raises(ValidationError, match="clearing"):
        MarketConfig(clearing="dutch")  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="max_idle_rounds"):
        MarketConfig(max_idle_rounds=0)
    with pytest.raises(ValidationError, match="colour"):
        MarketConfig(colour="red")  # type: ignore[call-arg]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"robots": []}, "at least one"),
        ({"robots": ["r1", "r1"]}, "appears twice"),
        ({"robots": ["auctioneer"]}, "reserved"),
        ({"robots": ["r/1"]}, "robot id 'r/1'"),
        ({"tasks": [visit("a"), visit("a")]}, "task id 'a' appears twice"),
        ({"cancellations": {"zz": 1.0}}, "unknown task 'zz'"),
        ({"cancellations": {"a": -1.0}}, "must be >= 0"),
    ],
)
def test_bad_construction_is_named(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"tasks": [visit("a")], "robots": ["r1"], **kwargs}
    with pytest.raises(ValueError, match=message):
        Auctioneer(SWARM, args["tasks"], MarketConfig(), args["robots"], args.get("cancellations"))  # type: ignore[arg-type]


def test_handle_before_start_is_a_driver_bug() -> None:
    auctioneer = Auctioneer(SWARM, [visit("a")], MarketConfig(), ["r1"])
    with pytest.raises(LocalProtocolError):
        auctioneer.handle(PeerJoined(robot="r1"), 0.0)


# --------------------------------------------------------------------------- join and rounds


def test_first_round_waits_for_every_expected_robot() -> None:
    m = Market([visit("v1"), visit("v2")])
    assert not sends(m.started) and "join" in m.timers
    assert not sends(m.join("r1"))
    out = m.join("r2")
    (cfb,) = sends(out, "call_for_bids")
    assert cfb.to == BROADCAST
    msg = cfb.message
    assert isinstance(msg, CallForBids)
    assert [t.id for t in msg.tasks] == ["v1", "v2"]
    assert msg.deadline == pytest.approx(0.2) and msg.robots == ("r1", "r2")
    assert msg.objective == "makespan" and msg.team_bids
    assert "join" not in m.timers and m.timers["deadline:a1"] == pytest.approx(0.2)


def test_join_timeout_starts_with_whoever_joined() -> None:
    m = Market([visit("v1")], robots=("r1", "r2", "r3"), join_timeout=2.0)
    m.join("r1", "r2")
    out = m.fire("join")
    (cfb,) = sends(out, "call_for_bids")
    assert isinstance(cfb.message, CallForBids) and cfb.message.robots == ("r1", "r2")
    assert logs(out, "market_open")[0].detail["missing"] == ["r3"]


def test_join_timeout_with_nobody_fails_the_tasks() -> None:
    m = Market([visit("v1"), push("b1")])
    m.fire("join")
    assert m.auctioneer.finished
    reasons = {t["id"]: t["reason"] for t in m.auctioneer.results()["tasks"]}
    assert reasons == {
        "v1": "needs 1 robot, 0 alive in the swarm",
        "b1": "needs 2 robots, 0 alive in the swarm",
    }


def test_a_robot_outside_the_roster_is_refused_unless_joining_is_open() -> None:
    m = Market([visit("v1")], robots=("r1",))
    m.join("r1")
    assert refusals(m.join("evil")) == ["not_in_roster"]
    assert refusals(m.event(PeerJoined(robot="evil"))) == ["not_in_roster"]
    assert "evil" not in m.auctioneer.alive_robots
    assert refusals(m.bid("evil", "v1", 0.0)) == ["sender_not_alive"]
    assert m.auctioneer.refusals["not_in_roster"] == 2


def test_a_robot_that_was_not_expected_may_join_an_open_market() -> None:
    m = Market([visit("v1")], robots=("r1",), open_joining=True)
    m.join("r1")
    m.join("r9")
    assert logs(m.history, "robot_joined")[-1].detail == {
        "robot": "r9",
        "expected": False,
        "position": [0.0, 0.0],
    }
    assert refusals(m.bid("r9", "v1", 2.0)) == []


def test_bids_beyond_the_per_round_bound_are_refused_not_weighed() -> None:
    m = Market([visit("v1"), visit("v2")], robots=("r1",), max_bids_per_task=2, bid_window=1.0)
    m.join("r1")
    # 2 tasks x 2 bids per task: the fifth bid of the round is over the bound, whatever it says
    assert refusals(m.bid("r1", "v1", 3.0)) == []
    assert refusals(m.bid("r1", "v2", 3.0)) == []
    assert refusals(m.bid("r1", "v1", 2.0)) == ["duplicate_bid"]
    assert refusals(m.bid("r1", "v2", 2.0)) == ["duplicate_bid"]
    assert refusals(m.bid("r1", "v1", 0.0)) == ["too_many_bids"]


def test_sequential_round_awards_one_task_and_reopens_the_rest() -> None:
    m = Market([visit("v1"), visit("v2")])
    m.join("r1", "r2")
    m.bid("r1", "v1", 4.0)
    m.bid("r2", "v1", 3.0)
    m.bid("r1", "v2", 5.0)
    out = m.fire("deadline")
    (award,) = sends(out, "award")
    assert award.to == "r2" and isinstance(award.message, Award)
    assert award.message.task_id == "v1" and award.message.plan.robots == ("r2",)
    assert award.message.ack_deadline == pytest.approx(0.2 + 1.0)
    assert m.auctioneer.round_state is RoundState.AWARDING
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    out = m.ack("r2", "v1")
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    (cfb,) = sends(out, "call_for_bids")  # the next round starts at once
    assert isinstance(cfb.message, CallForBids) and [t.id for t in cfb.message.tasks] == ["v2"]
    assert cfb.message.auction_id == "a2" and "acks:a1" not in m.timers


def test_combinatorial_round_awards_a_set() -> None:
    m = Market([visit("v1"), visit("v2"), push("b1")], robots=("r1", "r2", "r3"), clearing="combinatorial")
    m.join("r1", "r2", "r3")
    m.bid("r1", "v1", 4.0)
    m.bid("r1", "v2", 5.0)
    m.bid("r3", "v2", 9.0)
    m.reply("r3", "r2", "b1")
    m.bid("r2", "b1", 7.0, team=("r2", "r3"))
    out = m.fire("deadline")
    awarded = sorted((s.message.task_id, s.to) for s in sends(out, "award"))  # type: ignore[union-attr]
    # all three tasks would need r3 twice or r1 twice, so at most two are placed:
    # {v1 r1 (4), b1 pair (7)}: makespan 7, sum 11; {v2 r1 (5), b1 pair}: 7, 12;
    # {v1 r1, v2 r3 (9)}: 9.  The first wins.
    assert awarded == [("b1", "r2"), ("b1", "r3"), ("v1", "r1")]


def test_a_round_with_nothing_to_award_counts_idle_rounds_then_fails_the_task() -> None:
    m = Market([visit("v1")], max_idle_rounds=2)
    m.join("r1", "r2")
    m.fire("deadline")
    assert m.auctioneer.task_state("v1") is TaskState.OPEN
    assert m.auctioneer.current_auction == "a2"
    m.fire("deadline")
    assert m.auctioneer.task_state("v1") is TaskState.FAILED
    assert m.auctioneer.results()["tasks"][0]["reason"] == "no valid bid in 2 consecutive auction rounds"
    assert m.auctioneer.finished


def test_a_valid_bid_resets_the_idle_count() -> None:
    m = Market([visit("v1"), visit("v2")], max_idle_rounds=2)
    m.join("r1", "r2")
    m.fire("deadline")  # idle 1 for both
    m.bid("r1", "v1", 1.0)
    m.bid("r2", "v2", 2.0)
    m.fire("deadline")  # v1 awarded; v2 had a valid bid: not idle
    m.ack("r1", "v1", auction="a2")
    m.fire("deadline")  # a3: v2 idle 1 again (count restarted), not failed
    assert m.auctioneer.task_state("v2") is TaskState.OPEN


# --------------------------------------------------------------------------- a whole task


def test_task_done_with_results_assembled_from_the_reports() -> None:
    m = Market([visit("v1"), visit("v2")], robots=("r1", "r2"))
    m.join("r1", "r2")
    m.award("v1", "r1", price=4.0)
    m.progress("r1", "v1", "started", time=0.2)
    assert m.auctioneer.task_state("v1") is TaskState.IN_PROGRESS
    m.progress("r1", "v1", "done", time=4.2, route=((0.2, 0.0, 0.0), (4.2, 3.0, 4.0)), at=4.2)
    assert m.auctioneer.task_state("v1") is TaskState.DONE
    m.fire("deadline")  # v2: no bid, idle
    results = m.auctioneer.results()
    task = results["tasks"][0]
    assert task == {
        "id": "v1",
        "kind": "visit",
        "status": "done",
        "team": ["r1"],
        "start_time": 0.2,
        "finish_time": 4.2,
        "meet_point": None,
        "reason": "",
    }
    assert results["robots"][0]["route"] == [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [4.2, 3.0, 4.0]]
    assert results["robots"][1]["route"] == [[0.0, 0.0, 0.0]]  # r2 did nothing: its start
    assert results["makespan"] == 4.2 and results["total_time"] == 4.2


def test_pair_task_is_done_when_both_report_done() -> None:
    m = Market([push("b1")])
    m.join("r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 9.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1", auction="a1")
    # r1 starts before r2's ack arrives: accepted, the task stays awarded
    assert refusals(m.progress("r1", "b1", "started", time=0.2)) == []
    assert m.auctioneer.task_state("b1") is TaskState.AWARDED
    # but r2 may not report before it acknowledged
    assert refusals(m.progress("r2", "b1", "started")) == ["progress_before_ack"]
    m.ack("r2", "b1", auction="a1")
    assert m.auctioneer.task_state("b1") is TaskState.IN_PROGRESS
    box = ((3.0, 2.0, 2.0), (9.0, 8.0, 8.0))
    m.progress(
        "r1",
        "b1",
        "done",
        time=9.0,
        route=((0.2, 0.0, 0.0), (9.0, 8.0, 8.0)),
        box_route=box,
        meet_point=(2.0, 2.0),
    )
    assert m.auctioneer.task_state("b1") is TaskState.IN_PROGRESS
    m.progress("r2", "b1", "done", time=9.0, route=((0.2, 1.0, 1.0), (9.0, 8.0, 8.0)))
    assert m.auctioneer.task_state("b1") is TaskState.DONE and m.auctioneer.finished
    results = m.auctioneer.results()
    assert results["tasks"][0]["team"] == ["r1", "r2"] and results["tasks"][0]["meet_point"] == [2.0, 2.0]
    assert results["box_routes"] == {"b1": [[3.0, 2.0, 2.0], [9.0, 8.0, 8.0]]}
    assert logs(m.history, "market_finished")


def test_routes_concatenate_in_time_order() -> None:
    m = Market([visit("v1"), visit("v2")], robots=("r1",), clearing="sequential")
    m.join("r1")
    m.award("v1", "r1", price=2.0)
    m.bid("r1", "v2", 5.0)
    m.fire("deadline")
    m.ack("r1", "v2")
    # reports can arrive in any order; the route is sorted by time, shared waypoints merged
    m.progress("r1", "v2", "done", time=5.0, route=((2.0, 1.0, 1.0), (5.0, 4.0, 1.0)))
    m.progress("r1", "v1", "done", time=2.0, route=((0.2, 0.0, 0.0), (2.0, 1.0, 1.0)))
    assert m.auctioneer.results()["robots"][0]["route"] == [
        [0.0, 0.0, 0.0],
        [0.2, 0.0, 0.0],
        [2.0, 1.0, 1.0],
        [5.0, 4.0, 1.0],
    ]


# --------------------------------------------------------------------------- refusals


def market_in_round(**kw: object) -> Market:
    m = Market(
        [visit("v1"), push("b1"), rendezvous("m1"), visit("late", release_at=50.0)],
        robots=("r1", "r2", "r3"),
        **kw,
    )
    m.join("r1", "r2", "r3")
    return m


def test_late_bid_after_the_deadline_passed() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 2.0, at=0.25)) == ["late_bid"]  # timer not yet fired


def test_each_bid_of_a_frame_is_judged_on_its_own() -> None:
    m = market_in_round()
    frame = m.bids_frame(
        "r1",
        [one_bid("r1", "v1", 2.0), one_bid("r1", "nope", 1.0), one_bid("r1", "v1", 1.5)],
        total=3,
    )
    out = m.deliver(frame)
    assert refusals(out) == ["unknown_task", "duplicate_bid"]
    refused = [log.detail for log in logs(out, "refused")]
    assert [(r["kind"], r["msg_id"], r["task"]) for r in refused] == [
        ("bids", frame.msg_id, "nope"),
        ("bids", frame.msg_id, "v1"),
    ]
    m.bids_done("r2", 0)
    (award,) = sends(m.bids_done("r3", 0), "award")  # every robot done: cleared early
    assert award.to == "r1" and award.message.task_id == "v1" and award.message.plan.finish_time == 2.0


def test_a_late_frame_refuses_each_of_its_bids_and_its_end() -> None:
    m = market_in_round()
    frame = m.bids_frame("r1", [one_bid("r1", "v1", 2.0), one_bid("r1", "b1", 3.0)], total=2)
    assert refusals(m.deliver(frame, at=0.25)) == ["late_bid"] * 3


def test_a_frame_from_a_robot_not_in_the_swarm_refuses_each_bid() -> None:
    m = market_in_round()
    frame = m.bids_frame("r7", [one_bid("r7", "v1", 2.0), one_bid("r7", "b1", 3.0)])
    assert refusals(m.deliver(frame)) == ["sender_not_alive"] * 2  # more=True: no end to refuse


def test_late_bid_while_awarding() -> None:
    m = market_in_round()
    m.bid("r1", "v1", 2.0)
    m.fire("deadline")
    assert refusals(m.bid("r2", "v1", 1.0, auction="a1")) == ["late_bid"]


def test_bid_for_a_closed_auction() -> None:
    m = market_in_round()
    m.fire("deadline")  # nothing to award: a1 closes, a2 opens
    assert m.auctioneer.current_auction == "a2"
    assert refusals(m.bid("r1", "v1", 2.0, auction="a1")) == ["closed_auction"]


def test_bid_for_an_unknown_auction() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 2.0, auction="a77")) == ["unknown_auction"]


def test_bid_for_an_unknown_task() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "nope", 2.0)) == ["unknown_task"]


def test_bid_for_a_task_not_in_that_auction() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "late", 2.0)) == ["task_not_in_auction"]


def test_duplicate_bid_same_team_in_any_order() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 2.0)) == []
    assert refusals(m.bid("r1", "v1", 1.0)) == ["duplicate_bid"]
    m.reply("r2", "r1", "b1")
    m.reply("r1", "r2", "b1")
    assert refusals(m.bid("r1", "b1", 5.0, team=("r1", "r2"))) == []
    assert refusals(m.bid("r2", "b1", 4.0, team=("r2", "r1"))) == ["duplicate_bid"]


def test_pair_bid_without_the_partners_consent_is_refused_at_clearing() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "b1", 5.0, team=("r1", "r2"))) == []  # the reply may still come
    out = m.fire("deadline")
    assert refusals(out) == ["pair_without_consent"]
    assert not sends(out, "award")


def test_pair_bid_with_consent_for_another_inviter_is_refused() -> None:
    m = market_in_round()
    m.reply("r2", "r3", "b1")  # r2 agreed to team with r3, not with r1
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    assert refusals(m.fire("deadline")) == ["pair_without_consent"]


def test_each_answer_of_a_team_reply_is_taken_or_refused_alone() -> None:
    m = market_in_round()
    assert refusals(m.reply("r2", "r1", ("b1", "late", "nope", "m1"))) == [
        "task_not_in_auction",
        "unknown_task",
    ]
    assert m.auctioneer.refusals == {"task_not_in_auction": 1, "unknown_task": 1}
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.bid("r1", "m1", 4.0, team=("r1", "r2"))
    out = m.fire("deadline")
    assert refusals(out) == [], "both consents stand"
    assert {a.message.task_id for a in sends(out, "award")} == {"m1"}, "the cheaper team wins"


def test_a_team_reply_to_a_closed_auction_is_refused_once_per_answer() -> None:
    m = market_in_round()
    closed = m.auction
    m.fire("deadline")
    assert m.auction != closed
    assert refusals(m.reply("r2", "r1", ("b1", "m1"), auction=closed)) == ["closed_auction"] * 2
    assert m.auctioneer.refusals == {"closed_auction": 2}


def test_pair_bid_after_the_partner_declined_is_refused_at_once() -> None:
    m = market_in_round()
    m.reply("r2", "r1", "b1", consent=False)
    assert refusals(m.bid("r1", "b1", 5.0, team=("r1", "r2"))) == ["pair_without_consent"]


def test_pair_bid_with_consent_wins() -> None:
    m = market_in_round()
    m.reply("r2", "r1", "m1")
    m.bid("r1", "m1", 5.0, team=("r2", "r1"))  # plan order may put the inviter second
    out = m.fire("deadline")
    assert sorted(s.to for s in sends(out, "award")) == ["r1", "r2"]


def test_bid_whose_sender_is_not_in_the_plan() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 2.0, team=("r2",))) == ["sender_not_bidder"]


def test_bid_from_a_robot_that_never_joined() -> None:
    m = market_in_round()
    assert refusals(m.bid("r7", "v1", 2.0)) == ["sender_not_alive"]


def test_bid_from_a_lost_robot() -> None:
    m = market_in_round()
    m.event(PeerLost(robot="r3"))
    assert refusals(m.bid("r3", "v1", 2.0)) == ["sender_not_alive"]


def test_pair_bid_naming_a_lost_robot() -> None:
    m = market_in_round()
    m.reply("r3", "r1", "b1")
    m.event(PeerLost(robot="r3"))
    assert refusals(m.bid("r1", "b1", 2.0, team=("r1", "r3"))) == ["bidder_not_alive"]


def test_bids_of_a_robot_lost_before_clearing_are_dropped() -> None:
    m = market_in_round()
    m.bid("r3", "v1", 1.0)
    m.bid("r1", "v1", 2.0)
    m.event(PeerLost(robot="r3"))
    (award,) = sends(m.fire("deadline"), "award")
    assert award.to == "r1"


@pytest.mark.parametrize(
    ("task", "team", "reason"),
    [
        ("m1", ("r1",), "wrong_team_size"),  # a rendezvous needs two
        ("b1", ("r1",), "wrong_team_size"),  # this box needs two (solo_speed 0)
        ("v1", ("r1", "r2"), "wrong_team_size"),  # a visit is for one
        ("v1", ("r1", "r1"), "pair_repeats_robot"),
    ],
)
def test_bid_with_the_wrong_team(task: str, team: tuple[str, ...], reason: str) -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", task, 2.0, team=team)) == [reason]


def test_pair_bid_in_a_single_robot_market() -> None:
    m = Market([push("b1", solo_speed=0.5)], team_bids=False)
    m.join("r1", "r2")
    assert refusals(m.bid("r1", "b1", 2.0, team=("r1", "r2"))) == ["team_bids_disabled"]


def test_without_team_bids_pair_only_tasks_fail_at_once() -> None:
    gathering = GatherTask(id="g1", team_size=3)
    m = Market(
        [push("b1"), rendezvous("m1"), visit("v1"), gathering], robots=("r1", "r2", "r3"), team_bids=False
    )
    m.join("r1", "r2", "r3")
    assert m.auctioneer.task_state("b1") is TaskState.FAILED
    assert m.auctioneer.task_state("m1") is TaskState.FAILED
    reasons = {t["id"]: t["reason"] for t in m.auctioneer.results()["tasks"]}
    assert reasons["b1"] == "needs two robots, but team bids are disabled"
    assert reasons["g1"] == "needs three robots, but team bids are disabled"  # its own team size
    (cfb,) = sends(m.history, "call_for_bids")
    assert isinstance(cfb.message, CallForBids) and not cfb.message.team_bids
    assert [t.id for t in cfb.message.tasks] == ["v1"]


def test_plan_that_ends_before_it_starts() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 2.0, start=5.0, finish=3.0)) == ["inconsistent_plan"]


def test_absurd_price() -> None:
    m = market_in_round()
    assert refusals(m.bid("r1", "v1", 1e12)) == ["price_out_of_range"]


def test_award_ack_from_a_robot_that_was_not_awarded() -> None:
    m = market_in_round()
    m.bid("r1", "v1", 2.0)
    m.fire("deadline")
    assert refusals(m.ack("r2", "v1", auction="a1")) == ["ack_not_awarded"]
    assert refusals(m.ack("r1", "b1", auction="a1")) == ["ack_not_awarded"]
    assert refusals(m.ack("r1", "v1", auction="a9")) == ["unknown_auction"]
    assert refusals(m.ack("r1", "zz", auction="a1")) == ["unknown_task"]
    assert refusals(m.ack("r1", "v1", auction="a1")) == []
    assert refusals(m.ack("r1", "v1", auction="a1")) == ["duplicate_ack"]


def test_progress_for_a_task_the_robot_does_not_hold() -> None:
    m = market_in_round()
    m.award("v1", "r1")
    assert refusals(m.progress("r2", "v1", "started")) == ["progress_not_holder"]
    assert refusals(m.progress("r2", "b1", "done")) == ["progress_not_holder"]
    assert refusals(m.progress("r2", "nope", "done")) == ["unknown_task"]
    m.progress("r1", "v1", "done", time=3.0)
    assert refusals(m.progress("r1", "v1", "done", time=3.0)) == ["task_finished"]


def test_duplicate_progress() -> None:
    m = market_in_round()
    m.award("v1", "r1")
    m.progress("r1", "v1", "started")
    assert refusals(m.progress("r1", "v1", "started")) == ["duplicate_progress"]


def test_messages_of_another_swarm_kinds_we_do_not_take_and_bad_frames() -> None:
    m = market_in_round()
    bid = m.bid_message("r1", "v1", 2.0).model_copy(update={"swarm": "other"})
    assert refusals(m.deliver(bid)) == ["wrong_swarm"]
    cfb = sends(m.history, "call_for_bids")[0].message
    assert refusals(m.deliver(cfb)) == ["unexpected_kind"]
    out = m.event(Rejected(sender_hint="meetmarket/s1/auctioneer/inbox", reason="bad_json: not JSON"))
    assert refusals(out) == ["malformed_frame"]
    assert logs(out, "refused")[0].detail["detail"] == "bad_json: not JSON"


def test_robot_state_for_another_robot() -> None:
    m = market_in_round()
    msg = RobotState(swarm=SWARM, sender="r1", msg_id="x", robot="r2", position=(0, 0), speed=1, ready_at=0)
    assert refusals(m.deliver(msg)) == ["robot_state_for_other"]


def test_refusals_are_counted_by_reason_in_the_results() -> None:
    m = market_in_round()
    m.bid("r7", "v1", 2.0)
    m.bid("r7", "v1", 2.0)
    m.bid("r1", "nope", 2.0)
    assert m.auctioneer.refusals == {"sender_not_alive": 2, "unknown_task": 1}
    assert m.auctioneer.results()["refusals"] == {"sender_not_alive": 2, "unknown_task": 1}
    refused = logs(m.history, "refused")
    assert all(r.level == "warning" and r.detail["detail"] for r in refused)
    assert refused[0].detail["sender"] == "r7" and refused[0].detail["kind"] == "bids"
    assert refused[0].detail["task"] == "v1"  # a bid of a frame is refused alone, by its task


def test_a_flood_the_driver_reports_in_one_refusal_counts_every_frame() -> None:
    # a live driver reports a sender's burst over its rate as one event of ``count`` frames
    m = market_in_round()
    m.event(Rejected(sender_hint="r1", reason="over the rate", code="rate_limited", count=200))
    assert m.auctioneer.results()["refusals"] == {"rate_limited": 200}


# --------------------------------------------------------------------------- awards that fall through


def test_ack_timeout_puts_the_task_back_on_the_market() -> None:
    m = Market([visit("v1")])
    m.join("r1", "r2")
    m.bid("r1", "v1", 2.0)
    m.fire("deadline")
    out = m.fire("acks")
    assert m.auctioneer.task_state("v1") is TaskState.OPEN
    (cancel,) = sends(out, "cancel")
    assert cancel.to == "r1" and isinstance(cancel.message, CancelTask)
    (cfb,) = sends(out, "call_for_bids")
    assert isinstance(cfb.message, CallForBids) and cfb.message.auction_id == "a2"
    assert refusals(m.ack("r1", "v1", auction="a1")) == ["late_ack"]
    (entry,) = m.auctioneer.results()["reauctions"]
    assert entry["cause"] == "ack_timeout" and entry["task"] == "v1" and entry["robots"] == ["r1"]
    # and it is awarded again in the next round
    m.bid("r2", "v1", 3.0)
    m.fire("deadline")
    m.ack("r2", "v1")
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED and m.auctioneer.task_team("v1") == ("r2",)


def test_a_late_report_about_a_withdrawn_award_is_not_taken_for_the_new_one() -> None:
    """r1 loses v1 to an ack timeout (auction a1), then wins it again (a2).  A report that names
    a1 is about the withdrawn award: it must not start the task of the a2 award."""
    m = Market([visit("v1")])
    m.join("r1", "r2")
    m.bid("r1", "v1", 2.0)
    m.fire("deadline")
    out = m.fire("acks")  # no ack: the a1 award is withdrawn, a2 opens
    assert [s.message.auction_id for s in sends(out, "call_for_bids")] == ["a2"]
    m.bid("r1", "v1", 3.0)
    m.fire("deadline")
    m.ack("r1", "v1")
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    assert refusals(m.progress("r1", "v1", "started", auction_id="a1")) == ["progress_not_holder"]
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    assert refusals(m.progress("r1", "v1", "started", auction_id="a2")) == []
    assert m.auctioneer.task_state("v1") is TaskState.IN_PROGRESS


def test_ack_timeout_of_a_pair_where_one_acknowledged() -> None:
    m = Market([push("b1")])
    m.join("r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    out = m.fire("acks")
    assert sorted(s.to for s in sends(out, "cancel")) == ["r1", "r2"]
    assert "no ack from r2" in m.auctioneer.results()["reauctions"][0]["detail"]


def test_refused_award_goes_back_and_the_partner_is_released() -> None:
    m = Market([push("b1")])
    m.join("r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    out = m.ack("r2", "b1", accepted=False, reason="plan no longer fits")
    assert m.auctioneer.task_state("b1") is TaskState.OPEN
    assert sorted(s.to for s in sends(out, "cancel")) == ["r1", "r2"]
    assert sends(out, "call_for_bids")  # settled: the next round starts
    assert "acks:a1" not in m.timers
    assert m.auctioneer.results()["reauctions"][0]["cause"] == "refused"


def test_awards_that_keep_falling_through_fail_the_task() -> None:
    m = Market([visit("v1")], max_award_attempts=2)
    m.join("r1", "r2")
    for _ in range(2):
        m.bid("r1", "v1", 2.0)
        m.fire("deadline")
        m.ack("r1", "v1", accepted=False, reason="busy")
    assert m.auctioneer.task_state("v1") is TaskState.FAILED
    assert m.auctioneer.results()["tasks"][0]["reason"].startswith("2 awards fell through")


def test_a_holder_reporting_failure_puts_the_task_back() -> None:
    m = Market([visit("v1")])
    m.join("r1", "r2")
    m.award("v1", "r1")
    out = m.progress("r1", "v1", "failed", reason="blocked", route=((0.2, 0.0, 0.0), (1.0, 0.5, 0.0)))
    assert m.auctioneer.task_state("v1") is TaskState.OPEN
    assert sends(out, "call_for_bids")
    # its partial route is kept
    assert m.auctioneer.results()["robots"][0]["route"][-1] == [1.0, 0.5, 0.0]


# --------------------------------------------------------------------------- robot loss


def test_peer_lost_reauctions_the_robots_unfinished_tasks() -> None:
    m = Market([visit("v1"), visit("v2")], robots=("r1", "r2"))
    m.join("r1", "r2")
    m.award("v1", "r1")
    m.progress("r1", "v1", "done", time=1.0)  # done work stays done
    m.award("v2", "r1")
    out = m.event(PeerLost(robot="r1"), at=2.0)
    assert m.auctioneer.task_state("v1") is TaskState.DONE
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    assert not sends(out, "cancel")  # nobody else held it
    (cfb,) = sends(out, "call_for_bids")
    assert isinstance(cfb.message, CallForBids) and cfb.message.robots == ("r2",)
    assert m.call_task_ids(cfb) == ["v2"]
    m.award("v2", "r2")
    m.progress("r2", "v2", "done", time=6.0)
    results = m.auctioneer.results()
    assert m.auctioneer.finished and results["tasks"][1]["team"] == ["r2"]
    assert results["reauctions"] == [
        {"task": "v2", "time": 2.0, "cause": "robot_lost", "robots": ["r1"], "detail": "r1 lost"}
    ]
    assert results["robots"][0]["lost_at"] == 2.0


def _pair_push_started() -> Market:
    """A market whose push b1 is awarded to r1 + r2 (r1 first, at the box) and started by r1."""
    m = Market([push("b1", solo_speed=0.5)], robots=("r1", "r2", "r3"))
    m.join("r1", "r2", "r3")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    m.progress("r1", "b1", "started")
    return m


def test_peer_lost_releases_the_partner_of_a_pair_task() -> None:
    m = _pair_push_started()
    out = m.event(PeerLost(robot="r2"), at=1.0)
    (cancel,) = sends(out, "cancel")
    assert cancel.to == "r1"
    # r1 started: off the market until it says where it left the box (auctioneer/box_moves.py)
    assert m.auctioneer.task_state("b1") is TaskState.PENDING
    # the released partner's report only adds its route (and the box's place), it does not
    # finish the task
    m.progress("r1", "b1", "failed", reason="cancelled", route=((0.2, 0.0, 0.0), (1.0, 0.8, 0.0)))
    assert m.auctioneer.task_state("b1") is TaskState.OPEN
    assert m.auctioneer.results()["robots"][0]["route"][-1] == [1.0, 0.8, 0.0]
    # the two robots left can still do it
    m.award("b1", "r3")
    assert m.auctioneer.task_state("b1") is TaskState.COMMITTED


def test_a_task_nobody_left_can_do_fails_with_its_reason() -> None:
    m = Market([push("b1"), visit("v1")])
    m.join("r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    m.event(PeerLost(robot="r2"))
    assert m.auctioneer.task_state("b1") is TaskState.FAILED
    assert m.auctioneer.results()["tasks"][0]["reason"] == "needs 2 robots, 1 alive in the swarm"
    assert m.auctioneer.task_state("v1") is TaskState.OPEN  # r1 can still visit


def test_a_lost_robot_that_comes_back_drops_the_reauctioned_tasks() -> None:
    m = Market([visit("v1")], robots=("r1", "r2"))
    m.event(PeerJoined(robot="r1"))
    m.event(PeerJoined(robot="r2"))
    m.join("r1", "r2")
    m.award("v1", "r1")
    m.event(PeerLost(robot="r1"))
    assert refusals(m.join("r1")) == ["sender_not_alive"]  # no token, no comeback
    out = m.event(PeerJoined(robot="r1"))
    (cancel,) = sends(out, "cancel")
    assert cancel.to == "r1" and cancel.message.task_id == "v1"  # type: ignore[union-attr]
    assert "r1" in m.auctioneer.alive_robots


# --------------------------------------------------------------------------- release and cancel


def test_tasks_enter_the_market_at_release_at() -> None:
    m = Market([visit("v1"), visit("v2", release_at=3.0)])
    assert m.auctioneer.task_state("v2") is TaskState.PENDING
    assert StartTimer(name="release:v2", at=3.0) in m.started
    m.join("r1", "r2")
    (cfb,) = sends(m.history, "call_for_bids")
    assert [t.id for t in cfb.message.tasks] == ["v1"]  # type: ignore[union-attr]
    m.award("v1", "r1")
    out = m.fire("release")
    assert m.now == 3.0 and m.auctioneer.task_state("v2") is TaskState.OPEN
    (cfb,) = sends(out, "call_for_bids")
    assert [t.id for t in cfb.message.tasks] == ["v2"]  # type: ignore[union-attr]


def test_a_task_released_during_a_round_waits_for_the_next_round() -> None:
    m = Market([visit("v1"), visit("v2", release_at=0.1)])
    m.join("r1", "r2")
    m.fire("release")
    assert m.auctioneer.task_state("v2") is TaskState.OPEN
    assert refusals(m.bid("r1", "v2", 1.0)) == ["task_not_in_auction"]
    out = m.fire("deadline")
    (cfb,) = sends(out, "call_for_bids")
    assert sorted(m.call_task_ids(cfb)) == ["v1", "v2"]


def test_cancelling_an_awarded_task_tells_its_holders() -> None:
    m = Market([push("b1"), visit("v1")], cancellations={"b1": 2.0})
    m.join("r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    out = m.run_timers_until(2.0)
    assert sorted(s.to for s in sends(out, "cancel")) == ["r1", "r2"]
    assert m.auctioneer.task_state("b1") is TaskState.CANCELLED
    task = m.auctioneer.results()["tasks"][0]
    assert task["status"] == "cancelled" and task["reason"] == "cancelled at 2 s"
    assert refusals(m.progress("r1", "b1", "done")) == ["task_finished"]


def test_cancelling_a_pending_task_and_one_already_done() -> None:
    m = Market([visit("v1"), visit("v2", release_at=5.0)], cancellations={"v1": 4.0, "v2": 1.0})
    m.join("r1", "r2")
    m.award("v1", "r1")
    m.progress("r1", "v1", "done", time=1.0)
    m.run_timers_until(6.0)
    assert m.auctioneer.task_state("v2") is TaskState.CANCELLED  # never released
    assert m.auctioneer.task_state("v1") is TaskState.DONE  # cancel came too late
    assert logs(m.history, "cancel_ignored")
    assert m.auctioneer.finished


def test_cancellation_due_at_start() -> None:
    m = Market([visit("v1")], cancellations={"v1": 0.0})
    assert m.auctioneer.task_state("v1") is TaskState.CANCELLED and m.auctioneer.finished


def test_an_empty_market_is_finished_at_once() -> None:
    m = Market([])
    assert m.auctioneer.finished and logs(m.started, "market_finished")


# --------------------------------------------------------------------------- determinism


def _script() -> list[object]:
    m = Market(
        [visit("v1"), push("b1"), visit("v2", release_at=1.0)],
        robots=("r1", "r2", "r3"),
        clearing="combinatorial",
    )
    m.join("r3", "r1", "r2")
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 5.0, team=("r1", "r2"))
    m.bid("r3", "v1", 5.0)
    m.bid("r2", "v1", 5.0)
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    m.ack("r3", "v1")
    m.run_timers_until(3.0)
    return [*m.history, m.auctioneer.results()]


def test_the_same_events_give_the_same_actions() -> None:
    assert _script() == _script()


def test_results_match_the_shared_results_checker() -> None:
    """``results()`` plus the driver's ``scenario``/``seed`` is what ``launch_scripts.evaluation.results``
    accepts (the contract both ``simulate`` and ``run`` write)."""
    from launch_scripts.evaluation.results import validate_results

    m = Market([visit("v1"), push("b1"), visit("v2")], robots=("r1", "r2", "r3"), cancellations={"v2": 0.5})
    m.join("r1", "r2", "r3")
    m.award("v1", "r3", price=2.0)
    m.progress("r3", "v1", "done", time=2.0, route=((0.0, 0.0, 0.0), (2.0, 2.0, 0.0)))
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 9.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    m.run_timers_until(1.0)
    box = ((3.0, 2.0, 2.0), (9.0, 8.0, 8.0))
    m.progress(
        "r1", "b1", "done", time=9.0, route=((0.0, 0.0, 0.0), (3.0, 2.0, 2.0), (9.0, 8.0, 8.0)), box_route=box
    )
    m.progress("r2", "b1", "done", time=9.0, route=((0.0, 0.0, 0.0), (3.0, 2.0, 2.0), (9.0, 8.0, 8.0)))
    assert m.auctioneer.finished
    results = {"scenario": "hand", "seed": 0, **m.auctioneer.results()}
    model = validate_results(results)
    assert model.makespan == 9.0 and model.total_time == 11.0
    assert [t.status for t in model.tasks] == ["done", "done", "cancelled"]


def test_a_report_whose_route_goes_back_in_time_is_refused_and_the_results_stay_valid() -> None:
    """A robot's report is its word, but a route (or box route) that runs backwards would make
    the whole run's results invalid, so nothing of the market could be written: it is refused.
    Two reports whose times overlap cannot make the robot's route go back either."""
    from launch_scripts.evaluation.results import validate_results

    m = Market([visit("v1"), push("b1"), visit("v2")], robots=("r1", "r2"))
    m.join("r1", "r2")
    m.award("v1", "r1", price=4.0)
    backwards = ((4.0, 3.0, 4.0), (0.5, 0.0, 0.0))
    out = m.progress("r1", "v1", "done", time=4.0, route=backwards)
    assert refusals(out) == ["route_back_in_time"]
    assert m.auctioneer.task_state("v1") is TaskState.COMMITTED
    m.progress("r1", "v1", "done", time=4.0, route=((0.0, 0.0, 0.0), (4.0, 3.0, 4.0)))
    m.reply("r2", "r1", "b1")
    m.bid("r1", "b1", 9.0, team=("r1", "r2"))
    m.fire("deadline")
    m.ack("r1", "b1")
    m.ack("r2", "b1")
    box = ((9.0, 8.0, 8.0), (3.0, 2.0, 2.0))
    out = m.progress("r1", "b1", "done", time=9.0, route=((4.0, 3.0, 4.0), (9.0, 8.0, 8.0)), box_route=box)
    assert refusals(out) == ["route_back_in_time"]
    # r1's report starts before its v1 report ends (2 s < 4 s): the overlap is not kept
    overlapping = ((2.0, 3.0, 4.0), (3.0, 2.0, 2.0), (9.0, 8.0, 8.0))
    m.progress("r1", "b1", "done", time=9.0, route=overlapping, box_route=box[::-1])
    m.progress("r2", "b1", "done", time=9.0, route=((0.0, 0.0, 0.0), (9.0, 8.0, 8.0)))
    m.fire("deadline")  # v2: no bid
    results = {"scenario": "hand", "seed": 0, **m.auctioneer.results()}
    model = validate_results(results)
    assert model.robots[0].route == [(0.0, 0.0, 0.0), (4.0, 3.0, 4.0), (9.0, 8.0, 8.0)]
    assert [t.status for t in model.tasks][:2] == ["done", "done"]
    assert m.auctioneer.results()["refusals"] == {"route_back_in_time": 2}


def test_every_bid_a_robot_leading_teams_of_up_to_eight_may_send_is_within_the_default_bound() -> None:
    """One task movable by every team size 1..8, one robot inviting the seven others: alone, one
    pair per consent, and for each consent a new best team of each size 3..8 it can now fill
    (1 + 7 + 21 = 29 bids; the agent's worst case).  None is refused ``too_many_bids``."""
    robots = tuple(f"r{i}" for i in range(1, 9))
    box = push("b1", solo_speed=0.2, team_speeds=(0.3, 0.4, 0.5, 0.6, 0.7, 0.8))
    assert box.team_sizes() == frozenset(range(1, 9))
    m = Market([box], robots=robots, bid_window=5.0)
    m.join(*robots)
    got: list[str] = []
    got += refusals(m.bid("r1", "b1", 9.0))
    consenting: list[str] = []
    for partner in robots[1:]:
        got += refusals(m.reply(partner, "r1", "b1"))
        consenting.append(partner)
        got += refusals(m.bid("r1", "b1", 8.0, team=("r1", partner)))
        for size in range(3, len(consenting) + 2):
            # the newest consent joins each size's team, a new team for the book
            team = ("r1", *consenting[-(size - 1) :])
            got += refusals(m.bid("r1", "b1", 8.0 - 0.1 * size, team=team))
    assert got == []


def test_team_first_awards_a_team_task_before_cheaper_single_work() -> None:
    m = Market([visit("v1"), push("b1", solo_speed=0.5)], robots=("r1", "r2", "r3"), team_first=True)
    m.join("r1", "r2", "r3")
    m.bid("r1", "v1", 4.0)
    m.bid("r3", "b1", 12.0)  # alone
    m.reply("r3", "r2", "b1")
    m.bid("r2", "b1", 9.0, team=("r2", "r3"))
    out = m.fire("deadline")
    awarded = sorted((s.message.task_id, s.to) for s in sends(out, "award"))  # type: ignore[union-attr]
    assert awarded == [("b1", "r2"), ("b1", "r3")]


@pytest.mark.parametrize("clearing", ["sequential", "regret"])
def test_meetings_last_awards_a_cheap_meeting_only_after_the_other_work(clearing: str) -> None:
    tasks = [visit("v1"), rendezvous("m1"), push("b1", solo_speed=0.5)]
    for meetings_last, first in ((True, {"v1"}), (False, {"m1"})):
        m = Market(tasks, robots=("r1", "r2", "r3"), meetings_last=meetings_last, clearing=clearing)
        m.join("r1", "r2", "r3")
        m.bid("r3", "v1", 4.0)
        m.bid("r3", "b1", 12.0)
        m.reply("r2", "r1", "m1")
        m.bid("r1", "m1", 1.5, team=("r1", "r2"))
        out = m.fire("deadline")
        assert {s.message.task_id for s in sends(out, "award")} == first  # type: ignore[union-attr]


def test_meetings_last_still_awards_a_meeting_when_nothing_else_has_a_bid() -> None:
    m = Market([visit("v1"), rendezvous("m1")], robots=("r1", "r2"), meetings_last=True)
    m.join("r1", "r2")
    m.reply("r2", "r1", "m1")
    m.bid("r1", "m1", 6.0, team=("r1", "r2"))  # v1 has no bid this round
    out = m.fire("deadline")
    assert {s.message.task_id for s in sends(out, "award")} == {"m1"}  # type: ignore[union-attr]


def test_meetings_last_applies_neither_to_total_time_nor_to_combinatorial_clearing() -> None:
    for options in ({"objective": "total-time"}, {"clearing": "combinatorial"}):
        m = Market([visit("v1"), rendezvous("m1")], robots=("r1", "r2", "r3"), meetings_last=True, **options)
        m.join("r1", "r2", "r3")
        m.bid("r3", "v1", 4.0)
        m.reply("r2", "r1", "m1")
        m.bid("r1", "m1", 1.5, team=("r1", "r2"))
        out = m.fire("deadline")
        assert "m1" in {s.message.task_id for s in sends(out, "award")}  # type: ignore[union-attr]


def test_team_order_largest_awards_the_team_task_whose_best_bid_is_largest() -> None:
    tasks = [push("b1"), push("b2"), visit("v1")]
    for order, first in (("ssi", "b1"), ("largest", "b2")):
        m = Market(tasks, robots=("r1", "r2"), team_first=True, team_order=order)
        m.join("r1", "r2")
        m.bid("r1", "v1", 1.0)
        for task_id, price in (("b1", 5.0), ("b2", 8.0)):
            m.reply("r2", "r1", task_id)
            m.bid("r1", task_id, price, team=("r1", "r2"))
        out = m.fire("deadline")
        assert {s.message.task_id for s in sends(out, "award")} == {first}  # type: ignore[union-attr]


def test_a_push_cut_off_after_its_box_moved_is_called_again_from_where_the_box_was_left() -> None:
    m = _pair_push_started()
    m.event(PeerLost(robot="r2"), at=1.0)
    assert m.auctioneer.task_state("b1") is TaskState.PENDING  # no call before r1's report
    cut = ((0.5, 2.0, 2.0), (1.0, 2.25, 2.0))
    out = m.progress("r1", "b1", "failed", reason="cancelled", route=((0.0, 1.0, 2.0), *cut), box_route=cut)
    (call,) = sends(out, "call_for_bids")
    (task,) = [t for t in call.message.tasks if t.id == "b1"]
    assert task.box == (2.25, 2.0) and task.goal == (8.0, 8.0)
    assert logs(out, "box_moved")
