"""Geodesic lengths between the places of one world that are asked about again and again.

A market prices every open task at every position of every robot's schedule, so it asks for the
shortest-path length between the same few hundred places (task sites, robots' starts) hundreds of
thousands of times.  :class:`SiteTable` answers each ordered pair once, and computes the answers
one *row* at a time: from one place to every other place known so far, in a few vectorised
passes instead of one :meth:`~meetpoint.world.World.path` per pair.

Every length is bit for bit ``polyline_length(world.path(a, b))``: the same visibility test of
each segment, the same sums ``direct + graph + direct`` in the same order, the same tie-break (the
first minimum in row-major order of :meth:`~meetpoint.world.World.join`'s matrix), the same node
chain and the same left-to-right sum of :func:`math.dist` over the path's segments
(:func:`meetpoint.types.polyline_length`).  A caller can therefore mix lengths from the table with
paths from the world and the two always agree.  For the same reason the table can hand out the
path itself (:meth:`SiteTable.path`): it keeps the two graph nodes where each row's path leaves
its first site and reaches its second, and the path is the world's node chain between them.

Rows are filled lazily, not whole.  Most places a market asks about once or twice (a meeting
point: the path there from each robot and on to the goal), a few hundred times (task sites,
schedule ends).  A length is computed when first asked for, together with the missing lengths
from the same place to every *hub* (a place that has missed often, :data:`HUB_MISSES`) if the
place is a hub itself: places asked about again and again get their rows in a few vectorised
passes, a one-off place costs the one entry asked for.  Each length is computed on its own
(elementwise), so which lengths share a pass never changes a bit of any of them.

Units: metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from meetpoint.errors import GeometryError
from meetpoint.types import Point
from meetpoint.world import FloatArray, Reach, World

_CHUNK = 1_000_000
"""Entries of the (targets x visible nodes) matrices per pass (bounds temporary memory)."""

HUB_MISSES = 4
"""Computed lengths a place takes part in before it becomes a hub (a meeting point takes part
in about three: from each robot, and on to the goal; a task site in hundreds)."""


class SiteTable:
    """Shortest-path lengths (m) between the free places of ``world`` it has been asked about.

    A place becomes a *site* the first time it is asked about; the table keeps its
    :meth:`~meetpoint.world.World.sight` and, per site, the lengths computed from it so far (the
    ones asked for, and from a hub those to every hub).  Past ``max_sites`` sites everything is
    forgotten (and recomputed on demand, to the same values).  Not thread-safe: one table per
    thread.
    """

    def __init__(self, world: World, max_sites: int = 4096) -> None:
        self.world = world
        self.max_sites = max_sites
        self._index: dict[Point, int] = {}
        self._sights: list[Reach] = []
        self._legs: list[FloatArray] = []
        """Per site: :func:`math.dist` from it to each node it sees (the first and last legs)."""
        self._rows: list[dict[int, float]] = []
        """Per site: target site -> length (m; inf: no path), for the targets computed so far."""
        self._via: list[dict[int, tuple[int, int]]] = []
        """Per site: target site -> the graph nodes (first, last) its path bends at; a target
        missing here with a finite length is seen directly."""
        self._misses: list[int] = []
        """Per site: computed lengths it took part in (as source or target) when asked for."""
        self._hubs: list[int] = []
        """Sites with :data:`HUB_MISSES` misses, in the order they became hubs."""
        self._not_free: set[Point] = set()
        self._edges: FloatArray | None = None

    def __len__(self) -> int:
        return len(self._sights)

    def sight(self, p: Point) -> Reach | None:
        """``world.sight(p)``, kept; ``None`` if ``p`` is not a free point."""
        if len(self._sights) >= self.max_sites:
            self._forget()
        i = self._site(p)
        return None if i is None else self._sights[i]

    def length(self, a: Point, b: Point) -> float | None:
        """``polyline_length(world.path(a, b))`` (m); ``None`` where ``world.path`` raises (ask
        it for the error)."""
        i, j = self._index.get(a), self._index.get(b)
        if i is not None and j is not None:  # both known: the common case, one dict look-up
            value = self._rows[i].get(j)
            if value is None:
                value = self._entry(i, j)
            return None if value == math.inf else value
        if len(self._sights) >= self.max_sites - 1:
            self._forget()  # now, so registering b cannot drop a's row
        i, j = self._site(a), self._site(b)
        if i is None or j is None:
            return None
        value = self._entry(i, j)
        return None if value == math.inf else value

    def path(self, a: Point, b: Point) -> list[Point] | None:
        """``world.path(a, b)``, point for point, from the row that gave :meth:`length`; ``None``
        where ``world.path`` raises (ask it for the error)."""
        if len(self._sights) >= self.max_sites - 1:
            self._forget()
        i, j = self._site(a), self._site(b)
        if i is None or j is None or self._entry(i, j) == math.inf:
            return None
        pa, pb = self._sights[i].point, self._sights[j].point
        via = self._via[i].get(j)
        if via is None:  # the same place, or in sight
            return [pa, pb]
        world = self.world
        return [pa, *[world.node_point(c) for c in world.node_chain(*via)], pb]

    def _entry(self, i: int, j: int) -> float:
        """The length (m; inf: no path) from site ``i`` to site ``j``, computed if missing (from a
        hub, with the missing lengths to every hub)."""
        row = self._rows[i]
        value = row.get(j)
        if value is not None:
            return value
        self._missed(i)
        if i != j:
            self._missed(j)
        targets = [j]
        if self._misses[i] >= HUB_MISSES:
            targets += [t for t in self._hubs if t != j and t not in row]
        lengths, via = self._lengths_from(i, targets)
        row.update(zip(targets, lengths, strict=True))
        self._via[i].update((targets[t], nodes) for t, nodes in via.items())
        return row[j]

    def _missed(self, i: int) -> None:
        self._misses[i] += 1
        if self._misses[i] == HUB_MISSES:
            self._hubs.append(i)

    # ------------------------------------------------------------------ building

    def _site(self, p: Point) -> int | None:
        i = self._index.get(p)
        if i is not None:
            return i
        if p in self._not_free:
            return None
        try:
            reach = self.world.sight(p)
        except GeometryError:
            self._not_free.add(p)
            return None
        nodes = self.world.nodes
        legs = np.array(
            [math.dist(reach.point, (float(nodes[v, 0]), float(nodes[v, 1]))) for v in reach.visible]
        )
        i = len(self._sights)
        self._index[p] = i
        self._sights.append(reach)
        self._legs.append(legs.reshape(-1))
        self._rows.append({})
        self._via.append({})
        self._misses.append(0)
        return i

    def _forget(self) -> None:
        self._index.clear()
        self._sights.clear()
        self._legs.clear()
        self._rows.clear()
        self._via.clear()
        self._misses.clear()
        self._hubs.clear()
        self._not_free.clear()

    def _edge_lengths(self) -> FloatArray:
        """:func:`math.dist` between the two ends of every graph edge (nan off the graph)."""
        if self._edges is None:
            world = self.world
            n = len(world.nodes)
            edges = np.full((n, n), np.nan)
            bi, bj, _ = world._bitangent
            for i, j in zip(bi.tolist(), bj.tolist(), strict=True):
                edges[i, j] = edges[j, i] = math.dist(world.node_point(i), world.node_point(j))
            self._edges = edges
        return self._edges

    def _lengths_from(self, i: int, targets: Sequence[int]) -> tuple[list[float], dict[int, tuple[int, int]]]:
        """Lengths from site ``i`` to each site of ``targets`` (inf where there is no path), and
        for the paths that bend, position in ``targets`` -> (first, last) graph node."""
        world = self.world
        ra = self._sights[i]
        k = len(targets)
        out = np.full(k, math.inf)
        via: dict[int, tuple[int, int]] = {}
        if k == 0:
            return [], via
        reaches = [self._sights[t] for t in targets]
        same = np.array([rb.point == ra.point for rb in reaches], dtype=bool)
        out[same] = 0.0  # polyline_length([p, p])
        other = np.flatnonzero(~same)
        if len(other):
            ends = np.array([reaches[t].point for t in other], dtype=np.float64).reshape(-1, 2)
            starts = np.repeat(np.array([ra.point]), len(other), axis=0)
            on_edge = np.array([ra.on_boundary or reaches[t].on_boundary for t in other], dtype=bool)
            seen = np.zeros(len(other), dtype=bool)
            if on_edge.any():
                seen[on_edge] = world._segments_free_exact(starts[on_edge], ends[on_edge])
            if (~on_edge).any():
                seen[~on_edge] = world._segments_free_each(starts[~on_edge], ends[~on_edge])
            for t in other[seen].tolist():
                out[t] = math.dist(ra.point, reaches[t].point)
            hidden = [t for t in other[~seen].tolist() if len(reaches[t].visible)]
            if hidden and len(ra.visible):
                lengths, nodes = self._joined(i, [targets[t] for t in hidden])
                out[hidden] = lengths
                via = {hidden[h]: uw for h, uw in nodes.items()}
        return [float(v) for v in out.tolist()], via

    def _joined(self, i: int, targets: list[int]) -> tuple[FloatArray, dict[int, tuple[int, int]]]:
        """Lengths of :meth:`World.join` paths from site ``i`` to each of ``targets`` (sites that
        do not see it directly and see at least one node), and for each joined one (position in
        ``targets``) the graph nodes its path leaves ``i`` at and reaches the target from.

        ``join`` takes the first minimum, in row-major order, of ``T[u, w] = (direct_a[u] +
        dist[u, w]) + direct_b[w]`` over the nodes ``u`` site ``i`` sees and ``w`` the target
        sees.  Rounding is monotone, so ``min_u T[u, w] = (min_u (direct_a[u] + dist[u, w])) +
        direct_b[w]``: one minimum over the nodes serves every target, and only the columns that
        reach the overall minimum (usually one) are searched for the first ``u``.
        """
        world = self.world
        ra, first = self._sights[i], self._legs[i]
        from_a = ra.direct[:, None] + world._dist[ra.visible]  # (seen by a, every node)
        through = from_a.min(axis=0)
        out = np.full(len(targets), math.inf)
        via: dict[int, tuple[int, int]] = {}
        width = max(len(self._sights[t].visible) for t in targets)
        step = max(1, _CHUNK // width)
        for lo in range(0, len(targets), step):
            chunk = targets[lo : lo + step]
            c = len(chunk)
            seen = np.zeros((c, width), dtype=np.intp)
            direct = np.full((c, width), math.inf)  # padding never wins: inf
            last = np.zeros((c, width))
            for row, t in enumerate(chunk):
                rb = self._sights[t]
                m = len(rb.visible)
                seen[row, :m] = rb.visible
                direct[row, :m] = rb.direct
                last[row, :m] = self._legs[t]
            column_min = through[seen] + direct  # min over u of T[u, w], per target and w
            best = column_min.min(axis=1)
            ok = np.isfinite(best)
            tb, tw = np.nonzero((column_min == best[:, None]) & ok[:, None])  # sorted by target
            if len(tb) == 0:
                continue
            t_col = from_a[:, seen[tb, tw]] + direct[tb, tw][None, :]  # T[:, w] of those columns
            u_first = np.argmax(t_col == best[tb][None, :], axis=0)
            key = u_first * width + tw  # row-major rank of each column's first minimum
            starts = np.flatnonzero(np.r_[True, tb[1:] != tb[:-1]])
            rows = tb[starts]
            u_pos, w_pos = np.divmod(np.minimum.reduceat(key, starts), width)
            u_node, w_node = ra.visible[u_pos], seen[rows, w_pos]
            lengths = self._chain_lengths(u_node, w_node, first[u_pos], last[rows, w_pos])
            out[lo + rows] = lengths
            for r, u, w in zip((lo + rows).tolist(), u_node.tolist(), w_node.tolist(), strict=True):
                via[r] = (u, w)
        return out, via

    def _chain_lengths(
        self,
        u: npt.NDArray[np.intp],
        w: npt.NDArray[np.intp],
        first: FloatArray,
        last: FloatArray,
    ) -> FloatArray:
        """``first + (edges along the graph path u -> w, in order) + last`` for each pair, summed
        left to right (:func:`meetpoint.types.polyline_length` of ``a, u, ..., w, b``)."""
        pred = self.world._pred
        edges = self._edge_lengths()
        # walk back from w to u (World.node_chain), one step for every pair at a time
        back = [w.copy()]
        cur = w.copy()
        active = cur != u
        while active.any():
            step = pred[u[active], cur[active]]
            if (step < 0).any():  # pragma: no cover - finite distances have a chain
                raise AssertionError("a finite graph distance without a node chain")
            cur = cur.copy()
            cur[active] = step
            back.append(cur)
            active = cur != u
        chain = np.stack(back)  # chain[s] = the node s steps back from w (u once reached)
        nodes = np.argmax(chain == u[None, :], axis=0) + 1  # nodes on each chain, u and w included
        total = first.copy()
        cols = np.arange(len(u))
        for f in range(int(nodes.max()) - 1):  # the f-th edge from u
            on = np.flatnonzero(f < nodes - 1)
            here = chain[nodes[on] - 1 - f, cols[on]]
            there = chain[nodes[on] - 2 - f, cols[on]]
            total[on] = total[on] + edges[here, there]
        return total + last
