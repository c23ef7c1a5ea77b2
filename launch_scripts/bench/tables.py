"""The two ways every benchmark prints its table: a rich table on the terminal, and Markdown for
docs/BENCHMARKS.md."""

from __future__ import annotations

import argparse
from collections.abc import Collection, Sequence
from typing import Any, Literal


def print_table(
    headers: Sequence[str],
    rows: Sequence[Sequence[str]],
    title: str,
    *,
    left: Collection[int] = (),
    width: int = 200,
    title_justify: Literal["left", "center", "right"] = "center",
) -> None:
    """Print ``rows`` under ``headers`` as a rich table; columns whose index is in ``left`` are
    left-aligned (names, notes), the rest right-aligned (numbers)."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify=title_justify)
    for i, header in enumerate(headers):
        table.add_column(header, justify="left" if i in left else "right")
    for row in rows:
        table.add_row(*row)
    Console(width=width).print(table)


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """``rows`` under ``headers`` as a Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def add_markdown_argument(parser: argparse.ArgumentParser) -> None:
    """``--markdown``: also print the table as Markdown (:func:`print_tables`)."""
    parser.add_argument("--markdown", action="store_true", help="also print a Markdown table")


def print_tables(
    headers: Sequence[str], rows: Sequence[Sequence[str]], title: str, *, markdown: bool, **options: Any
) -> None:
    """:func:`print_table` (``options`` are its own); with ``markdown``, then a blank line and the
    same rows as a Markdown table."""
    print_table(headers, rows, title, **options)
    if markdown:
        print()
        print(markdown_table(headers, rows))
