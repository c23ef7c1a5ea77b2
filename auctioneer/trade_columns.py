"""The candidates of a trade call (single moves, swaps), kept per robot between calls.

A candidate of :func:`auctioneer.trading.choose_moves` is a robot's insert quote for a task
another robot holds: the buyer to its insert value, the holder to its release value.  A robot's
quote stands from call to call until its schedule changes (then it quotes again), so most of a
call's candidates are those of the last call.  :class:`QuoteColumns` keeps, per robot, the
columns of its standing quote's insert prices (task numbers, values), built once per quote, and
makes a call's candidate columns from them with a few array operations: which task each robot
holds and what its release quote says are the only per-call inputs.  The candidates come out in
the order of the dictionaries the plain way builds (robots in call order, each robot's insert
prices in quote order, a task quoted twice by one robot at its first place with its last
price), so :class:`auctioneer.move_index.MoveIndex` sees the same columns.  Swaps likewise:
a robot's swap quotes (give, take) are kept per quote, and a call pairs each with the quote of
the other task's holder for the exchange the other way, by a search in sorted codes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from auctioneer.move_index import Floats, Ints, Labels, Numbers, TieKey
from protocol.messages import SwapPrice, TradePrice, TradeQuote

P = TypeVar("P")
K = TypeVar("K")
V = TypeVar("V")


@dataclass(frozen=True, slots=True)
class _Block:
    """The insert prices of one quote: task numbers, values and the prices themselves."""

    quote: TradeQuote
    tasks: Ints
    values: Floats
    prices: list[TradePrice]


@dataclass(frozen=True, slots=True)
class _SwapBlock:
    """The swap prices of one quote: the numbers of the tasks given and taken, the prices."""

    quote: TradeQuote
    give: Ints
    take: Ints
    values: Floats
    prices: list[SwapPrice]


@dataclass(frozen=True, slots=True)
class SwapLabels:
    """Swap candidate ``i``'s ``((give, buyer, take), (seller's price, buyer's price))``."""

    prices: list[SwapPrice]
    mine: list[int]
    theirs: list[int]
    """Per candidate, the places in ``prices`` of the seller's and the buyer's quote."""
    buyers: list[str]

    def __getitem__(self, i: int, /) -> tuple[TieKey, tuple[SwapPrice, SwapPrice]]:
        mine = self.prices[self.mine[i]]
        return (mine.give, self.buyers[i], mine.take), (mine, self.prices[self.theirs[i]])


@dataclass(frozen=True, slots=True)
class SingleLabels:
    """Candidate ``i``'s ``((task, buyer), insert price)``, computed when the index asks."""

    prices: list[TradePrice]
    rows: list[int]
    """Per candidate, its place in ``prices``."""
    buyers: list[str]

    def __getitem__(self, i: int, /) -> tuple[TieKey, TradePrice]:
        price = self.prices[self.rows[i]]
        return (price.task_id, self.buyers[i]), price


@dataclass(frozen=True, slots=True)
class Columns(Generic[P]):
    """A call's candidates as :class:`auctioneer.move_index.MoveIndex` takes them."""

    numbers: Numbers
    labels: Labels[P]


SingleColumns = Columns[TradePrice]
SwapColumns = Columns[tuple[SwapPrice, SwapPrice]]


class QuoteColumns:
    """Per robot, the insert and swap columns of its standing quote (the module docstring)."""

    def __init__(self) -> None:
        self._task_number: dict[str, int] = {}
        self._blocks: dict[str, _Block] = {}
        self._swap_blocks: dict[str, _SwapBlock] = {}

    def _number(self, task_id: str) -> int:
        return self._task_number.setdefault(task_id, len(self._task_number))

    def _swap_block(self, robot: str, quote: TradeQuote) -> _SwapBlock:
        block = self._swap_blocks.get(robot)
        if block is not None and block.quote is quote:
            return block
        by_pair: dict[tuple[str, str], SwapPrice] = {}
        for price in quote.swap:  # a dictionary's rule: the first place, the last price
            by_pair[(price.give, price.take)] = price
        give = np.array([self._number(g) for g, _ in by_pair], dtype=np.int64)
        take = np.array([self._number(t) for _, t in by_pair], dtype=np.int64)
        prices = list(by_pair.values())
        block = _SwapBlock(quote, give, take, np.array([p.value for p in prices], dtype=float), prices)
        self._swap_blocks[robot] = block
        return block

    def swaps(self, quotes: Mapping[str, TradeQuote], holders: Mapping[str, str]) -> SwapColumns:
        """The swap candidates of a call: robot ``S`` of ``quotes`` (in call order) giving task
        ``g`` it holds (``holders``: task -> holder) for task ``t`` that robot ``B`` of
        ``quotes`` holds, where ``S`` quoted (g, t) and ``B`` quoted (t, g); in the order of
        ``S``'s quotes."""
        robots = list(quotes)
        number = {robot: k for k, robot in enumerate(robots)}
        blocks = [self._swap_block(robot, quotes[robot]) for robot in robots]
        size = len(self._task_number)
        holder = np.full(size, -1, dtype=np.int64)
        for task_id, robot in holders.items():
            k = self._task_number.get(task_id)
            if k is not None and robot in number:
                holder[k] = number[robot]
        give = np.concatenate([b.give for b in blocks]) if blocks else np.zeros(0, dtype=np.int64)
        take = np.concatenate([b.take for b in blocks]) if blocks else np.zeros(0, dtype=np.int64)
        values = np.concatenate([b.values for b in blocks]) if blocks else np.zeros(0, dtype=float)
        sellers = np.repeat(np.arange(len(robots), dtype=np.int64), [len(b.give) for b in blocks])
        buyers = holder[take]
        held = np.flatnonzero((holder[give] == sellers) & (buyers >= 0) & (buyers != sellers))
        # each quote (robot, give, take) as one integer, and the one the other way
        width = np.int64(max(size, 1))
        code = (sellers[held] * width + give[held]) * width + take[held]
        back = (buyers[held] * width + take[held]) * width + give[held]
        order = np.argsort(code, kind="stable")
        found = np.searchsorted(code[order], back)
        found = np.minimum(found, max(len(code) - 1, 0))
        matched = np.flatnonzero(code[order][found] == back)
        mine = held[matched]
        theirs = held[order[found[matched]]]
        prices = [p for b in blocks for p in b.prices]
        names = np.array(robots, dtype=object)
        numbers = (sellers[mine], values[mine], buyers[mine], values[theirs])
        labels = SwapLabels(prices, mine.tolist(), theirs.tolist(), names[buyers[mine]].tolist())
        return Columns(numbers, labels)

    def _block(self, robot: str, quote: TradeQuote) -> _Block:
        block = self._blocks.get(robot)
        if block is not None and block.quote is quote:
            return block
        by_task: dict[str, TradePrice] = {}
        for price in quote.insert:  # a dictionary's rule: the first place, the last price
            by_task[price.task_id] = price
        tasks = np.array([self._number(t) for t in by_task], dtype=np.int64)
        prices = list(by_task.values())
        block = _Block(quote, tasks, np.array([p.value for p in prices], dtype=float), prices)
        self._blocks[robot] = block
        return block

    def columns(
        self,
        quotes: Mapping[str, TradeQuote],
        holders: Mapping[str, str],
        release: Mapping[tuple[str, str], float],
    ) -> SingleColumns:
        """The candidates of a call: every robot of ``quotes`` (robot -> its standing quote, in
        call order, the robots of ``values``) buying every task of ``holders`` (task -> holder)
        that another robot of ``quotes`` holds and has a ``release`` quote for ((holder, task)
        -> its value without the task, s)."""
        robots = list(quotes)
        number = {robot: k for k, robot in enumerate(robots)}
        blocks = [self._block(robot, quotes[robot]) for robot in robots]
        size = len(self._task_number)
        holder = np.full(size, -1, dtype=np.int64)
        released = np.zeros(size, dtype=float)
        for (robot, task_id), value in release.items():
            k = self._task_number.get(task_id)
            if k is not None and holders.get(task_id) == robot and robot in number:
                holder[k] = number[robot]
                released[k] = value
        tasks = np.concatenate([b.tasks for b in blocks]) if blocks else np.zeros(0, dtype=np.int64)
        values = np.concatenate([b.values for b in blocks]) if blocks else np.zeros(0, dtype=float)
        buyers = np.repeat(np.arange(len(robots), dtype=np.int64), [len(b.tasks) for b in blocks])
        sellers = holder[tasks]
        keep = np.flatnonzero((sellers >= 0) & (sellers != buyers))
        prices = [p for b in blocks for p in b.prices]
        names = np.array(robots, dtype=object)
        numbers = (sellers[keep], released[tasks[keep]], buyers[keep], values[keep])
        labels = SingleLabels(prices, keep.tolist(), names[buyers[keep]].tolist())
        return Columns(numbers, labels)


class Lazy(Mapping[K, V]):
    """A dictionary built on first use (the quotes by key: only the plain scan reads them)."""

    def __init__(self, build: Callable[[], dict[K, V]]) -> None:
        self._build = build
        self._built: dict[K, V] | None = None

    def _get(self) -> dict[K, V]:
        if self._built is None:
            self._built = self._build()
        return self._built

    def __getitem__(self, key: K) -> V:
        return self._get()[key]

    def __iter__(self) -> Iterator[K]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())
