"""The compiled box-push search's own shortcuts keep every bit of the answer.

- the triple bounds (:func:`meetpoint._compiled_locus.triple_bounds_compiled`, with the locus
  bound :func:`~meetpoint._compiled_locus._locus_bound_one`) are admissible: no bound beyond the
  value of a candidate of its triple (the geodesic parts: of a feasible candidate), and no triple
  with a candidate below the cap left out;
- the first feasible candidate found one at a time (:meth:`meetpoint.search.PushSearch._first_feasible`)
  is the one the batches of 64 find;
- the per-world sides and goal distances of :mod:`meetpoint.boxpush` are ``make_side``'s;
- whole searches on these kernels give the numpy search's plans to the bit (whose triple bounds
  are the joint bound), each answer also checked at its own point against the oracle, which
  never imports meetpoint.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from meetpoint import Mover, PushPlan, World, box_push, search
from meetpoint import boxpush as boxpush_module
from tests.support.oracle import OMover, push_values, random_push, random_world, rel_close
from tests.support.search_kernels import candidate_feasible, push_search_of, triple_values, use_search_kernels

SPEEDS = [
    (0.3, 1.1, 0.8),
    (1.0, 1.0, 2.0),
    (1.3, 0.7, 1.0),
    (0.5, 2.0, 0.8),
    (2.0, 1.0, 3.0),
    (0.25, 1.0, 0.25),
]


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def _plan_bits(plan: PushPlan) -> str:
    stats = {k: v for k, v in plan.stats.items() if k != "seconds"}
    return repr(replace(plan, stats=stats))


def _random_batch(
    rng: np.random.Generator, pairs: int, ng: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Node coordinates and arrival times of a random batch: box side, helper side, goal side,
    with coincident, near-coincident and far-apart nodes, and goal nodes on the nodes."""
    ap = rng.uniform(-20, 20, (pairs, 2))
    bp = rng.uniform(-20, 20, (pairs, 2))
    third = pairs // 3
    bp[:third] = ap[:third] + rng.normal(0, 10.0 ** rng.uniform(-9, -1), (third, 2))
    bp[third : third + 2] = ap[third : third + 2]  # coincident
    gp = rng.uniform(-20, 20, (ng, 2))
    gp[: ng // 4] = ap[rng.integers(0, pairs, ng // 4)]
    at, bt = rng.uniform(0, 30, pairs), rng.uniform(0, 30, pairs)
    bt[: pairs // 5] = at[: pairs // 5]
    gt = rng.uniform(0, 30, ng)
    gt[0] = 0.0  # the goal itself
    return ap, at, bp, bt, gp, gt


@pytest.mark.parametrize("speeds", SPEEDS)
def test_locus_bounds_are_below_every_candidate(speeds: tuple[float, float, float]) -> None:
    """Random batches, the Euclidean part alone (no pair bound, no geodesics): every triple
    with a candidate below the cap is listed, and its bound is not beyond the candidate."""
    import meetpoint._compiled_locus as compiled

    ka, kb, kj = speeds
    rng = np.random.default_rng(int(1000 * ka + 100 * kb + 10 * kj))
    listed = tight = 0
    for _ in range(40):
        pairs, ng = int(rng.integers(1, 40)), int(rng.integers(1, 30))
        ap, at, bp, bt, gp, gt = _random_batch(rng, pairs, ng)
        cap = float(rng.uniform(5, 120))
        idx = np.arange(pairs)
        free = np.full(pairs, -np.inf)
        hopeful, bounds = compiled.triple_bounds_compiled(
            idx, idx, free, ap, at, bp, bt, gp, gt, free, free, ka, kb, kj, cap, search._ROUNDING
        )
        bound_of = dict(zip(hopeful.tolist(), bounds.tolist(), strict=True))
        pair, k = np.divmod(np.arange(pairs * ng), ng)
        values, _ = compiled.triple_candidates_compiled(
            ap[pair], at[pair], bp[pair], bt[pair], gp[k], gt[k], ka, kb, kj, cap,
            search._STEPS, float(search.GOLDEN), search.GOLDEN_STEPS,
        )  # fmt: skip
        best = values.min(axis=1)
        for t in np.flatnonzero(best < cap).tolist():
            assert t in bound_of, (t, best[t], cap)
            assert not search._beyond(bound_of[t], float(best[t])), (bound_of[t], best[t])
            listed += 1
            tight += bound_of[t] > best[t] - 1e-3 * abs(best[t])
    assert listed > 300 and tight > 20  # many candidates, and bounds that reach some of them


def _cases(
    count: int, first: int
) -> list[tuple[World, object, tuple[OMover, OMover, tuple[float, float], float]]]:
    out = []
    for i in range(count):
        spec = random_world(first + i, size=("small", "medium", "large")[i % 3])
        oracle = spec.oracle()
        world = World(**spec.kwargs())
        rng = np.random.default_rng(first + i)
        for _ in range(2):
            out.append((world, oracle, random_push(oracle, rng)))
    return out


def test_triple_bounds_hold_for_every_feasible_candidate_in_worlds() -> None:
    """With the pair bounds and the geodesics to the goal, on random worlds: every triple of a
    random batch with a feasible candidate below the cap is listed, its bound not beyond it."""
    import meetpoint._compiled_locus as compiled

    rng = np.random.default_rng(5)
    checked = 0
    for world, _, (box, helper, goal, joint) in _cases(16, 4100):
        if box.speed == 0:
            continue
        found = push_search_of(world, box, helper, goal, joint)
        s: search.PushSearch = found  # type: ignore[assignment]
        for cap in rng.uniform(5, 60, 3).tolist():
            lb = s.lower_bounds(cap)
            flat = lb.ravel()
            open_pairs = np.flatnonzero(flat < cap)
            if len(open_pairs) == 0:
                continue
            batch = rng.choice(open_pairs, size=min(len(open_pairs), 40), replace=False)
            ia, ib = batch // lb.shape[1], batch % lb.shape[1]
            hopeful, bounds = compiled.triple_bounds_compiled(
                ia, ib, flat[batch], s.A.points, s.A.times, s.B.points, s.B.times, s.G.points,
                s.G.times, s.gamma_a, s.gamma_b, s.ka, s.kb, s.kj, float(cap), search._ROUNDING,
            )  # fmt: skip
            bound_of = dict(zip(hopeful.tolist(), bounds.tolist(), strict=True))
            every = np.arange(len(batch) * len(s.G.points))
            values, points, nodes = triple_values(found, ia, ib, every, cap)
            for t in np.flatnonzero(values.min(axis=1) < cap).tolist():
                for branch in range(2):
                    v = float(values[t, branch])
                    if v < cap and candidate_feasible(world, points[t, branch], nodes[t]):
                        assert t in bound_of, (t, v, cap)
                        assert not search._beyond(bound_of[t], v), (bound_of[t], v)
                        checked += 1
    assert checked > 100


def test_first_feasible_one_at_a_time_is_the_batches_answer(monkeypatch: pytest.MonkeyPatch) -> None:
    """Candidates tested one at a time, visibility first, against the batches of 64 (free space
    first): the same plan to the bit on random worlds."""
    use_search_kernels(monkeypatch, "compiled")
    differed = 0
    for world, _, (box, helper, goal, joint) in _cases(12, 4300):
        args = (world, _mover(box), _mover(helper), goal, joint)
        one_at_a_time = _plan_bits(box_push(*args))
        with monkeypatch.context() as m:
            m.setattr(search.PushSearch, "_first_feasible", lambda *a: search._UNDECIDED)
            batches = _plan_bits(box_push(*args))
        assert one_at_a_time == batches, (box, helper, goal, joint)
        differed += "meet=Meeting" in batches
    assert differed > 5  # team plans, not only refusals


def test_kept_sides_are_make_sides() -> None:
    from meetpoint.search import make_side

    world = World([[(2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 3.0)]], bounds=(-5.0, -5.0, 5.0, 5.0))
    reach = boxpush_module._reach(world, (0.5, 4.0), "p")
    for start, speed in [(0.0, 1.0), (-0.0, 1.0), (3.25, 0.7), (0.0, 0.3), (1e9, 1e-9)]:
        for _ in range(2):  # fresh, then kept
            kept = boxpush_module._side(world, reach, start, speed)
            fresh = make_side(reach.point, start, reach.to_node, speed, world.nodes)
            for name in ("points", "times", "labels"):
                assert getattr(kept, name).tobytes() == getattr(fresh, name).tobytes()
                assert getattr(kept, name).dtype == getattr(fresh, name).dtype


@pytest.mark.parametrize("first", [4500, 4600])
def test_compiled_search_is_the_numpy_search_on_more_worlds(
    first: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Whole box pushes on random worlds: the compiled search (locus bounds, candidates one at
    a time, kept sides) against the numpy search (joint bounds, batches), every bit of the plan;
    each team answer also checked against the exhaustive search and the oracle at its point."""
    compared = 0
    for world, oracle, (box, helper, goal, joint) in _cases(15, first):
        args = (world, _mover(box), _mover(helper), goal, joint)
        plans = {}
        for kernels in ("numpy", "compiled", "ahead"):
            use_search_kernels(monkeypatch, kernels)
            try:
                plans[kernels] = _plan_bits(box_push(*args))
            except Exception as exc:  # the same refusal is the same answer
                plans[kernels] = f"{type(exc).__name__}: {exc}"
        monkeypatch.undo()
        assert plans["compiled"] == plans["ahead"] == plans["numpy"], (box, helper, goal, joint)
        if plans["numpy"].startswith("PushPlan"):
            plan = box_push(*args)
            exhaustive = box_push(*args, search="exhaustive")
            assert rel_close(plan.team_finish_time, exhaustive.team_finish_time)
            if plan.meet is not None and math.isfinite(plan.team_finish_time):
                own = push_values(oracle, box, helper, goal, joint, [plan.meet.point], tolerant=True)
                assert rel_close(float(own[0]), plan.team_finish_time)
                compared += 1
    assert compared > 5


def test_remembered_sights_give_the_fresh_rendezvous() -> None:
    """Rendezvous with the movers' sights remembered per world: every bit of the meeting of a
    fresh world's, a point asked again gets the same sight, and -0.0 is not 0.0."""
    from meetpoint import rendezvous
    from meetpoint._memo import remembered_sight

    spec = random_world(4700, size="medium")
    oracle = spec.oracle()
    world, fresh_world = World(**spec.kwargs()), World(**spec.kwargs())
    rng = np.random.default_rng(3)
    for _ in range(12):
        box, helper, _, _ = random_push(oracle, rng)
        a, b = Mover(box.position, 0.6, box.ready_at), _mover(helper)  # a box may not move alone
        first = repr(rendezvous(world, a, b))
        assert repr(rendezvous(world, a, b)) == first  # both sights remembered now
        assert repr(rendezvous(fresh_world.replica(), a, b)) == first
    square = World([[(2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 3.0)]], bounds=(-5.0, -5.0, 5.0, 5.0))
    p = (0.0, 1.0)
    plus, minus = remembered_sight(square, p, "p"), remembered_sight(square, (-0.0, 1.0), "p")
    assert remembered_sight(square, p, "p") is plus and minus is not plus
    assert math.copysign(1.0, minus.point[0]) == -1.0
