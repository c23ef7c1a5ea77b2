"""Hypothesis strategies for every wire message, and one fixed example of each kind.

Strategies draw only valid field values (so every drawn message must round-trip); ids can be
drawn from a small pool so that state-machine tests hit existing tasks, robots and auctions.
"""

from __future__ import annotations

from collections.abc import Sequence

from hypothesis import strategies as st

from protocol.messages import (
    Award,
    AwardAck,
    Bid,
    Bids,
    CallForBids,
    CancelTask,
    Holding,
    Message,
    PlanSummary,
    PushTask,
    Receipt,
    Release,
    ReleaseAck,
    RendezvousTask,
    Resync,
    RobotState,
    SwapPrice,
    SyncReport,
    TaskProgress,
    TeamAnswer,
    TeamInvite,
    TeamReply,
    TradeCall,
    TradePrice,
    TradeQuote,
    VisitTask,
)

IDS = st.from_regex(r"[A-Za-z0-9_.\-]{1,12}", fullmatch=True)
NONNEG = st.floats(min_value=0.0, max_value=1e6, allow_nan=False, allow_infinity=False)
POSITIVE = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False, allow_infinity=False)
COORD = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
POINT = st.tuples(COORD, COORD)
TIMED = st.tuples(NONNEG, COORD, COORD)
REASON = st.text(max_size=40)


def ids_from(pool: Sequence[str] | None) -> st.SearchStrategy[str]:
    return IDS if pool is None else st.sampled_from(list(pool))


def tasks(
    task_ids: Sequence[str] | None = None,
) -> st.SearchStrategy[VisitTask | PushTask | RendezvousTask]:
    tid = ids_from(task_ids)
    visit = st.builds(VisitTask, id=tid, location=POINT, service_time=NONNEG, release_at=NONNEG)
    push = st.builds(
        PushTask,
        id=tid,
        box=POINT,
        goal=POINT,
        solo_speed=st.one_of(st.just(0.0), POSITIVE),
        joint_speed=POSITIVE,
        release_at=NONNEG,
    )
    rendezvous = st.builds(
        RendezvousTask,
        id=tid,
        region=st.one_of(st.none(), st.lists(POINT, min_size=3, max_size=5).map(tuple)),
        release_at=NONNEG,
    )
    return st.one_of(visit, push, rendezvous)


def plans(robot_ids: Sequence[str] | None = None) -> st.SearchStrategy[PlanSummary]:
    rid = ids_from(robot_ids)
    return st.builds(
        PlanSummary,
        robots=st.one_of(st.tuples(rid), st.tuples(rid, rid)),
        start_time=NONNEG,
        finish_time=NONNEG,
        meet_point=st.one_of(st.none(), POINT),
        meet_time=st.one_of(st.none(), NONNEG),
    )


def _trade_prices(tid: st.SearchStrategy[str]) -> st.SearchStrategy[TradePrice]:
    return st.builds(TradePrice, task_id=tid, value=NONNEG, start_time=NONNEG, finish_time=NONNEG)


def messages(
    *,
    swarm: Sequence[str] | None = None,
    robots: Sequence[str] | None = None,
    task_ids: Sequence[str] | None = None,
    auctions: Sequence[str] | None = None,
    kinds: Sequence[str] | None = None,
) -> st.SearchStrategy[Message]:
    """Any valid message; ids drawn from the given pools (any valid id when a pool is None)."""
    sw, rid, tid, aid = ids_from(swarm), ids_from(robots), ids_from(task_ids), ids_from(auctions)
    env = {"swarm": sw, "sender": rid, "msg_id": IDS}
    by_kind: dict[str, st.SearchStrategy[Message]] = {
        "robot_state": st.builds(
            RobotState,
            **env,
            robot=rid,
            position=POINT,
            speed=POSITIVE,
            ready_at=NONNEG,
            available=st.booleans(),
        ),
        "call_for_bids": st.builds(
            CallForBids,
            **env,
            auction_id=aid,
            round=st.integers(0, 10_000),
            tasks=st.lists(tasks(task_ids), min_size=1, max_size=3).map(tuple),
            deadline=NONNEG,
            objective=st.sampled_from(["makespan", "total-time"]),
            team_bids=st.booleans(),
            robots=st.lists(rid, max_size=3).map(tuple),
            repricing=st.lists(rid, max_size=3).map(tuple),
            held_by=st.lists(st.lists(rid, min_size=1, max_size=2).map(tuple), max_size=3).map(tuple),
            after_awards=st.lists(rid, max_size=3).map(tuple),
        ),
        "bids": st.lists(
            st.builds(
                Bid,
                task_id=tid,
                price=NONNEG,
                plan=plans(robots),
                values=st.lists(NONNEG, max_size=2).map(tuple),
            ),
            max_size=3,
        ).flatmap(
            lambda bids: st.builds(
                Bids,
                **env,
                auction_id=aid,
                bids=st.just(tuple(bids)),
                more=st.booleans(),
                total=st.integers(len(bids), 1000),
            )
        ),
        "team_invite": st.builds(
            TeamInvite,
            **env,
            auction_id=aid,
            tasks=st.lists(tid, min_size=1, max_size=3).map(tuple),
            partner=rid,
            speed=POSITIVE,
        ),
        "team_reply": st.builds(
            TeamReply,
            **env,
            auction_id=aid,
            inviter=rid,
            speed=POSITIVE,
            answers=st.lists(
                st.builds(
                    TeamAnswer,
                    task_id=tid,
                    consent=st.booleans(),
                    position=POINT,
                    ready_at=NONNEG,
                    value=st.none() | NONNEG,
                ),
                min_size=1,
                max_size=3,
            ).map(tuple),
        ),
        "award": st.builds(
            Award,
            **env,
            auction_id=aid,
            task_id=tid,
            plan=plans(robots),
            ack_deadline=NONNEG,
            bid_auction=st.one_of(st.none(), aid),
            reprice_in=st.one_of(st.none(), aid),
        ),
        "award_ack": st.builds(
            AwardAck, **env, auction_id=aid, task_id=tid, accepted=st.booleans(), reason=REASON
        ),
        "task_progress": st.builds(
            TaskProgress,
            **env,
            task_id=tid,
            status=st.sampled_from(["started", "done", "failed"]),
            time=NONNEG,
            reason=REASON,
            route=st.lists(TIMED, max_size=4).map(tuple),
            box_route=st.lists(TIMED, max_size=3).map(tuple),
            meet_point=st.one_of(st.none(), POINT),
            auction_id=aid,
        ),
        "cancel": st.builds(CancelTask, **env, task_id=tid, reason=REASON),
        "trade_call": st.builds(
            TradeCall,
            **env,
            trade_id=aid,
            tasks=st.lists(tasks(task_ids), max_size=3).map(tuple),
            holders=st.lists(rid, max_size=3).map(tuple),
            deadline=NONNEG,
            objective=st.sampled_from(["makespan", "total-time"]),
            repricing=st.lists(rid, max_size=3).map(tuple),
            improve_routes=st.booleans(),
            swaps=st.booleans(),
            insert_cap=st.one_of(st.none(), NONNEG),
        ),
        "trade_quote": st.builds(
            TradeQuote,
            **env,
            trade_id=aid,
            value=NONNEG,
            release=st.lists(_trade_prices(tid), max_size=3).map(tuple),
            insert=st.lists(_trade_prices(tid), max_size=3).map(tuple),
            swap=st.lists(
                st.builds(SwapPrice, give=tid, take=tid, value=NONNEG, start_time=NONNEG, finish_time=NONNEG),
                max_size=2,
            ).map(tuple),
            floor=st.one_of(st.none(), NONNEG),
        ),
        "release": st.builds(Release, **env, trade_id=aid, task_id=tid, buyer=rid),
        "release_ack": st.builds(
            ReleaseAck, **env, trade_id=aid, task_id=tid, accepted=st.booleans(), reason=REASON
        ),
        "resync": st.builds(Resync, **env, term=st.integers(1, 1000)),
        "sync_report": st.builds(
            SyncReport,
            **env,
            resync_term=st.integers(1, 1000),
            held=st.lists(
                st.builds(
                    Holding,
                    task_id=tid,
                    auction_id=aid,
                    status=st.sampled_from(["committed", "started", "done"]),
                ),
                max_size=3,
            ).map(tuple),
        ),
        "receipt": st.builds(Receipt, **env, msg_ids=st.lists(IDS, min_size=1, max_size=4).map(tuple)),
    }
    chosen = list(by_kind) if kinds is None else list(kinds)
    return st.one_of(*(by_kind[k] for k in chosen))


_ENV = {"swarm": "s1", "msg_id": "m7"}
_PAIR_PLAN = PlanSummary(
    robots=("r1", "r2"), start_time=1.5, finish_time=9.25, meet_point=(4.0, 2.5), meet_time=3.0
)

EXAMPLES: dict[str, Message] = {
    "robot_state": RobotState(**_ENV, sender="r1", robot="r1", position=(1.0, 2.0), speed=0.5, ready_at=0.0),
    "call_for_bids": CallForBids(
        **_ENV,
        sender="auctioneer",
        auction_id="a1",
        round=1,
        tasks=(
            VisitTask(id="v1", location=(12.0, 3.0), service_time=1.0),
            PushTask(id="b1", box=(10.0, 12.0), goal=(25.0, 15.0), solo_speed=0.0, joint_speed=0.8),
            RendezvousTask(id="m1", region=((14.0, 2.0), (18.0, 2.0), (18.0, 6.0)), release_at=5.0),
        ),
        deadline=0.2,
        robots=("r1", "r2"),
        repricing=("r2",),
        after_awards=("r2",),
        floors=8,
        deepen=("r2",),
    ),
    "bids": Bids(
        **_ENV,
        sender="r1",
        auction_id="a1",
        bids=(
            Bid(task_id="b1", price=9.25, plan=_PAIR_PLAN, values=(9.25, 9.25)),
            Bid(task_id="v1", price=4.5, plan=PlanSummary(robots=("r1",), start_time=0.2, finish_time=4.5)),
        ),
        more=False,
        total=3,
        floor=6.5,
    ),
    "team_invite": TeamInvite(
        **_ENV, sender="r1", auction_id="a1", tasks=("b1", "m2"), partner="r2", speed=1.0
    ),
    "team_reply": TeamReply(
        **_ENV,
        sender="r2",
        auction_id="a1",
        inviter="r1",
        speed=1.0,
        answers=(
            TeamAnswer(task_id="b1", consent=True, position=(3.0, 4.0), ready_at=2.0, value=2.0),
            TeamAnswer(task_id="m2", consent=False, position=(3.0, 4.0), ready_at=2.0),
        ),
    ),
    "award": Award(
        **_ENV,
        sender="auctioneer",
        auction_id="a1",
        task_id="b1",
        plan=_PAIR_PLAN,
        ack_deadline=1.2,
        bid_auction="a0",
        reprice_in="a2",
    ),
    "award_ack": AwardAck(**_ENV, sender="r2", auction_id="a1", task_id="b1", accepted=True),
    "task_progress": TaskProgress(
        **_ENV,
        sender="r1",
        task_id="b1",
        status="done",
        time=9.25,
        route=((1.5, 1.0, 2.0), (3.0, 4.0, 2.5)),
        box_route=((3.0, 10.0, 12.0), (9.25, 25.0, 15.0)),
        meet_point=(4.0, 2.5),
        auction_id="a1",
    ),
    "cancel": CancelTask(**_ENV, sender="auctioneer", task_id="b1", reason="cancelled"),
    "trade_call": TradeCall(
        **_ENV,
        sender="auctioneer",
        trade_id="t1",
        tasks=(VisitTask(id="v1", location=(12.0, 3.0), service_time=1.0),),
        holders=("r1",),
        deadline=0.2,
        insert_cap=30.0,
    ),
    "trade_quote": TradeQuote(
        **_ENV,
        sender="r2",
        trade_id="t1",
        value=20.5,
        insert=(TradePrice(task_id="v1", value=31.0, start_time=20.5, finish_time=31.0),),
        swap=(SwapPrice(give="v2", take="v1", value=25.0, start_time=20.5, finish_time=25.0),),
        floor=32.5,
    ),
    "release": Release(**_ENV, sender="auctioneer", trade_id="t1", task_id="v1", buyer="r2"),
    "release_ack": ReleaseAck(**_ENV, sender="r1", trade_id="t1", task_id="v1", accepted=True),
    "resync": Resync(**_ENV, sender="auctioneer", term=2),
    "sync_report": SyncReport(
        **_ENV,
        sender="r1",
        resync_term=2,
        held=(
            Holding(task_id="v1", auction_id="a3", status="started"),
            Holding(task_id="b1", auction_id="t1", status="done"),
        ),
    ),
    "receipt": Receipt(swarm="s1", msg_id="r3", sender="r1", msg_ids=("m7", "m9")),
}


# a trade round's quotes, for choose_moves: few distinct values, and values a rounding apart (ties
# and near-ties are the hard cases)
TRADE_ROBOTS = ("r1", "r2", "r3", "r4", "r5")
TRADE_TASKS = ("t1", "t2", "t3", "t4", "t5", "t6")
TRADE_VALUES = st.one_of(
    st.sampled_from([0.0, 10.0, 10.0 + 1e-13, 10.001, 20.0, 30.0, 30.0 - 1e-12, 0.1 + 0.2]),
    st.floats(0.0, 40.0, allow_nan=False),
)


@st.composite
def trade_quotes(
    draw: st.DrawFn,
) -> tuple[dict[str, float], dict[tuple[str, str], float], dict[tuple[str, str], TradePrice], dict[str, str]]:
    """A round's ``values``, ``release`` and ``insert`` quotes and ``holders`` (a robot may
    quote a task it holds: :func:`choose_moves` ignores those)."""
    values = {r: draw(TRADE_VALUES) for r in TRADE_ROBOTS}
    holders = {
        t: draw(st.sampled_from(TRADE_ROBOTS))
        for t in draw(st.sets(st.sampled_from(TRADE_TASKS), min_size=1))
    }
    release = {(h, t): draw(TRADE_VALUES) for t, h in holders.items() if draw(st.booleans())}
    insert = {
        (r, t): TradePrice(task_id=t, value=draw(TRADE_VALUES), start_time=0.0, finish_time=1.0)
        for t in holders
        for r in TRADE_ROBOTS
        if draw(st.integers(0, 3)) > 0
    }
    return values, release, insert, holders
