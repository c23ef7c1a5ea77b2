"""A recreation that only a kick (:meth:`auctioneer.recreate.Recreation._kick`) improves, driven
by hand; ``python -m tests.support.kicked_recreation`` prints its steps, the plan it makes and
what each step was priced after (for a check that the search does not depend on the process's hash seed)."""

from __future__ import annotations

from auctioneer.bid_book import BookedBid
from auctioneer.recreate import Recreation
from protocol.messages import PlanSummary

ROBOTS = ("r1", "r2", "r3")
TASKS = ("a", "b", "c", "d", "e")
PRICE: dict[tuple[str, tuple[str, ...]], float] = {
    ("a", ("r1",)): 14.0,
    ("a", ("r2",)): 27.0,
    ("a", ("r3",)): 29.0,
    ("a", ("r1", "r2")): 11.0,
    ("a", ("r2", "r3")): 10.0,
    ("b", ("r2",)): 4.0,
    ("b", ("r1", "r3")): 16.0,
    ("c", ("r1",)): 10.0,
    ("c", ("r2",)): 2.0,
    ("c", ("r3",)): 10.0,
    ("c", ("r1", "r2")): 8.0,
    ("c", ("r1", "r3")): 11.0,
    ("d", ("r3",)): 17.0,
    ("d", ("r1", "r3")): 8.0,
    ("d", ("r2", "r3")): 27.0,
    ("e", ("r1",)): 2.0,
    ("e", ("r3",)): 14.0,
    ("e", ("r1", "r3")): 27.0,
    ("e", ("r2", "r3")): 4.0,
}
"""Per task and team, how long (s) the team takes for it: its members' values after it are the
largest of their values before it plus this (a robot works its tasks one after the other)."""
NOW = {"r1": 19.0, "r2": 7.0, "r3": 15.0}
HELD = {"a": ("r3",), "b": ("r1", "r3"), "c": ("r1",), "d": ("r3",), "e": ("r3",)}


def recreation(kicks: int) -> Recreation:
    """The recreation of :data:`TASKS` on the makespan, with every search of the default market
    but ``kicks`` relabellings, started from :data:`NOW` with every task released to 0 s."""
    made = Recreation(
        tasks=TASKS,
        held=dict(HELD),
        objective="makespan",
        baseline=0.0,
        threshold=1e-3,
        width=8,
        detours=1,
        detour_depth=3,
        exchanges=256,
        kicks=kicks,
    )
    assert made.start(dict(NOW), dict.fromkeys(ROBOTS, 0.0))
    return made


Asked = tuple[str, int, tuple[str, ...], tuple[tuple[str, tuple[str, ...]], ...]]
"""What a step asked: its order, how many placements it was priced after, the robots asked to
price (``repricing``) and the bids it named (``wanted``)."""


def drive(made: Recreation, trace: list[str] | None = None, asked: list[Asked] | None = None) -> int:
    """Price every step of ``made`` from :data:`PRICE` until it is done (a step that names its
    bids gets those only); the steps priced.  ``trace``: gets what each step was priced after
    and the bids it asked for; ``asked``: what each step asked (:data:`Asked`)."""
    steps = 0
    while True:
        if trace is not None:
            trace.append(f"{[(p.task_id, p.team) for p in made.prefix]} {made.wanted()}")
        if asked is not None:
            asked.append((made.order, len(made.prefix), made.repricing(), made.wanted()))
        current = made.values_after(made.prefix)
        placed = {p.task_id for p in made.prefix}
        repricing = set(made.repricing()) or set(ROBOTS)
        wanted = set(made.wanted())
        bids: dict[tuple[str, tuple[str, ...]], BookedBid] = {}
        for (task, team), cost in PRICE.items():
            if task in placed or not set(team) & repricing or (wanted and (task, team) not in wanted):
                continue
            values = tuple(max(current[r] for r in team) + cost for _ in team)
            plan = PlanSummary(robots=team, start_time=0.0, finish_time=max(values))
            bids[(task, team)] = BookedBid(
                sender=team[0],
                msg_id="m1",
                auction_id=f"p{steps + 1}",
                task_id=task,
                price=max(values),
                plan=plan,
                values=values,
            )
        steps += 1
        if made.step(bids) is None:
            return steps


def main() -> None:
    made = recreation(24)
    trace: list[str] = []
    steps = drive(made, trace)
    print(steps, [(p.task_id, p.team, p.values) for p in made.result()])
    print("\n".join(trace))


if __name__ == "__main__":
    main()
