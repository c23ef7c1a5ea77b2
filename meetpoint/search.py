"""Section IV: the global time-optimal meeting over pairs of visibility-graph nodes.

Every meeting point m is reached by each mover along a shortest path whose last graph node
(or the mover's own start) sees m.  For a box push the objective (ERRATA) is

    F(m) = max(T_A(m), T_B(m)) + D(m, goal) / k_joint,     T_X(m) = s_X + D(p_X, m) / k_X,

and with last nodes n_a, n_b and first node n_g on the way to the goal it reads

    f(m) = max(tau_a + |m - n_a|/k_a, tau_b + |m - n_b|/k_b) + (gamma_g + |m - n_g|)/k_joint,

where tau are arrival times at the nodes and gamma_g = D(n_g, goal).  f is convex in m and
F(m) = min over node triples visible from m of f(m), so the optimum m* is either a graph node
(one robot waiting there: the box's start, the helper's start, the goal, a corner) or the
unconstrained minimum of the f of its own triple, which lies on the Theorem 2 locus of
(n_a, n_b) with ``dt = tau_b - tau_a`` (points off the locus reduce to a node, because there one
robot waits and the other's cost is linear along its path).  A candidate point is *feasible*
when it is free and sees its triple's nodes; its f value is then a finish time the robots can
really achieve, and the smallest feasible candidate value is F(m*).

Lower bounds, one per node pair (n_a, n_b), each admissible (never above any candidate value of
the pair, so pruning never loses the optimum):

1. ``T_meet = max(tau_a, tau_b, (|n_a n_b| + k_a tau_a + k_b tau_b)/(k_a + k_b))``: the earliest
   time the two can be together at all when each starts from its node at its arrival time
   (ERRATA's closed form in the free plane; obstacles only lengthen paths).  The finish is at
   least the meeting time.
2. ``tau_a + D(n_a, goal)/max(k_a, k_joint)``: the box must still cover the geodesic from n_a to the
   goal (triangle inequality through m, which sees n_a), at no more than max(k_a, k_joint).
3. The same for the helper from n_b (it must reach the goal with the box).

The first incumbent is the best of pushing alone and of meeting at a graph node (all nodes, the
two starts and the goal, evaluated exactly from the single-source distances).  The bounded search
expands pairs in increasing lower bound and stops when the next bound cannot beat the incumbent;
the exhaustive search evaluates every pair.  Both score each pair with the same function, so they
return the same optimum.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from types import ModuleType

import numpy as np
import numpy.typing as npt

from meetpoint._kernels import compiled_loaded, load_ahead
from meetpoint._numeric import GOLDEN, locus_points, windows
from meetpoint.limits import ROUNDING_TOL
from meetpoint.types import Point
from meetpoint.world import World

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

SAMPLES = 48
"""Locus samples per branch before golden-section refinement."""
GOLDEN_STEPS = 48
"""Golden-section iterations: the bracket shrinks to 0.618^48 ~ 1e-10 of a sample step (the
value, quadratic near a smooth minimum, to ~1e-20 relative)."""
_BATCH_POINTS = 400_000


@dataclass(frozen=True, slots=True)
class Side:
    """One mover's view of the graph: candidate 'last nodes' and arrival times there.

    ``points[0]`` is the mover's own start; ``labels`` are node indices (-1 for the start).
    """

    points: FloatArray
    times: FloatArray
    labels: IntArray


@dataclass(slots=True)
class SearchResult:
    value: float
    point: Point | None
    pairs_total: int
    pairs_evaluated: int
    seconds: float
    evaluated: list[tuple[int, int]] = field(default_factory=list)


def make_side(start: Point, start_time: float, to_node: FloatArray, speed: float, nodes: FloatArray) -> Side:
    finite = np.flatnonzero(np.isfinite(to_node))
    pts = np.vstack([np.array([start]), nodes[finite]]) if len(finite) else np.array([start])
    times = np.concatenate([[start_time], start_time + to_node[finite] / speed])
    labels = np.concatenate([[-1], finite]).astype(np.intp)
    return Side(pts.astype(np.float64), times.astype(np.float64), labels)


def _triple_candidates(
    a: FloatArray,
    alpha: FloatArray,
    b: FloatArray,
    beta: FloatArray,
    g: FloatArray,
    gamma: FloatArray,
    ka: float,
    kb: float,
    kj: float,
    cap: float,
) -> tuple[FloatArray, FloatArray]:
    """For each triple, the locus minima of f on both branches: values (T, 2), points (T, 2, 2).

    Unusable branches get value inf.  Only meeting times below ``cap`` matter (f >= meet time).
    Once this process uses the compiled locus kernel, the whole job is compiled
    (:func:`meetpoint._compiled_locus.triple_candidates_compiled`, the same bits).
    """
    n = len(a)
    if n == 0:
        return np.full((n, 2), np.inf), np.zeros((n, 2, 2))
    minima = _locus_minima_kernel(n)
    if minima is _compiled_minima:
        load_compiled_search()
        kernel: Callable[..., tuple[FloatArray, FloatArray]] = _loaded_kernels().triple_candidates_compiled
        arrays = (np.ascontiguousarray(x, dtype=np.float64) for x in (a, alpha, b, beta, g, gamma))
        return kernel(*arrays, ka, kb, kj, float(cap), _STEPS, float(GOLDEN), GOLDEN_STEPS)
    values = np.full((n, 2), np.inf)
    points = np.zeros((n, 2, 2))
    diff = b - a
    d = np.hypot(diff[:, 0], diff[:, 1])
    dt = beta - alpha
    lo, hi, ok = windows(d, ka, kb, dt)
    hi = np.minimum(hi, cap - alpha)
    ok &= lo <= hi
    # coincident nodes (up to rounding of their coordinates) take the concentric branch below
    generic = ok & (d > 1e-12 * np.maximum(np.abs(a).max(axis=1), np.abs(b).max(axis=1)))
    idx = np.flatnonzero(generic)
    if len(idx):
        values[idx], points[idx] = minima(
            a[idx], alpha[idx], b[idx], g[idx], gamma[idx], dt[idx], lo[idx], hi[idx], ka, kb, kj
        )
    # coincident nodes: the circles are concentric and meet on the radius where both arrive
    same = np.flatnonzero(ok & ~generic & (abs(1 / ka - 1 / kb) > 0))
    if len(same):
        r = (beta[same] - alpha[same]) / (1 / ka - 1 / kb)
        good = r >= 0
        t = alpha[same] + np.maximum(r, 0) / ka
        toward = g[same] - a[same]
        dist = np.hypot(toward[:, 0], toward[:, 1])
        unit = np.where(dist[:, None] > 0, toward / np.where(dist > 0, dist, 1)[:, None], [1.0, 0.0])
        m = a[same] + unit * np.maximum(r, 0)[:, None]
        v = t + (gamma[same] + np.hypot(*(m - g[same]).T)) / kj
        values[same, 0] = np.where(good, v, np.inf)
        points[same, 0] = m
    return values, points


def _generic_minima(
    a: FloatArray,
    alpha: FloatArray,
    b: FloatArray,
    g: FloatArray,
    gamma: FloatArray,
    dt: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    ka: float,
    kb: float,
    kj: float,
) -> tuple[FloatArray, FloatArray]:
    """The locus minima of f on both branches of triples with a usable window ``[lo, hi]`` (s,
    in the box's clock from its node) and distinct nodes: values (T, 2), points (T, 2, 2).

    Sampled at :data:`SAMPLES` times, then refined by golden-section search around the best
    sample; the sampled best, the refined time and both window ends compete.  The numpy version;
    :mod:`meetpoint._compiled_locus` computes the same bits one triple at a time.
    """
    n = len(a)
    # axes: (triple, branch, sample); branch 0 is the upper side of n_a -> n_b, 1 the lower
    side = np.array([1.0, -1.0])[None, :, None]
    ai, bi, gi = (x[:, None, None, :] for x in (a, b, g))
    al, ga, dti = (x[:, None, None] for x in (alpha, gamma, dt))
    lo_i, h = lo[:, None, None], hi[:, None, None]

    def phi(ss: FloatArray) -> FloatArray:
        m = locus_points(ai, bi, ka, kb, dti, ss, side)
        return np.asarray(al + ss + (ga + np.hypot(*np.moveaxis(m - gi, -1, 0))) / kj)

    steps = np.linspace(0.0, 1.0, SAMPLES)[None, None, :]
    samples = lo_i + (h - lo_i) * steps  # (T, 1, S): the same times on both branches
    vals = phi(np.broadcast_to(samples, (n, 2, SAMPLES)))
    best = np.argmin(vals, axis=2)[..., None]
    centre = np.take_along_axis(np.broadcast_to(samples, vals.shape), best, axis=2)
    width = (h - lo_i) / (SAMPLES - 1)
    x0 = np.maximum(lo_i, centre - width)
    x1 = np.minimum(h, centre + width)
    # golden-section search on [x0, x1], both probes of both branches in one evaluation
    for _ in range(GOLDEN_STEPS):
        c = x1 - GOLDEN * (x1 - x0)
        e = x0 + GOLDEN * (x1 - x0)
        fc, fe = np.split(phi(np.concatenate([c, e], axis=2)), 2, axis=2)
        left = fc < fe
        x1 = np.where(left, e, x1)
        x0 = np.where(left, x0, c)
    # the sampled best, the refined point and both window ends compete
    ends = np.broadcast_to(np.concatenate([lo_i, h], axis=2), (n, 2, 2))
    cand_s = np.concatenate([centre, (x0 + x1) / 2.0, ends], axis=2)
    cand_v = phi(cand_s)
    pick = np.argmin(cand_v, axis=2)[..., None]
    s_best = np.take_along_axis(cand_s, pick, axis=2)
    values = np.take_along_axis(cand_v, pick, axis=2)[..., 0]
    points = locus_points(ai, bi, ka, kb, dti, s_best, side)[:, :, 0, :]
    return values, points


COMPILED_ABOVE = 0.6
"""Estimated seconds of numpy locus-kernel work in one process after which the compiled kernel
is loaded (rent-or-buy, as :data:`meetpoint._kernels.COMPILED_ABOVE`: loading numba costs about
as much).  A process answering a few box pushes never loads it; one pricing box pushes all day
does after about a second of this work.  Only without a build of the kernels ahead of time
(:mod:`meetpoint._ahead`): a build loads in a few ms, and a process uses it from the start."""
_NUMPY_CALL_S = 5e-3
"""Measured cost of one numpy kernel call (~150 array passes of Python overhead), s."""
_NUMPY_TRIPLE_S = 2.7e-5
"""Measured cost of one triple (both branches, ~300 locus evaluations) in the numpy kernel, s."""
_numpy_seconds = 0.0  # estimated numpy kernel work so far in this process (racy: an estimate)


def _locus_minima_kernel(triples: int) -> Callable[..., tuple[FloatArray, FloatArray]]:
    """The kernel for a job of ``triples``: the compiled one if there is a build of it ahead of
    time, else once this process has paid for loading numba."""
    global _numpy_seconds
    # a build ahead of time, or numba already loaded (by the visibility kernel's own
    # rent-or-buy): what is left of the load is small
    if _compiled_kernels() is not None or compiled_loaded() or _numpy_seconds > COMPILED_ABOVE:
        return _compiled_minima
    _numpy_seconds += _NUMPY_CALL_S + _NUMPY_TRIPLE_S * triples
    return _generic_minima


@cache
def load_compiled_search() -> None:
    """Switch this process's box-push search to the compiled kernels now (buy, not rent).

    Loads the kernels built ahead of time (:mod:`meetpoint._ahead`; a few ms, no numba) if
    there is a build for this code, else imports numba and :mod:`meetpoint._compiled_locus`:
    from the next box push on, every bound, candidate and locus minimum is computed by the
    compiled kernels (the same bits as numpy), without the ~0.6 s of numpy work
    :data:`COMPILED_ABOVE` first lets a process spend.  Without a build, costs ~0.6 s of CPU
    here and ~0.1 s more at the first box push (the kernels loaded from numba's cache), or 6-7
    s once after installation, when numba compiles them.  For a caller that knows it will ask
    many box-push questions (the decision is the caller's); everyone else is served by the
    rent-or-buy rule, which a build makes moot (a process uses a build from its first box push).
    """
    if load_ahead() is None:
        import meetpoint._compiled_locus  # noqa: F401 - the import is the switch


def compiled_search_loaded() -> bool:
    """Whether this process's box-push search runs on the compiled kernels: the build ahead of
    time (loaded now if there is one, as the search's next question would) or numba's."""
    return _compiled_kernels() is not None


def _loaded_kernels() -> ModuleType:
    """:func:`_compiled_kernels` once :func:`load_compiled_search` has run."""
    compiled = _compiled_kernels()
    assert compiled is not None, "load_compiled_search() first"
    return compiled


def _compiled_minima(*triples_and_speeds: FloatArray | float) -> tuple[FloatArray, FloatArray]:
    """:func:`_generic_minima` (the same arguments) through :mod:`meetpoint._compiled_locus`:
    the same bits."""
    from meetpoint._compiled_locus import locus_minima_compiled

    kernel: Callable[..., tuple[FloatArray, FloatArray]] = locus_minima_compiled
    *arrays, ka, kb, kj = triples_and_speeds
    values, points = kernel(
        *(np.ascontiguousarray(x, dtype=np.float64) for x in arrays),
        float(ka),
        float(kb),
        float(kj),
        _STEPS,
        float(GOLDEN),
        GOLDEN_STEPS,
    )
    return values, points


_STEPS = np.linspace(0.0, 1.0, SAMPLES)


def free_meet(ta: FloatArray, tb: FloatArray, d: FloatArray, ka: float, kb: float) -> FloatArray:
    """ERRATA's free-plane earliest meeting (s) of robots free at ``ta`` and ``tb`` (s), ``d``
    (m) apart, at top speeds ``ka`` and ``kb`` (m/s): neither meets before it is free, and
    together they close ``d`` no sooner than at the combined speed.  Broadcasts; the compiled
    kernels' ``_free_meet_one`` does the same operations in order."""
    return np.asarray(np.maximum(np.maximum(ta, tb), (d + ka * ta + kb * tb) / (ka + kb)))


def joint_bound(
    ta: FloatArray,
    tb: FloatArray,
    ga: FloatArray,
    gb: FloatArray,
    d: FloatArray,
    ka: float,
    kb: float,
    kj: float,
) -> FloatArray:
    """Bound 4: a lower bound on every finish time of the pair, meeting and push charged together.

    For a meeting point m seen from both nodes, with ``ra = |m - n_a|`` and ``rb = |m - n_b|``:
    ``ra + rb >= d`` and ``|ra - rb| <= d`` (triangle inequality), the meeting is no earlier than
    ``max(ta + ra/ka, tb + rb/kb)``, and the push still covers ``D(m, goal) >= max(0, ga - ra,
    gb - rb)`` (geodesic triangle inequality through the nodes) at ``kj``.  The minimum of this
    convex piecewise-linear function of (ra, rb) over that polygon is a lower bound on f for the
    pair; it sits at a vertex of the arrangement of the lines bounding its pieces, so we evaluate
    every pairwise intersection (a 2-variable LP solved by enumeration, vectorised over pairs).
    """
    compiled = _compiled_kernels()
    if compiled is not None:  # loaded by the locus kernel: the same bits
        kernel: Callable[..., FloatArray] = compiled.joint_bound_compiled
        return kernel(*(np.ascontiguousarray(x, dtype=np.float64) for x in (ta, tb, ga, gb, d)), ka, kb, kj)
    return _joint_bound_numpy(ta, tb, ga, gb, d, ka, kb, kj)


def _joint_bound_numpy(
    ta: FloatArray,
    tb: FloatArray,
    ga: FloatArray,
    gb: FloatArray,
    d: FloatArray,
    ka: float,
    kb: float,
    kj: float,
) -> FloatArray:
    """:func:`joint_bound` in numpy (:mod:`meetpoint._compiled_locus` has the same bits)."""
    n = len(ta)
    ones, zeros = np.ones(n), np.zeros(n)
    # lines a*ra + b*rb = c
    lines = [
        (ones, zeros, zeros),  # ra = 0
        (zeros, ones, zeros),  # rb = 0
        (ones, ones, d),  # ra + rb = d
        (ones, -ones, d),  # ra - rb = d
        (-ones, ones, d),  # rb - ra = d
        (ones / ka, -ones / kb, tb - ta),  # both arrive together
        (ones, -ones, ga - gb),  # the two push bounds agree
        (ones, zeros, ga),  # box's push bound reaches 0
        (zeros, ones, gb),  # helper's push bound reaches 0
    ]
    best = np.full(n, np.inf)
    # rounding slack relative to the lengths involved (unreachable goals have ga/gb = inf)
    # (too little slack could drop the true minimum's vertex and make the bound inadmissible)
    finite_g = np.maximum(
        np.where(np.isfinite(ga), np.abs(ga), 0.0), np.where(np.isfinite(gb), np.abs(gb), 0.0)
    )
    slack = 1e-9 * np.maximum(np.maximum(d, finite_g), np.abs(tb - ta) * max(ka, kb))
    for p in range(len(lines)):
        a1, b1, c1 = lines[p]
        for q in range(p + 1, len(lines)):
            a2, b2, c2 = lines[q]
            det = a1 * b2 - a2 * b1
            ok = np.abs(det) > 1e-12 * (np.abs(a1 * b2) + np.abs(a2 * b1))
            safe = np.where(ok, det, 1.0)
            ra = (c1 * b2 - c2 * b1) / safe
            rb = (a1 * c2 - a2 * c1) / safe
            ok &= (ra >= -slack) & (rb >= -slack) & (ra + rb >= d - slack)
            ok &= np.abs(ra - rb) <= d + slack
            ra, rb = np.maximum(ra, 0.0), np.maximum(rb, 0.0)
            value = (
                np.maximum(ta + ra / ka, tb + rb / kb) + np.maximum(0.0, np.maximum(ga - ra, gb - rb)) / kj
            )
            best = np.where(ok, np.minimum(best, value), best)
    # numerical safety: the enumeration is exact up to rounding, so give back a hair (relative to
    # the times involved, never an absolute amount: the bound must stay admissible at any scale)
    return np.asarray(best - 1e-12 * (np.abs(best) + np.abs(ta) + np.abs(tb)))


def goal_distances_of(goal: Side, side: Side, world: World) -> FloatArray:
    """The distance to the goal (m, from ``goal.times``) of each of ``side``'s points' nodes
    (inf where the goal side does not list it; the side's own start, label -1, gets the goal
    start's entry until :meth:`PushSearch.set_start_goal_distances`)."""
    return _gamma_of(goal, side.labels, len(world.nodes))


def _gamma_of(goal: Side, labels: IntArray, nodes: int) -> FloatArray:
    """``goal.times`` (the distance to the goal) of each label's node: inf for nodes the goal
    side does not list, the goal start's own entry for label -1."""
    by_node = np.full(nodes + 1, np.inf)  # the last entry stands for label -1
    by_node[goal.labels] = goal.times
    return np.asarray(by_node[labels], dtype=np.float64)


class PushSearch:
    """The node-pair search for one box-push query (Section IV), exhaustive or bounded."""

    def __init__(
        self,
        world: World,
        box: Side,
        helper: Side,
        goal: Side,
        ka: float,
        kb: float,
        kj: float,
        gammas: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        self.world, self.A, self.B, self.G = world, box, helper, goal
        self.ka, self.kb, self.kj = ka, kb, kj
        self.prune_triples = True  # the exhaustive search refines every hopeful triple
        # geodesic to the goal from every A-side and B-side point (for bounds 2 and 3); a caller
        # that keeps them per world hands in copies of goal_distances_of's
        if gammas is None:
            gammas = goal_distances_of(goal, box, world), goal_distances_of(goal, helper, world)
        self.gamma_a, self.gamma_b = gammas

    def set_start_goal_distances(self, box_to_goal: float, helper_to_goal: float) -> None:
        self.gamma_a[0] = box_to_goal
        self.gamma_b[0] = helper_to_goal

    def _meet_lb(self, ia: IntArray, ib: IntArray) -> FloatArray:
        """ERRATA's free-plane earliest meeting of each pair, from their nodes (s)."""
        ka, kb = self.ka, self.kb
        d = np.hypot(*(self.A.points[ia] - self.B.points[ib]).T)
        ta, tb = self.A.times[ia], self.B.times[ib]
        return free_meet(ta, tb, d, ka, kb)

    def lower_bounds(self, cap: float = math.inf) -> FloatArray:
        """Admissible lower bound (s) for every pair (i over A-side, j over B-side).

        Bounds 1-3 of the module docstring first; pairs they cannot rule out against ``cap`` get
        the tighter :func:`joint_bound`, which charges meeting and remaining push together.  The
        compiled version gives the same bits below ``cap``; a pair whose bound 2 or 3 alone
        reaches ``cap`` keeps that (lower, still admissible) bound, which is never evaluated.
        """
        A, B, ka, kb, kj = self.A, self.B, self.ka, self.kb, self.kj
        compiled = _compiled_kernels()
        if compiled is not None:
            bounds: FloatArray = compiled.pair_bounds_compiled(
                A.points, A.times, B.points, B.times, self.gamma_a, self.gamma_b, ka, kb, kj, float(cap)
            )
            return bounds
        diff = A.points[:, None, :] - B.points[None, :, :]
        d = np.hypot(diff[..., 0], diff[..., 1])
        ta, tb = A.times[:, None], B.times[None, :]
        meet = free_meet(ta, tb, d, ka, kb)
        lb_a = (A.times + self.gamma_a / max(ka, kj))[:, None]
        lb_b = (B.times + self.gamma_b / max(kb, kj))[None, :]
        lb = np.asarray(np.maximum(meet, np.maximum(lb_a, lb_b)))
        open_i, open_j = np.nonzero(lb < cap)
        if len(open_i):
            joint = joint_bound(
                A.times[open_i],
                B.times[open_j],
                self.gamma_a[open_i],
                self.gamma_b[open_j],
                d[open_i, open_j],
                ka,
                kb,
                kj,
            )
            lb[open_i, open_j] = np.maximum(lb[open_i, open_j], joint)
        return lb

    def run(self, incumbent: float, bounded: bool, trace: bool = False) -> SearchResult:
        started = time.perf_counter()
        self.prune_triples = bounded
        lb = self.lower_bounds(incumbent if bounded else math.inf)
        na, nb = lb.shape
        flat_lb = lb.ravel()
        if bounded:
            # Only pairs below the incumbent are ever evaluated (it only falls), and they come
            # first in the stable order of every bound, in the same order: sort just those.
            hopeful = np.flatnonzero(flat_lb < incumbent)
            order = hopeful[np.argsort(flat_lb[hopeful], kind="stable")]
        else:
            order = np.arange(na * nb)
        ng = len(self.G.points)
        per_batch = max(1, _BATCH_POINTS // (ng * 2 * SAMPLES))
        best_value, best_point = incumbent, None
        evaluated = 0
        pairs_seen: list[tuple[int, int]] = []
        pos = 0
        while pos < len(order):
            if bounded and flat_lb[order[pos]] >= best_value:
                break
            batch = order[pos : pos + per_batch]
            if bounded:
                batch = batch[flat_lb[batch] < best_value]
            pos += per_batch
            if len(batch) == 0:
                continue
            evaluated += len(batch)
            if trace:
                pairs_seen += [(int(k // nb), int(k % nb)) for k in batch]
            value, point = self._evaluate(batch // nb, batch % nb, best_value, flat_lb[batch])
            if point is not None and value < best_value:
                best_value, best_point = value, point
        return SearchResult(
            value=best_value,
            point=best_point,
            pairs_total=na * nb,
            pairs_evaluated=evaluated,
            seconds=time.perf_counter() - started,
            evaluated=pairs_seen,
        )

    def _evaluate(
        self, ia: IntArray, ib: IntArray, cap: float, pair_lb: FloatArray
    ) -> tuple[float, Point | None]:
        """Best feasible locus candidate of these pairs below ``cap``; ``pair_lb``: the pairs'
        lower bounds (s), which bound each of their triples too."""
        ng = len(self.G.points)
        if not self.prune_triples:
            ta, tb, tg, lb = self._triple_bounds(ia, ib)
            hopeful = np.flatnonzero(lb < cap)
            return self._best_feasible(ta[hopeful], tb[hopeful], tg[hopeful], cap)
        # Triples in increasing bound, a growing chunk at a time; once a feasible candidate is
        # found, triples whose bound exceeds it cannot give the batch's answer (the feasible
        # candidate of least value, first in triple order on a tie), so they are never refined.
        # Every candidate is computed exactly as in one whole-batch call (same cap, elementwise).
        order, bounds = self._hopeful_triples(ia, ib, cap, pair_lb)
        best: tuple[float, int, Point] | None = None  # (value, flat index in the batch, point)
        pos, size = 0, _FIRST_TRIPLES
        while pos < len(order):
            if best is not None and _beyond(float(bounds[pos]), best[0]):
                break
            chunk = order[pos : pos + size]
            if best is not None:
                chunk = chunk[~_beyond_all(bounds[pos : pos + size], best[0])]
            pos, size = pos + size, size * 2
            pair, tg = np.divmod(chunk, ng)  # flat triple index: pair * ng + goal-side point
            found = self._candidates_feasible(ia[pair], ib[pair], tg, cap, chunk, best)
            if found is not None:
                best = found
        if best is None:
            return cap, None
        return best[0], best[2]

    def _triple_bounds(self, ia: IntArray, ib: IntArray) -> tuple[IntArray, IntArray, IntArray, FloatArray]:
        """Every triple of these pairs (flat index ``pair * ng + goal-side point``) and its bound
        (s): f(m) >= meeting time, and each mover still has to get from its node to the goal
        through n_g (weighted triangle inequality)."""
        A, B, G = self.A, self.B, self.G
        ng = len(G.points)
        ta = np.repeat(ia, ng)
        tb = np.repeat(ib, ng)
        tg = np.tile(np.arange(ng), len(ia))
        ka, kb, kj = self.ka, self.kb, self.kj
        gam = G.times[tg]
        lb = np.maximum(
            self._meet_lb(ta, tb) + gam / kj,
            np.maximum(
                A.times[ta] + gam / kj + np.hypot(*(A.points[ta] - G.points[tg]).T) / max(ka, kj),
                B.times[tb] + gam / kj + np.hypot(*(B.points[tb] - G.points[tg]).T) / max(kb, kj),
            ),
        )
        return ta, tb, tg, lb

    def _hopeful_triples(
        self, ia: IntArray, ib: IntArray, cap: float, pair_lb: FloatArray
    ) -> tuple[IntArray, FloatArray]:
        """The triples of these pairs worth refining below ``cap`` (flat indices, as
        :meth:`_triple_bounds`), by increasing bound (stable), and their bounds (s): the
        triple bound, the pair's and the triple's :func:`joint_bound`."""
        compiled = _compiled_kernels()
        if compiled is not None:
            A, B, G = self.A, self.B, self.G
            hopeful, bounds = compiled.triple_bounds_compiled(
                ia, ib, pair_lb, A.points, A.times, B.points, B.times, G.points, G.times,
                self.gamma_a, self.gamma_b, self.ka, self.kb, self.kj, float(cap), _ROUNDING,
            )  # fmt: skip
            by_bound = np.argsort(bounds, kind="stable")
            return hopeful[by_bound], bounds[by_bound]
        ng = len(self.G.points)
        ta, tb, tg, lb = self._triple_bounds(ia, ib)
        hopeful = np.flatnonzero(lb < cap)
        lb = np.maximum(lb, np.repeat(pair_lb, ng))
        lb[hopeful] = np.maximum(lb[hopeful], self._triple_joint_bound(ta[hopeful], tb[hopeful], tg[hopeful]))
        hopeful = hopeful[~_beyond_all(lb[hopeful], cap)]
        order = hopeful[np.argsort(lb[hopeful], kind="stable")]
        return order, lb[order]

    def _triple_joint_bound(self, ta: IntArray, tb: IntArray, tg: IntArray) -> FloatArray:
        """:func:`joint_bound` of each triple (s): the push from a meeting point m covers at least
        ``gamma_g + |m - n_g| >= gamma_g + |n_x - n_g| - |m - n_x|`` for either node n_x, so
        ``gamma_g + |n_x - n_g|`` plays the part of the pair's geodesic to the goal."""
        A, B, G = self.A, self.B, self.G
        gam = G.times[tg]
        return joint_bound(
            A.times[ta],
            B.times[tb],
            gam + np.hypot(*(A.points[ta] - G.points[tg]).T),
            gam + np.hypot(*(B.points[tb] - G.points[tg]).T),
            np.hypot(*(A.points[ta] - B.points[tb]).T),
            self.ka,
            self.kb,
            self.kj,
        )

    def _best_feasible(
        self, ta: IntArray, tb: IntArray, tg: IntArray, cap: float
    ) -> tuple[float, Point | None]:
        """The feasible candidate of least value below ``cap`` of these triples (all refined)."""
        found = self._candidates_feasible(ta, tb, tg, cap, np.arange(len(ta)), None)
        return (cap, None) if found is None else (found[0], found[2])

    def _candidates_feasible(
        self,
        ta: IntArray,
        tb: IntArray,
        tg: IntArray,
        cap: float,
        rank: IntArray,
        best: tuple[float, int, Point] | None,
    ) -> tuple[float, int, Point] | None:
        """The least (value, flat index) feasible candidate of these triples below ``cap`` that
        beats ``best``; ``rank`` orders the triples as the batch does (flat index 2 rank + branch)."""
        A, B, G = self.A, self.B, self.G
        values, points = _triple_candidates(
            A.points[ta],
            A.times[ta],
            B.points[tb],
            B.times[tb],
            G.points[tg],
            G.times[tg],
            self.ka,
            self.kb,
            self.kj,
            cap,
        )
        flat_v = values.ravel()
        flat_p = points.reshape(-1, 2)
        live = _live_candidates(values, rank, cap, best)
        if len(live) == 0:
            return None
        owner = live // 2
        flat_i = 2 * rank[owner] + live % 2
        compiled = _compiled_kernels()
        if compiled is not None:
            m = flat_p[live]
            k = self._first_feasible(
                compiled, m, (A.points[ta[owner]], B.points[tb[owner]], G.points[tg[owner]])
            )
            if k != _UNDECIDED:
                if k < 0:
                    return None
                j = live[k]
                return float(flat_v[j]), int(flat_i[k]), (float(flat_p[j, 0]), float(flat_p[j, 1]))
        for chunk_start in range(0, len(live), 64):
            chunk = live[chunk_start : chunk_start + 64]
            m = flat_p[chunk]
            t = owner[chunk_start : chunk_start + 64]
            ok = self.world._free_mask(m)
            sel = np.flatnonzero(ok)
            if len(sel):
                # one kernel call for the three legs of every candidate
                legs = [A.points[ta[t[sel]]], B.points[tb[t[sel]]], G.points[tg[t[sel]]]]
                seen = self.world._segments_free(np.concatenate([m[sel]] * 3), np.concatenate(legs))
                ok[sel] = seen.reshape(3, -1).all(axis=0)
            hit = np.flatnonzero(ok)
            if len(hit):
                k = chunk[hit[0]]
                i = int(flat_i[chunk_start + hit[0]])
                return float(flat_v[k]), i, (float(flat_p[k, 0]), float(flat_p[k, 1]))
        return None

    def _first_feasible(
        self, compiled: ModuleType, m: FloatArray, legs: tuple[FloatArray, FloatArray, FloatArray]
    ) -> int:
        """The first of the candidate points ``m`` that is free and sees its three nodes
        ``legs`` (-1: none), tested one at a time in order and stopping at the first: the
        compiled visibility kernel first, which rejects most, then the free-space test of the
        few it passes.  Each segment test is the one :meth:`_candidates_feasible`'s batches make
        (per segment, with the world's own tolerance), so the answer is theirs; where the
        coordinates are so far out that a batch would take a coarser tolerance, which depends on
        the batch, :data:`_UNDECIDED` (the caller tests in batches)."""
        world = self.world
        far = max(float(np.abs(m).max()), *(float(np.abs(x).max()) for x in legs))
        if ROUNDING_TOL * far > world._tol:
            return _UNDECIDED
        tol = world._tol
        node_a, node_b, node_g = (np.ascontiguousarray(x, dtype=np.float64) for x in legs)
        points = np.ascontiguousarray(m, dtype=np.float64)
        start = 0
        while True:
            k, doubt = compiled.first_seeing(points, node_a, node_b, node_g, world._edges, tol, start)
            if k < 0:
                return -1
            ok = bool(world._free_mask(points[k : k + 1])[0])
            if ok and doubt:  # a segment touches an edge: decided exactly, as the batch does
                ends = np.stack([node_a[k], node_b[k], node_g[k]])
                ok = bool(
                    world._segments_free_within(np.repeat(points[k : k + 1], 3, axis=0), ends, tol).all()
                )
            if ok:
                return int(k)
            start = int(k) + 1


_UNDECIDED = -2
""":meth:`PushSearch._first_feasible`: the candidates must be tested in batches."""


def _live_candidates(
    values: FloatArray, rank: IntArray, cap: float, best: tuple[float, int, Point] | None
) -> IntArray:
    """Flat indices (2 triple + branch) of the candidates below ``cap`` that beat ``best``, by
    increasing (value, 2 rank + branch)."""
    compiled = _compiled_kernels()
    if compiled is not None:
        has_best = best is not None
        best_v, best_i = (best[0], best[1]) if best is not None else (0.0, 0)
        live, live_v, live_i = compiled.live_candidates_compiled(
            values, np.ascontiguousarray(rank, dtype=np.int64), float(cap), best_v, best_i, has_best
        )
        ordered: IntArray = live[np.lexsort((live_i, live_v))]
        return ordered
    flat_v = values.ravel()
    flat_i = (2 * rank[:, None] + np.arange(2)[None, :]).ravel()
    keep = flat_v < cap
    if best is not None:
        keep &= (flat_v < best[0]) | ((flat_v == best[0]) & (flat_i < best[1]))
    found = np.flatnonzero(keep)
    live_order: IntArray = found[np.lexsort((flat_i[found], flat_v[found]))]
    return live_order


def _compiled_kernels() -> ModuleType | None:
    """The kernels built ahead of time if there is a build for this code (loading them costs a
    few ms, so a process uses them from its first box push: no rent-or-buy), else
    :mod:`meetpoint._compiled_locus` once this process uses the compiled locus kernel (see
    :func:`_locus_minima_kernel`): from then on the bounds and the candidates' order are compiled
    too, the same bits as the numpy code beside each call."""
    return load_ahead() or sys.modules.get("meetpoint._compiled_locus")


_FIRST_TRIPLES = 32
"""Triples refined in the first chunk of a batch (the chunks double from there)."""
_ROUNDING = 1e-9
"""Relative slack (of the times compared) by which a triple's bound must exceed a found value
before the triple is skipped: a candidate's computed value can sit a few rounding steps below
the exact finish time its bound is a bound of (window ends inside the windows' own slack)."""


def _beyond(bound: float, value: float) -> bool:
    """Whether a triple with lower bound ``bound`` (s) cannot give a value <= ``value`` (s)."""
    return bound > value + _ROUNDING * (abs(value) + abs(bound))


def _beyond_all(bounds: FloatArray, value: float) -> npt.NDArray[np.bool_]:
    """:func:`_beyond` for an array of bounds."""
    return np.asarray(bounds > value + _ROUNDING * (abs(value) + np.abs(bounds)))


def trace_pairs_of(
    result: SearchResult, box: Side, helper: Side
) -> tuple[list[tuple[Point, Point]], list[tuple[Point, Point]]]:
    """(evaluated, pruned) node pairs of a traced search, as coordinate pairs."""
    seen = set(result.evaluated)
    ev: list[tuple[Point, Point]] = []
    pr: list[tuple[Point, Point]] = []
    for i in range(len(box.points)):
        for j in range(len(helper.points)):
            pair = (
                (float(box.points[i, 0]), float(box.points[i, 1])),
                (float(helper.points[j, 0]), float(helper.points[j, 1])),
            )
            (ev if (i, j) in seen else pr).append(pair)
    return ev, pr
