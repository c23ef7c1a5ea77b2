"""The box-push search's shortcuts change no bit of its answers.

- the compiled locus kernel (:mod:`meetpoint._compiled_locus`) against the numpy one, on random
  triples and inside whole searches;
- the in-batch triple pruning of the bounded search (triples refined in increasing bound, a
  growing chunk at a time, and skipped once a found candidate beats their bound) against
  refining every hopeful triple of a batch at once, as the search did before;
- the per-world memo of reaches against fresh ones.

Each bounded answer is also checked against the exhaustive search (1e-9) and at its own point
against the oracle, which never imports meetpoint.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from meetpoint import Mover, PointBlockedError, PushPlan, World, box_push, search
from meetpoint import boxpush as boxpush_module
from meetpoint._numeric import windows
from tests.support.oracle import OMover, push_values, random_push, random_world, rel_close
from tests.support.search_kernels import (
    KERNELS,
    candidates_feasible,
    push_search_of,
    triple_values,
    use_search_kernels,
)


def _mover(m: OMover) -> Mover:
    return Mover(position=m.position, speed=m.speed, ready_at=m.ready_at)


def _random_triples(rng: np.random.Generator, n: int, ka: float, kb: float) -> tuple[object, ...]:
    a = rng.uniform(-20, 20, (n, 2))
    b = rng.uniform(-20, 20, (n, 2))
    g = rng.uniform(-20, 20, (n, 2))
    b[: n // 3] = a[: n // 3] + rng.normal(0, 1e-3, (n // 3, 2))  # near-coincident nodes
    alpha, beta, gamma = rng.uniform(0, 30, n), rng.uniform(0, 30, n), rng.uniform(0, 30, n)
    d = np.hypot(*(b - a).T)
    dt = beta - alpha
    lo, hi, ok = windows(d, ka, kb, dt)
    hi = np.minimum(hi, rng.uniform(0, 80) - alpha)  # a cap, as the search applies
    hi[: n // 5] = lo[: n // 5]  # zero-width windows
    keep = np.flatnonzero(ok & (lo <= hi) & (d > 0))
    return (a[keep], alpha[keep], b[keep], g[keep], gamma[keep], dt[keep], lo[keep], hi[keep])


@pytest.mark.parametrize("speeds", [(1.0, 1.0, 2.0), (1.3, 0.7, 1.0), (0.5, 2.0, 0.8), (2.0, 1.0, 3.0)])
def test_compiled_locus_kernel_is_the_numpy_kernel_bit_for_bit(speeds: tuple[float, float, float]) -> None:
    ka, kb, kj = speeds
    rng = np.random.default_rng(int(ka * 100 + kb * 10 + kj))
    compared = 0
    for _ in range(40):
        arrays = _random_triples(rng, int(rng.integers(1, 200)), ka, kb)
        v1, p1 = search._generic_minima(*arrays, ka, kb, kj)  # type: ignore[arg-type]
        v2, p2 = search._compiled_minima(*arrays, ka, kb, kj)  # type: ignore[arg-type]
        assert v1.tobytes() == v2.tobytes()
        assert p1.tobytes() == p2.tobytes()
        compared += len(v1)
    assert compared > 1000


def _plan_bits(plan: PushPlan) -> str:
    """Everything of a plan but its wall-clock stat, every float to its last bit (repr)."""
    stats = {k: v for k, v in plan.stats.items() if k != "seconds"}
    return repr(replace(plan, stats=stats))


def _cases(count: int) -> list[tuple[World, object, tuple[Mover, Mover, tuple[float, float], float]]]:
    out = []
    for i in range(count):
        spec = random_world(3000 + i, size=("small", "medium", "large")[i % 3])
        oracle = spec.oracle()
        world = World(**spec.kwargs())
        rng = np.random.default_rng(i)
        for _ in range(2):
            box, helper, goal, joint = random_push(oracle, rng)
            out.append((world, oracle, (box, helper, goal, joint)))
    return out


def test_triple_pruning_and_kernels_change_no_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    pruned_somewhere = False
    for world, oracle, (box, helper, goal, joint) in _cases(24):
        args = (world, _mover(box), _mover(helper), goal, joint)
        plans = {}
        for first, kernel in [(1, "compiled"), (10**9, "numpy"), (10**9, "compiled"), (32, "numpy")]:
            # a first chunk of 10**9 triples refines every hopeful triple of a batch in one call:
            # the search as it was before the pruning
            monkeypatch.setattr(search, "_FIRST_TRIPLES", first)
            chosen = search._compiled_minima if kernel == "compiled" else search._generic_minima
            monkeypatch.setattr(search, "_locus_minima_kernel", lambda n, f=chosen: f)
            calls: list[int] = []
            real = search._triple_candidates

            def counting(*a: object, real: object = real, calls: list[int] = calls) -> object:
                calls.append(len(a[0]))  # type: ignore[arg-type]
                return real(*a)  # type: ignore[operator]

            monkeypatch.setattr(search, "_triple_candidates", counting)
            plans[(first, kernel)] = (_plan_bits(box_push(*args)), sum(calls))
        reference = plans[(10**9, "numpy")][0]
        for key, (plan, _) in plans.items():
            assert plan == reference, (key, box, helper, goal, joint)
        pruned_somewhere |= plans[(1, "compiled")][1] < plans[(10**9, "compiled")][1]
        monkeypatch.undo()
        plan = box_push(*args)
        exhaustive = box_push(*args, search="exhaustive")
        assert rel_close(plan.team_finish_time, exhaustive.team_finish_time)
        if plan.meet is not None and math.isfinite(plan.team_finish_time):
            own = push_values(oracle, box, helper, goal, joint, [plan.meet.point], tolerant=True)
            assert rel_close(float(own[0]), plan.team_finish_time)
    assert pruned_somewhere  # the pruning skipped triples on these worlds: not a vacuous check


def test_remembered_reaches_give_the_fresh_answers() -> None:
    for world, _, (box, helper, goal, joint) in _cases(6):
        args = (world, _mover(box), _mover(helper), goal, joint)
        boxpush_module._REACHES.pop(world, None)
        fresh = _plan_bits(box_push(*args))
        again = _plan_bits(box_push(*args))  # every reach now comes from the memo
        assert fresh == again
        assert len(boxpush_module._REACHES[world]) == 3


def test_remembered_reaches_keep_the_sign_of_zero_and_the_errors() -> None:
    world = World([[(2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 3.0)]], bounds=(-5.0, -5.0, 5.0, 5.0))
    plus = boxpush_module._reach(world, (0.0, 1.0), "p")
    minus = boxpush_module._reach(world, (-0.0, 1.0), "p")
    assert math.copysign(1.0, plus.point[0]) == 1.0
    assert math.copysign(1.0, minus.point[0]) == -1.0
    assert boxpush_module._reach(world, (0.0, 1.0), "p") is plus
    for _ in range(2):  # a blocked point is never remembered: the error names the field each time
        with pytest.raises(PointBlockedError, match=r"helper\.position"):
            box_push(world, Mover((0.0, 0.0), 1.0), Mover((2.5, 2.5), 1.0), (4.0, 4.0), 2.0)


def test_compiled_joint_bound_is_the_numpy_bound_bit_for_bit() -> None:
    from meetpoint._compiled_locus import joint_bound_compiled

    rng = np.random.default_rng(7)
    for trial in range(60):
        n = int(rng.integers(1, 300))
        ka, kb, kj = (float(x) for x in rng.choice([0.5, 0.7, 1.0, 1.3, 2.0], 3))
        ta, tb = rng.uniform(0, 30, n), rng.uniform(0, 30, n)
        if trial % 4 == 0:
            tb = ta.copy()  # the "arrive together" line through the origin
        ga, gb = rng.uniform(0, 30, n), rng.uniform(0, 30, n)
        ga[rng.random(n) < 0.1] = np.inf  # unreachable goals
        gb[rng.random(n) < 0.1] = np.inf
        d = rng.uniform(0, 20, n)
        d[rng.random(n) < 0.1] = 0.0
        with np.errstate(invalid="ignore"):
            expected = search._joint_bound_numpy(ta, tb, ga, gb, d, ka, kb, kj)
        assert expected.tobytes() == joint_bound_compiled(ta, tb, ga, gb, d, ka, kb, kj).tobytes()


def test_compiled_search_is_the_numpy_search_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    """The whole bounded search on its compiled kernels (pair and triple bounds, candidates and
    their order) against its numpy code: every bit of the plan, and the same node pairs
    evaluated; the compiled answer also checked against the oracle at its own point."""
    from meetpoint.boxpush import trace_pairs

    compared = 0
    for world, oracle, (box, helper, goal, joint) in _cases(15):
        args = (world, _mover(box), _mover(helper), goal, joint)
        answers = {}
        for kernels in KERNELS:
            use_search_kernels(monkeypatch, kernels)
            answers[kernels] = (_plan_bits(box_push(*args)), trace_pairs(*args))
        assert answers["compiled"] == answers["ahead"] == answers["numpy"], (box, helper, goal, joint)
        monkeypatch.undo()
        plan = box_push(*args)
        if plan.meet is not None and math.isfinite(plan.team_finish_time):
            own = push_values(oracle, box, helper, goal, joint, [plan.meet.point], tolerant=True)
            assert rel_close(float(own[0]), plan.team_finish_time)
            compared += 1
    assert compared > 5  # team plans were compared, not only refusals


def test_compiled_bounds_are_the_numpy_bounds(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pair bounds below the cap bit for bit (the compiled ones skip the rest, which stay at or
    above it: the pairs' order makes the batches, so it must be the same).  The triple bounds
    only need to be admissible (``tests/meetpoint/test_push_bounds.py``): here, every triple of
    random batches the numpy code would refine to a finite candidate is hopeful for the compiled
    code too, with a bound not beyond its value."""
    import meetpoint._compiled_locus as compiled

    rng = np.random.default_rng(11)
    checked = 0
    for world, _, (box, helper, goal, joint) in _cases(18):
        if box.speed == 0:
            continue
        found = push_search_of(world, box, helper, goal, joint)
        for cap in (np.inf, *rng.uniform(0, 40, 3)):
            use_search_kernels(monkeypatch, "numpy")
            numpy_lb = found.lower_bounds(cap)  # type: ignore[attr-defined]
            use_search_kernels(monkeypatch, "compiled")
            compiled_lb = found.lower_bounds(cap)  # type: ignore[attr-defined]
            below = numpy_lb < cap
            assert (compiled_lb < cap).tolist() == below.tolist()
            assert numpy_lb[below].tobytes() == compiled_lb[below].tobytes()
            assert bool(np.all(compiled_lb[~below] >= cap)) and bool(np.all(numpy_lb[~below] >= cap))
            flat = numpy_lb.ravel()
            for _ in range(3):
                batch = rng.choice(flat.size, size=min(flat.size, int(rng.integers(1, 60))), replace=False)
                ia, ib = batch // numpy_lb.shape[1], batch % numpy_lb.shape[1]
                results = []
                for kernels in KERNELS:
                    use_search_kernels(monkeypatch, kernels)
                    results.append(found._hopeful_triples(ia, ib, cap, flat[batch]))  # type: ignore[attr-defined]
                (o1, _), (o2, b2), (o3, b3) = results
                assert o2.tobytes() == o3.tobytes() and b2.tobytes() == b3.tobytes()  # built ahead
                compiled_bound = dict(zip(o2.tolist(), b2.tolist(), strict=True))
                for t, value in _feasible_values(found, ia, ib, o1, cap):
                    assert t in compiled_bound and not search._beyond(compiled_bound[t], value)
                    checked += 1
            monkeypatch.undo()
    assert checked > 100
    assert compiled is not None


def _feasible_values(
    found: object, ia: object, ib: object, flat: object, cap: float
) -> list[tuple[int, float]]:
    """(flat triple index, value) of every feasible candidate below ``cap`` of these triples."""
    values, points, nodes = triple_values(found, ia, ib, flat, cap)  # type: ignore[arg-type]
    rows, branches = np.nonzero(values < cap)  # row-major: each triple's branches in order
    feasible = candidates_feasible(found.world, points[rows, branches], nodes[rows])  # type: ignore[attr-defined]
    triples = np.asarray(flat)[rows]
    return [(int(triples[i]), float(values[rows[i], branches[i]])) for i in np.flatnonzero(feasible).tolist()]


@pytest.mark.parametrize("speeds", [(1.0, 1.0, 2.0), (1.3, 0.7, 1.0), (0.5, 2.0, 0.8)])
def test_compiled_candidates_are_the_numpy_candidates(
    monkeypatch: pytest.MonkeyPatch, speeds: tuple[float, float, float]
) -> None:
    """Every triple's candidates (both branches, the concentric case of coincident nodes, empty
    windows) and the order of the live ones, bit for bit."""
    ka, kb, kj = speeds
    rng = np.random.default_rng(int(ka * 100 + kb * 10 + kj) + 1)
    concentric = 0
    for _ in range(30):
        n = int(rng.integers(1, 150))
        a, b, g = rng.uniform(-20, 20, (3, n, 2))
        b[: n // 3] = a[: n // 3]  # coincident nodes: the concentric branch
        b[n // 3 : n // 2] = a[n // 3 : n // 2] + rng.normal(0, 1e-3, (n // 2 - n // 3, 2))
        alpha, beta, gamma = rng.uniform(0, 30, (3, n))
        cap = float(rng.uniform(10, 80))
        rank = rng.permutation(4 * n)[:n]
        out = []
        for kernels in KERNELS:
            use_search_kernels(monkeypatch, kernels)
            values, points = search._triple_candidates(a, alpha, b, beta, g, gamma, ka, kb, kj, cap)
            lives = [search._live_candidates(values, rank, cap, None).tolist()]
            for v in np.sort(values.ravel())[:: max(1, n // 4)]:  # found values to beat, ties too
                for i in (0, 2 * n, 8 * n):
                    lives.append(
                        search._live_candidates(values, rank, cap, (float(v), i, (0.0, 0.0))).tolist()
                    )
            out.append((values.tobytes(), points.tobytes(), lives))
        assert out[0] == out[1] == out[2]
        concentric += int(np.isfinite(np.frombuffer(out[0][0]).reshape(n, 2)[: n // 3, 0]).sum())
    monkeypatch.undo()
    assert concentric > 0 or ka == kb  # equal speeds: coincident nodes give no candidate
