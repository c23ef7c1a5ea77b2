"""Run the box-push search on one of its two implementations, whatever this process has loaded.

The search uses its numpy code until the process has done enough box-push work to load numba,
then its compiled kernels (:mod:`meetpoint._compiled_locus`); which one a test gets would depend
on the tests that ran before it in the same worker.  Tests that compare the two, or check each
against the oracle, pick one here.
"""

from __future__ import annotations

import pytest

KERNELS = ("numpy", "compiled")


def use_search_kernels(monkeypatch: pytest.MonkeyPatch, which: str) -> None:
    """Make :mod:`meetpoint.search` use only its numpy code (``"numpy"``) or only its compiled
    kernels (``"compiled"``: bounds, candidates and their order, the locus minima)."""
    from meetpoint import search

    if which == "compiled":
        import meetpoint._compiled_locus as compiled

        monkeypatch.setattr(search, "_compiled_kernels", lambda: compiled)
        monkeypatch.setattr(search, "_locus_minima_kernel", lambda n: search._compiled_minima)
    elif which == "numpy":
        monkeypatch.setattr(search, "_compiled_kernels", lambda: None)
        monkeypatch.setattr(search, "_locus_minima_kernel", lambda n: search._generic_minima)
    else:
        raise ValueError(f"kernels must be one of {KERNELS}, got {which!r}")
