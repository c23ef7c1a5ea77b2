"""The awards of an auction round from the standing bids in the book: the clearing rule of the
market (``MarketConfig.clearing``, ``multi_award``) after its filters (``meetings_last``,
``team_first``), and, while pair floors stand, the walk that stops at a floor whose bid could
win (:mod:`auctioneer.pair_floors`).  The rules themselves are :mod:`auctioneer.clearing` and
:mod:`auctioneer.bid_book`; this picks which of them a round uses and what it is given.

A function of the books and the market's settings: the auctioneer calls it when a round clears
and keeps what it returns (the winners, and the floors the next call asks to be priced).
"""

from __future__ import annotations

from collections.abc import Callable

from auctioneer.bid_book import StandingBook, standing_awards, standing_walk
from auctioneer.clearing import Candidate, clear, clear_sequential, meetings_last, teams_first
from auctioneer.config import MarketConfig
from auctioneer.pair_floors import PairFloorBook, StandingPairFloor, pair_floor_walk


def round_winners(
    market: MarketConfig,
    book: StandingBook,
    pair_floors: PairFloorBook,
    current_objective: Callable[[], float],
    team_task: Callable[[str], bool],
    meeting_task: Callable[[str], bool],
) -> tuple[list[Candidate], list[StandingPairFloor]]:
    """The awards of the round from the bids in ``book``, and the pair floors to price in the
    next call (``[]`` unless floors stand).  ``current_objective``: the team objective (s) of
    the work awarded so far; ``team_task`` / ``meeting_task``: whether a task is one a team may
    bid for / only a meeting."""
    makespan = market.objective == "makespan"
    filters = makespan and market.clearing != "combinatorial"
    meetings = filters and market.meetings_last
    teams = filters and market.team_first
    largest = market.team_order == "largest"
    walked = market.clearing == "sequential" and market.multi_award
    if pair_floors:
        return _winners_with_pair_floors(
            market, book, pair_floors, team_task, meeting_task, meetings, teams, largest
        )
    if walked and not ((meetings and _filters_meetings(book)) or (teams and _filters_teams(book, largest))):
        # every bid in the book is a candidate: the walk reads the book's order
        return standing_walk(book.walk()), []
    current = current_objective()
    candidates = book.candidates()
    if meetings:
        candidates = meetings_last(candidates, meeting_task)
    if teams:
        candidates = teams_first(candidates, team_task, largest=largest)
    if market.clearing != "sequential":
        return clear(candidates, market.objective, market.clearing, current), []
    if market.multi_award:
        return standing_awards(candidates, market.objective, current), []
    return clear_sequential(candidates, market.objective, current), []


def _winners_with_pair_floors(
    market: MarketConfig,
    book: StandingBook,
    pair_floors: PairFloorBook,
    team_task: Callable[[str], bool],
    meeting_task: Callable[[str], bool],
    meetings: bool,
    teams: bool,
    largest: bool,
) -> tuple[list[Candidate], list[StandingPairFloor]]:
    """:func:`round_winners` while pair floors stand (sequential clearing): the filters see each
    floor as the bid it stands for, and the walk stops at a floor its bid could beat
    (:func:`auctioneer.pair_floors.pair_floor_walk`); the floors to price go to the next call."""
    bounded = {f.key: f for f in pair_floors}
    candidates = [*book.candidates(), *(f.candidate for f in bounded.values())]
    if meetings:
        candidates = meetings_last(candidates, meeting_task)
    if teams:
        candidates = teams_first(candidates, team_task, largest=largest)
    exact = [c for c in candidates if (c.task_id, c.team) not in bounded]
    floors = [bounded[(c.task_id, c.team)] for c in candidates if (c.task_id, c.team) in bounded]
    return pair_floor_walk(exact, floors, multi_award=market.multi_award)


def _filters_meetings(book: StandingBook) -> bool:
    """Whether ``meetings_last`` leaves out some bid of the book (there are bids for meetings
    and for other tasks)."""
    return 0 < book.count(meeting=True) < len(book)


def _filters_teams(book: StandingBook, largest: bool) -> bool:
    """Whether ``teams_first`` leaves out some bid of the book (there are bids for team tasks
    and for others, or, ``largest``, for team tasks at all)."""
    team_bids = book.count(team=True)
    return team_bids > 0 and (largest or team_bids < len(book))
