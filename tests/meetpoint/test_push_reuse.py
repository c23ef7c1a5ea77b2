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
