"""The auctioneer's incremental structures agree with the from-scratch computation they replace.

- :class:`auctioneer.bid_book.StandingBook`: over random sequences of bids booked, task state
  changes, robots stopping and resuming work, robots re-pricing, awards and the clock, the book
  after each :meth:`settle` holds exactly the bids a check of every bid keeps (task open, robots
  taking work, a standing pair plan not started), walks them in (price, task, robots) order,
  and its walk's awards are :func:`standing_awards` of every bid; its counts are a recount.
- :class:`auctioneer.trade_columns.QuoteColumns`: over random sequences of trade calls in which
  some robots quote again (new quote objects, tasks quoted twice included) and tasks change
  holder, a call's columns are the rows the index builds from the ``insert`` dictionary, in the
  same order, and :func:`choose_moves` chooses the same moves from either.
"""

from __future__ import annotations

from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from auctioneer import trading
from auctioneer.bid_book import BookedBid, BookKey, StandingBook, standing_awards, standing_walk
from auctioneer.clearing import Candidate
from auctioneer.trade_columns import QuoteColumns
from protocol.messages import PlanSummary, SwapPrice, TradePrice, TradeQuote

ROBOTS = ("r1", "r2", "r3", "r4")
TASKS = ("t1", "t2", "t3", "t4", "t5")
# ties, -0.0 and prices a rounding apart
PRICES = st.sampled_from([0.0, -0.0, 1.0, 1.0 + 2**-52, 2.0, 3.0, 0.1 + 0.2, 0.3])
TEAM_TASKS = {"t4", "t5"}
MEETINGS = {"t5"}

BOOK_TASKS = ("t1", "t4", "t5")  # few: the same task's bids, state changes and awards meet
OPS = st.one_of(
    st.tuples(
        st.just("bid"),
        st.sampled_from(BOOK_TASKS),
        st.sets(st.sampled_from(ROBOTS), min_size=1, max_size=2),
        PRICES,
        st.sampled_from([0.0, 5.0, 10.0]),
        st.booleans(),
    ),
    st.tuples(st.just("task"), st.sampled_from(BOOK_TASKS), st.booleans()),
    st.tuples(st.just("robot"), st.sampled_from(ROBOTS), st.booleans()),
    st.tuples(st.just("reprice"), st.sets(st.sampled_from(ROBOTS), max_size=2)),
    st.tuples(st.just("award"), st.integers(0, 50)),
    st.tuples(st.just("settle"), st.sampled_from([0.0, 2.0, 5.0])),
    st.tuples(st.just("clear")),
)


def _bid(task_id: str, robots: tuple[str, ...], price: float, start: float, auction_id: str) -> BookedBid:
    plan = PlanSummary(robots=robots, start_time=start, finish_time=start + 1.0)
    return BookedBid(robots[0], f"m{task_id}{''.join(robots)}", auction_id, task_id, price, plan, ())


def _rank(c: Candidate) -> tuple[float, str, tuple[str, ...]]:
    return (c.price, c.task_id, c.team)


@settings(max_examples=400, deadline=None)
@given(st.lists(OPS, min_size=20, max_size=80))
def test_the_book_is_the_book_of_checking_every_bid(ops: list[tuple[Any, ...]]) -> None:
    book = StandingBook()
    reference: dict[BookKey, tuple[BookedBid, str]] = {}
    open_tasks = set(BOOK_TASKS)
    working = set(ROBOTS)
    now, auction = 0.0, 1
    for op in ops:
        if op[0] == "bid":
            _, task_id, team, price, start, this_round = op
            robots = tuple(sorted(team))
            key = (task_id, robots)
            auction_id = f"a{auction if this_round else auction - 1}"
            bid = _bid(task_id, robots, price, start, auction_id)
            book.add(key, bid, auction_id, team=task_id in TEAM_TASKS, meeting=task_id in MEETINGS)
            reference[key] = (bid, auction_id)
        elif op[0] == "task":
            _, task_id, is_open = op
            if (task_id in open_tasks) != is_open:
                book.touch(task_id)
            open_tasks = open_tasks | {task_id} if is_open else open_tasks - {task_id}
        elif op[0] == "robot":
            _, robot, takes_work = op
            working = working | {robot} if takes_work else working - {robot}
        elif op[0] == "reprice":
            book.drop_robots(op[1])
            reference = {k: v for k, v in reference.items() if not op[1].intersection(k[1])}
        elif op[0] == "award" and reference:
            key = sorted(reference)[op[1] % len(reference)]
            assert book.pop(key) == reference.pop(key)
        elif op[0] == "settle":
            now += op[1]
            book.settle(now, f"a{auction}", frozenset(working), open_tasks.__contains__)
            reference = {
                key: (bid, auction_id)
                for key, (bid, auction_id) in reference.items()
                if bid.task_id in open_tasks
                and working.issuperset(key[1])
                and (auction_id == f"a{auction}" or len(key[1]) == 1 or bid.plan.start_time >= now - 1e-6)
            }
            auction += 1
            everything = [
                Candidate(task_id=b.task_id, robots=b.plan.robots, price=b.price)
                for b, _ in reference.values()
            ]
            assert len(book) == len(reference)
            assert set(book.tasks) == {k[0] for k in reference}
            assert [_rank(c) for c in book.walk()] == sorted(_rank(c) for c in everything)
            assert standing_walk(book.walk()) == standing_awards(everything, "makespan", 0.0)
            assert book.count(team=True) == sum(k[0] in TEAM_TASKS for k in reference)
            assert book.count(meeting=True) == sum(k[0] in MEETINGS for k in reference)
            assert book.count(team=True, meeting=False) == sum(
                k[0] in TEAM_TASKS - MEETINGS for k in reference
            )
            assert {b.msg_id for b in book.pairs()} == {
                b.msg_id for k, (b, _) in reference.items() if len(k[1]) > 1
            }
        elif op[0] == "clear":
            book.clear()
            reference.clear()
        # between the checks the book holds what was booked and not dropped
        assert sorted((c.task_id, c.team) for c in book.candidates()) == sorted(reference)
        assert all(key in book for key in reference)


# ------------------------------------------------------------------ trade columns

VALUES = st.sampled_from([0.0, 10.0, 10.0 + 1e-13, 20.0, 30.0, 0.1 + 0.2])


@st.composite
def quotes(draw: st.DrawFn, robot: str, call: int) -> TradeQuote:
    """A robot's quote: insert prices for random tasks (a task may come twice), release prices."""
    insert = tuple(
        TradePrice(task_id=t, value=draw(VALUES), start_time=0.0, finish_time=1.0)
        for t in draw(st.lists(st.sampled_from(TASKS), max_size=7))
    )
    release = tuple(
        TradePrice(task_id=t, value=draw(VALUES), start_time=0.0, finish_time=1.0)
        for t in draw(st.lists(st.sampled_from(TASKS), max_size=4))
    )
    swap = tuple(
        SwapPrice(give=give, take=take, value=draw(VALUES), start_time=0.0, finish_time=1.0)
        for give, take in draw(
            st.lists(st.tuples(st.sampled_from(TASKS), st.sampled_from(TASKS)), max_size=8)
        )
    )
    return TradeQuote(
        swarm="s",
        sender=robot,
        msg_id=f"q{call}{robot}",
        trade_id=f"t{call}",
        value=draw(VALUES),
        release=release,
        insert=insert,
        swap=swap,
    )


@st.composite
def calls(draw: st.DrawFn) -> list[tuple[dict[str, TradeQuote], dict[str, str]]]:
    """Trade calls: each some robots alive, their standing quotes (some new), the holders."""
    standing: dict[str, TradeQuote] = {}
    out = []
    for call in range(draw(st.integers(1, 5))):
        for robot in ROBOTS:
            if robot not in standing or draw(st.booleans()):
                standing[robot] = draw(quotes(robot, call))
        # a trade round needs two robots that take work
        alive = [r for r in ROBOTS if draw(st.integers(0, 4)) > 0] or list(ROBOTS[:2])
        alive = alive if len(alive) > 1 else [*alive, next(r for r in ROBOTS if r not in alive)]
        holders = {t: draw(st.sampled_from(ROBOTS)) for t in draw(st.sets(st.sampled_from(TASKS)))}
        out.append(({r: standing[r] for r in alive}, holders))
    return out


def _dictionaries(
    quotes: dict[str, TradeQuote], holders: dict[str, str]
) -> tuple[
    dict[tuple[str, str], float], dict[tuple[str, str], TradePrice], dict[tuple[str, str, str], SwapPrice]
]:
    """``release``, ``insert`` and ``swap`` as the auctioneer builds them from scratch."""
    release = {
        (r, p.task_id): p.value for r in quotes for p in quotes[r].release if holders.get(p.task_id) == r
    }
    insert = {
        (r, p.task_id): p
        for r in quotes
        for p in quotes[r].insert
        if p.task_id in holders and holders[p.task_id] != r
    }
    swap = {
        (r, p.give, p.take): p
        for r in quotes
        for p in quotes[r].swap
        if holders.get(p.give) == r and p.take in holders and holders[p.take] != r
    }
    return release, insert, swap


@settings(max_examples=300, deadline=None)
@given(calls(), st.sampled_from(["makespan", "total-time"]))
def test_the_columns_are_the_rows_of_the_insert_quotes(sequence: Any, objective: Any) -> None:
    columns = QuoteColumns()
    for quotes, holders in sequence:
        release, insert, swap = _dictionaries(quotes, holders)
        values = {r: q.value for r, q in quotes.items()}
        expected = [
            (seller, release[(seller, t)], buyer, p.value, (t, buyer), p)
            for (buyer, t), p in insert.items()
            if (seller := holders[t]) != buyer and seller in values and (seller, t) in release
        ]
        got = columns.columns(quotes, holders, release)
        names = list(values)
        a, va, b, vb = (column.tolist() for column in got.numbers)
        rows = [(names[a[i]], va[i], names[b[i]], vb[i], *got.labels[i]) for i in range(len(a))]
        assert rows == expected
        expected_pairs = [
            (seller, mine.value, buyer, theirs.value, (give, buyer, take), (mine, theirs))
            for (seller, give, take), mine in swap.items()
            if (theirs := swap.get((buyer := holders[take], take, give))) is not None
        ]
        pairs = columns.swaps(quotes, holders)
        a, va, b, vb = (column.tolist() for column in pairs.numbers)
        assert [
            (names[a[i]], va[i], names[b[i]], vb[i], *pairs.labels[i]) for i in range(len(a))
        ] == expected_pairs
        case = (values, release, insert, holders, objective, 0.0, 1e-3, swap)
        plain = trading.choose_moves(*case)
        assert trading.choose_moves(*case, singles=got, swap_columns=pairs) == plain
