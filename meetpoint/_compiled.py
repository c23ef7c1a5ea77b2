"""The compiled (numba) segment-visibility kernel; see :mod:`meetpoint._kernels` for the contract.

Imported only for large jobs, so processes that never need it never load numba.  One function
with an explicit signature and the helpers written inline: it compiles at import, ~15 % faster than
three separately compiled functions (and loads one cache entry, not three).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit

from meetpoint._kernels import BLOCKED, DEGENERATE, FREE


@njit(
    "int8[:](float64[:, :], float64[:, :], float64[:, :], float64)",
    cache=True,
    nogil=True,
    error_model="numpy",
    boundscheck=False,
)
def segment_status_compiled(  # pragma: no cover - compiled
    starts: npt.NDArray[np.float64],
    ends: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    tol: float,
) -> npt.NDArray[np.int8]:
    """FREE, BLOCKED or DEGENERATE for each segment starts[i] -> ends[i] against ``edges`` (E, 4).

    ``tol`` is an absolute length (m): orientations within ``tol * length`` count as collinear.
    """
    n = starts.shape[0]
    m = edges.shape[0]
    out = np.zeros(n, dtype=np.int8)
    for i in range(n):
        px, py = starts[i, 0], starts[i, 1]
        qx, qy = ends[i, 0], ends[i, 1]
        sminx, smaxx = min(px, qx) - tol, max(px, qx) + tol
        sminy, smaxy = min(py, qy) - tol, max(py, qy) + tol
        slen2 = (qx - px) ** 2 + (qy - py) ** 2
        slen = np.sqrt(slen2)
        ms = tol / slen  # parameter margin of "strictly inside" (inf for a point: never inside)
        status = FREE
        for j in range(m):
            cx, cy, dx, dy = edges[j, 0], edges[j, 1], edges[j, 2], edges[j, 3]
            if max(cx, dx) < sminx or min(cx, dx) > smaxx:
                continue
            if max(cy, dy) < sminy or min(cy, dy) > smaxy:
                continue
            elen2 = (dx - cx) ** 2 + (dy - cy) ** 2
            elen = np.sqrt(elen2)
            me = tol / elen
            # orientations: twice the signed area of (edge, segment end), (segment, edge end)
            o1 = (dx - cx) * (py - cy) - (dy - cy) * (px - cx)
            o2 = (dx - cx) * (qy - cy) - (dy - cy) * (qx - cx)
            o3 = (qx - px) * (cy - py) - (qy - py) * (cx - px)
            o4 = (qx - px) * (dy - py) - (qy - py) * (dx - px)
            te = tol * elen
            ts = tol * slen
            if ((o1 > te and o2 < -te) or (o1 < -te and o2 > te)) and (
                (o3 > ts and o4 < -ts) or (o3 < -ts and o4 > ts)
            ):
                status = BLOCKED
                break
            if status == DEGENERATE:
                continue
            # an edge end touching the open segment, or a segment end touching the open edge
            if abs(o3) <= ts and slen2 > 0.0:
                t = ((cx - px) * (qx - px) + (cy - py) * (qy - py)) / slen2
                if ms < t < 1.0 - ms:
                    status = DEGENERATE
                    continue
            if abs(o4) <= ts and slen2 > 0.0:
                t = ((dx - px) * (qx - px) + (dy - py) * (qy - py)) / slen2
                if ms < t < 1.0 - ms:
                    status = DEGENERATE
                    continue
            if abs(o1) <= te and elen2 > 0.0:
                t = ((px - cx) * (dx - cx) + (py - cy) * (dy - cy)) / elen2
                if me < t < 1.0 - me:
                    status = DEGENERATE
                    continue
            if abs(o2) <= te and elen2 > 0.0:
                t = ((qx - cx) * (dx - cx) + (qy - cy) * (dy - cy)) / elen2
                if me < t < 1.0 - me:
                    status = DEGENERATE
                    continue
        out[i] = status
    return out
