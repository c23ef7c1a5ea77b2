"""What the ahead-of-time kernel module exports: thin wrappers of the compiled kernels.

Imported only by :func:`meetpoint._ahead.build` (it imports numba).  Each wrapper calls one
kernel of :mod:`meetpoint._compiled` or :mod:`meetpoint._compiled_locus` with the argument types
the box-push search and the visibility kernel pass it (the signatures below are those of the
kernels' just-in-time overloads in a market run): the kernel itself is compiled with its own
options (``error_model="numpy"``, no bounds checks) and linked in, so the module computes what
the just-in-time kernels compute, the same bits (``tests/meetpoint/test_ahead_kernels.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from meetpoint._ahead import KERNELS
from meetpoint._compiled import segment_status_compiled
from meetpoint._compiled_locus import (
    first_seeing,
    live_candidates_compiled,
    pair_bounds_compiled,
    triple_bounds_compiled,
    triple_candidates_compiled,
)

F = npt.NDArray[np.float64]
I = npt.NDArray[np.int64]  # noqa: E741 - the kernels' integer arrays

_F1, _F2, _F3, _I1 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "int64[::1]"
_TYPES = {
    "f": "float64",
    "i": "int64",
    "b": "boolean",
    "f1": _F1,
    "f2": _F2,
    "i1": _I1,
    "f2a": "float64[:, :]",
}


def segment_status(starts: F, ends: F, edges: F, tol: float) -> Any:
    return segment_status_compiled(starts, ends, edges, tol)


def first_seeing_(points: F, node_a: F, node_b: F, node_g: F, edges: F, tol: float, start: int) -> Any:
    return first_seeing(points, node_a, node_b, node_g, edges, tol, start)


def live_candidates(values: F, rank: I, cap: float, best_v: float, best_i: int, has_best: bool) -> Any:
    return live_candidates_compiled(values, rank, cap, best_v, best_i, has_best)


def pair_bounds(ap: F, at: F, bp: F, bt: F, ga: F, gb: F, ka: float, kb: float, kj: float, cap: float) -> Any:
    return pair_bounds_compiled(ap, at, bp, bt, ga, gb, ka, kb, kj, cap)


def triple_bounds(
    ia: I, ib: I, pair_lb: F, ap: F, at: F, bp: F, bt: F, gp: F, gt: F, ga: F, gb: F,
    ka: float, kb: float, kj: float, cap: float, rounding: float,
) -> Any:  # fmt: skip
    return triple_bounds_compiled(ia, ib, pair_lb, ap, at, bp, bt, gp, gt, ga, gb, ka, kb, kj, cap, rounding)


def triple_candidates(
    a: F, alpha: F, b: F, beta: F, g: F, gamma: F, ka: float, kb: float, kj: float, cap: float,
    steps: F, golden: float, golden_steps: int,
) -> Any:  # fmt: skip
    return triple_candidates_compiled(
        a, alpha, b, beta, g, gamma, ka, kb, kj, cap, steps, golden, golden_steps
    )


RETURNS = {
    "segment_status_compiled": "int8[:]",
    "first_seeing": "Tuple((int64, boolean))",
    "live_candidates_compiled": f"Tuple(({_I1}, {_F1}, {_I1}))",
    "pair_bounds_compiled": _F2,
    "triple_bounds_compiled": f"Tuple(({_I1}, {_F1}))",
    "triple_candidates_compiled": f"Tuple(({_F2}, {_F3}))",
}
"""Each exported kernel's return type (numba's name for it)."""
WRAPPERS: dict[str, Callable[..., Any]] = {
    "segment_status_compiled": segment_status,
    "first_seeing": first_seeing_,
    "live_candidates_compiled": live_candidates,
    "pair_bounds_compiled": pair_bounds,
    "triple_bounds_compiled": triple_bounds,
    "triple_candidates_compiled": triple_candidates,
}


def exports() -> dict[str, tuple[Callable[..., Any], str]]:
    """Exported name -> (wrapper, numba signature), from :data:`meetpoint._ahead.KERNELS`."""
    return {
        name: (WRAPPERS[name], f"{RETURNS[name]}({', '.join(_TYPES[kind] for kind in kinds)})")
        for name, kinds in KERNELS.items()
    }
