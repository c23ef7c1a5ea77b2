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
passes, a one-off place costs the one entry asked for.  A caller that knows which places it will
ask about again and again (a market's task sites) says so with :meth:`SiteTable.expect`: they are
hubs at once.  Whenever a hub misses, every length missing between two hubs is computed in the
same pass (new hubs' rows and the old hubs' lengths to them): a market whose places are expected
fills its table in a handful of passes.  Each length is computed on its own (elementwise), so
which lengths share a pass never changes a bit of any of them.

Units: metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from meetpoint._kernels import load_ahead
from meetpoint.errors import GeometryError
from meetpoint.types import Point
from meetpoint.world import FloatArray, Reach, World

_CHUNK = 1_000_000
"""Entries of the (targets x visible nodes) matrices per pass (bounds temporary memory)."""

_BUY_COMPILED_AT = 20_000
"""Lengths in one pass from which the compiled visibility kernel is taken if a build of it is
there (:func:`meetpoint._kernels.load_ahead`, a few ms): a market's first fill of its sites
(500 task sites: 250,000 segments) runs ~6x faster on it than on numpy, to the same answers."""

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
        """Sites with :data:`HUB_MISSES` misses (or expected), in the order they became hubs."""
        self._filled = 0
        """Hubs (a prefix of ``_hubs``) between every two of which every length is computed."""
        self._through: list[FloatArray | None] = []
        """Per site, once needed: the least ``direct + graph`` length from it to each graph node
        through a node it sees (inf where it sees none)."""
        self._not_free: set[Point] = set()
        self._edges: FloatArray | None = None
        self._nodes: list[Point] | None = None

    def __len__(self) -> int:
        return len(self._sights)

    def sight(self, p: Point) -> Reach | None:
        """``world.sight(p)``, kept; ``None`` if ``p`` is not a free point."""
        if len(self._sights) >= self.max_sites:
            self._forget()
        i = self._site(p)
        return None if i is None else self._sights[i]

    def expect(self, places: Sequence[Point]) -> None:
        """Make ``places`` hubs now (free ones; others are ignored, as is any past ``max_sites``):
        the caller will ask about them again and again, so their lengths to every other hub are
        computed together, at the next miss of a hub, instead of one by one as they come."""
        sighted = self._sight_new(places)
        for p in places:
            if len(self._sights) >= self.max_sites - 1 and p not in self._index:
                return  # a hint only: a full table takes no new places
            i = self._site(p, sighted)
            if i is not None and self._misses[i] < HUB_MISSES:
                self._misses[i] = HUB_MISSES
                self._hubs.append(i)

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
        hub, with every length missing between two hubs)."""
        row = self._rows[i]
        value = row.get(j)
        if value is not None:
            return value
        self._missed(i)
        if i != j:
            self._missed(j)
        pairs = [(i, j)]
        if self._misses[i] >= HUB_MISSES:
            pairs += [pq for pq in self._missing_between_hubs() if pq != (i, j)]
        sources, targets = [p for p, _ in pairs], [q for _, q in pairs]
        lengths, via = self._lengths(sources, targets)
        for (p, q), value in zip(pairs, lengths, strict=True):
            self._rows[p][q] = value
        for k, nodes in via.items():
            self._via[sources[k]][targets[k]] = nodes
        return row[j]

    def _missing_between_hubs(self) -> list[tuple[int, int]]:
        """Every (hub, hub) pair whose length is not computed yet: the rows of the hubs added
        since the last fill, and the older hubs' lengths to them."""
        hubs, filled = self._hubs, self._filled
        self._filled = len(hubs)
        rows = self._rows
        missing = [(n, h) for n in hubs[filled:] for h in hubs if h not in rows[n]]
        missing += [(h, n) for h in hubs[:filled] for n in hubs[filled:] if n not in rows[h]]
        return missing

    def _missed(self, i: int) -> None:
        self._misses[i] += 1
        if self._misses[i] == HUB_MISSES:
            self._hubs.append(i)

    # ------------------------------------------------------------------ building

    def _sight_new(self, places: Sequence[Point]) -> dict[Point, Reach | None]:
        """:meth:`~meetpoint.world.World.sight` of the places not known yet (``None``: not free),
        asked of the world in one batch (:meth:`~meetpoint.world.World.sights`: the same answers),
        at most as many as the table has room for."""
        room = self.max_sites - 1 - len(self._sights)
        new = list(dict.fromkeys(p for p in places if p not in self._index and p not in self._not_free))
        new = new[: max(room, 0)]
        if len(new) < 2:
            return {}  # one place: the plain path costs the same
        return dict(zip(new, self.world.sights(new), strict=True))

    def _site(self, p: Point, sighted: dict[Point, Reach | None] | None = None) -> int | None:
        """The index of site ``p``, registered now if new (its sight from ``sighted`` if there,
        else asked of the world); ``None`` if ``p`` is not a free point."""
        i = self._index.get(p)
        if i is not None:
            return i
        if p in self._not_free:
            return None
        if sighted is not None and p in sighted:
            found = sighted[p]
        else:
            try:
                found = self.world.sight(p)
            except GeometryError:
                found = None
        if found is None:
            self._not_free.add(p)
            return None
        reach = found
        nodes = self._node_points()
        legs = np.array([math.dist(reach.point, nodes[v]) for v in reach.visible.tolist()])
        i = len(self._sights)
        self._index[p] = i
        self._sights.append(reach)
        self._legs.append(legs.reshape(-1))
        self._rows.append({})
        self._via.append({})
        self._misses.append(0)
        self._through.append(None)
        return i

    def _node_points(self) -> list[Point]:
        """The world's graph nodes as float pairs (what ``float(nodes[v, 0])`` gives)."""
        if self._nodes is None:
            self._nodes = [(float(x), float(y)) for x, y in self.world.nodes.tolist()]
        return self._nodes

    def _forget(self) -> None:
        self._index.clear()
        self._sights.clear()
        self._legs.clear()
        self._rows.clear()
        self._via.clear()
        self._misses.clear()
        self._hubs.clear()
        self._filled = 0
        self._through.clear()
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

    def _lengths(
        self, sources: Sequence[int], targets: Sequence[int]
    ) -> tuple[list[float], dict[int, tuple[int, int]]]:
        """Lengths from each site of ``sources`` to the site of ``targets`` at the same position
        (inf where there is no path), and for the paths that bend, position -> (first, last)
        graph node.  Each pair on its own: the same operations as one ``world.path`` each."""
        world = self.world
        k = len(sources)
        out = np.full(k, math.inf)
        via: dict[int, tuple[int, int]] = {}
        if k == 0:
            return [], via
        sights = self._sights
        a_points = [sights[i].point for i in sources]
        b_points = [sights[t].point for t in targets]
        # per site once, then per pair by index: its point's coordinates (equal points: equal
        # coordinates, as tuple equality compares them) and whether it lies on the boundary
        involved = sorted(set(sources) | set(targets))
        row_of = np.zeros(len(sights), dtype=np.intp)
        row_of[involved] = np.arange(len(involved))
        coords = np.array([sights[i].point for i in involved], dtype=np.float64).reshape(-1, 2)
        boundary = np.array([sights[i].on_boundary for i in involved], dtype=bool)
        src, dst = row_of[np.asarray(sources, dtype=np.intp)], row_of[np.asarray(targets, dtype=np.intp)]
        same = (coords[src, 0] == coords[dst, 0]) & (coords[src, 1] == coords[dst, 1])
        out[same] = 0.0  # polyline_length([p, p])
        other = np.flatnonzero(~same)
        if len(other):
            if k >= _BUY_COMPILED_AT:
                load_ahead()  # a build of the compiled kernels, if there is one (same answers)
            starts, ends = coords[src[other]], coords[dst[other]]
            on_edge = boundary[src[other]] | boundary[dst[other]]
            seen = np.zeros(len(other), dtype=bool)
            if on_edge.any():
                seen[on_edge] = world._segments_free_exact(starts[on_edge], ends[on_edge])
            if (~on_edge).any():
                seen[~on_edge] = world._segments_free_each(starts[~on_edge], ends[~on_edge])
            direct = other[seen].tolist()
            out[direct] = [math.dist(a_points[p], b_points[p]) for p in direct]
            hidden = [
                p
                for p in other[~seen].tolist()
                if len(sights[sources[p]].visible) and len(sights[targets[p]].visible)
            ]
            if hidden:
                lengths, nodes = self._joined([sources[p] for p in hidden], [targets[p] for p in hidden])
                out[hidden] = lengths
                via = {hidden[h]: uw for h, uw in nodes.items()}
        return out.tolist(), via

    def _through_of(self, i: int) -> FloatArray:
        """``min_u (direct[u] + dist[u, w])`` over the nodes ``u`` site ``i`` sees, per node ``w``."""
        through = self._through[i]
        if through is None:
            reach = self._sights[i]
            if len(reach.visible):
                through = (reach.direct[:, None] + self.world._dist[reach.visible]).min(axis=0)
            else:
                through = np.full(len(self.world.nodes), math.inf)
            self._through[i] = through
        return through

    def _joined(
        self, sources: list[int], targets: list[int]
    ) -> tuple[FloatArray, dict[int, tuple[int, int]]]:
        """Lengths of :meth:`World.join` paths from each site of ``sources`` to the site of
        ``targets`` at the same position (pairs that do not see each other directly, both seeing
        at least one node), and for each joined pair (position) the graph nodes its path leaves
        the source at and reaches the target from.

        ``join`` takes the first minimum, in row-major order, of ``T[u, w] = (direct_a[u] +
        dist[u, w]) + direct_b[w]`` over the nodes ``u`` the source sees and ``w`` the target
        sees.  Rounding is monotone, so ``min_u T[u, w] = (min_u (direct_a[u] + dist[u, w])) +
        direct_b[w]``: one minimum over the nodes per source serves every target, and only the
        columns that reach the pair's minimum (usually one) are searched for the first ``u``.
        """
        world = self.world
        sites = sorted(set(sources) | set(targets))
        local = {s: r for r, s in enumerate(sites)}
        width = max(len(self._sights[s].visible) for s in sites)
        # per site involved, padded to ``width``: nodes seen, straight lengths to them (inf:
        # padding, never a minimum), math.dist legs; and its least lengths through them
        seen_by = np.zeros((len(sites), width), dtype=np.intp)
        direct_of = np.full((len(sites), width), math.inf)
        legs_of = np.zeros((len(sites), width))
        through = np.full((len(sites), len(world.nodes)), math.inf)
        from_sites = set(sources)
        for r, s in enumerate(sites):
            reach = self._sights[s]
            m = len(reach.visible)
            seen_by[r, :m] = reach.visible
            direct_of[r, :m] = reach.direct
            legs_of[r, :m] = self._legs[s]
            if s in from_sites:
                through[r] = self._through_of(s)
        src = np.array([local[s] for s in sources], dtype=np.intp)
        dst = np.array([local[t] for t in targets], dtype=np.intp)
        out = np.full(len(targets), math.inf)
        via: dict[int, tuple[int, int]] = {}
        step = max(1, _CHUNK // width)
        for lo in range(0, len(targets), step):
            a, b = src[lo : lo + step], dst[lo : lo + step]
            seen, direct = seen_by[b], direct_of[b]
            column_min = through[a[:, None], seen] + direct  # min over u of T[u, w], per pair and w
            best = column_min.min(axis=1)
            ok = np.isfinite(best)
            tb, tw = np.nonzero((column_min == best[:, None]) & ok[:, None])  # sorted by pair
            if len(tb) == 0:
                continue
            at = a[tb]  # T[:, w] of those columns, u along the rows of the source's nodes
            t_col = (direct_of[at] + world._dist[seen_by[at], seen[tb, tw][:, None]]) + direct[tb, tw][
                :, None
            ]
            u_first = np.argmax(t_col == best[tb][:, None], axis=1)
            key = u_first * width + tw  # row-major rank of each column's first minimum
            starts = np.flatnonzero(np.r_[True, tb[1:] != tb[:-1]])
            rows = tb[starts]
            u_pos, w_pos = np.divmod(np.minimum.reduceat(key, starts), width)
            u_node, w_node = seen_by[a[rows], u_pos], seen[rows, w_pos]
            lengths = self._chain_lengths(u_node, w_node, legs_of[a[rows], u_pos], legs_of[b[rows], w_pos])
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
