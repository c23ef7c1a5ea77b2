"""``LeftOut``: the tasks a capped trade call left out, read least bound first, give the order
and the least of the exact bounds, whatever estimates the screen gave for them, while bounding
only the tasks near the front."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.left_out import LeftOut
from protocol.messages import VisitTask


def _task(k: int) -> VisitTask:
    return VisitTask(id=f"v{k:03d}", location=(1.0, 1.0), service_time=0.0)


@settings(max_examples=200)
@given(
    bounds=st.lists(
        st.sampled_from([10.0, 10.0 + 1e-14, 10.5, 11.0, 11.0, 12.25, 30.0, 30.0 - 1e-13]),
        min_size=1,
        max_size=12,
    ),
    exact=st.lists(st.booleans(), min_size=12, max_size=12),
    wobble=st.lists(st.sampled_from([-4e-16, -1e-16, 0.0, 1e-16, 4e-16]), min_size=12, max_size=12),
    among=st.lists(st.booleans(), min_size=12, max_size=12),
)
def test_the_front_is_the_least_exact_bound_in_every_step(
    bounds: list[float], exact: list[bool], wobble: list[float], among: list[bool]
) -> None:
    tasks = [_task(k) for k in range(len(bounds))]
    truth = {t.id: b for t, b in zip(tasks, bounds, strict=True)}
    # as the screen gives them: the bound itself, or an estimate a few units in the last place off
    entries = [
        (b if exact[k] else b * (1.0 + wobble[k]), t.id, t)
        for k, (t, b) in enumerate(zip(tasks, bounds, strict=True))
    ]
    left = LeftOut(entries, lambda task: truth[task.id], 10.0)  # type: ignore[arg-type]
    chosen = {t.id for k, t in enumerate(tasks) if among[k]}
    popped: list[tuple[float, str]] = []
    while (least := left.least(chosen)) is not None:
        popped.append(least)
        left.pop(least[1])
    assert popped == sorted((truth[t], t) for t in chosen)
    rest = [b for t, b in truth.items() if t not in chosen]
    assert left.least_all() == min(rest, default=None)


def test_only_the_tasks_near_the_front_are_bounded() -> None:
    tasks = [_task(k) for k in range(50)]
    entries = [(20.0 + k, t.id, t) for k, t in enumerate(tasks)]
    asked: list[str] = []
    left = LeftOut(entries, lambda task: asked.append(task.id) or 20.0 + int(task.id[1:]), 15.0)
    assert left.least() == (20.0, "v000")
    left.pop("v000")
    assert left.least_all() == 21.0
    assert asked == ["v000", "v001"]
