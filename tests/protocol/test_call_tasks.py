"""Calls of changes only (``CallForBids.since``, protocol 11): the sender's ``delta_of`` and a
receiver's ``CallTasks`` give back exactly the call's tasks, in its order."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from protocol.call_tasks import KEEP_CALLS, CallTasks, delta_of, resolve
from protocol.messages import AUCTIONEER_ID, CallForBids, VisitTask

POOL = [f"v{i}" for i in range(12)]
TASKS = {task_id: VisitTask(id=task_id, location=(float(i), 1.0)) for i, task_id in enumerate(POOL)}

ids_lists = st.lists(st.sampled_from(POOL), unique=True, min_size=1)


def _call(auction: str, ids: list[str], **kw: object) -> CallForBids:
    return CallForBids(
        swarm="s",
        sender=AUCTIONEER_ID,
        msg_id=f"m{auction}",
        auction_id=auction,
        round=1,
        tasks=tuple(TASKS[t] for t in ids),
        deadline=1.0,
        **kw,  # type: ignore[arg-type]
    )


@given(base=ids_lists, ids=ids_lists)
def test_a_delta_resolves_to_the_call_or_is_refused_for_a_reason(base: list[str], ids: list[str]) -> None:
    changes = delta_of(base, ids)
    kept = [t for t in base if t in ids]
    if changes is None:
        # refused only if the order cannot be kept or the change is not smaller than the list
        dropped = len(base) - len(kept)
        assert ids[: len(kept)] != kept or dropped + len(ids) - len(kept) >= len(ids)
        return
    dropped, added = changes
    assert len(dropped) + len(added) < len(ids)
    cfb = _call("a2", list(added), since="a1", dropped=dropped)
    assert [t.id for t in resolve(cfb, [TASKS[t] for t in base])] == ids


@given(calls=st.lists(ids_lists, min_size=1, max_size=8))
def test_a_receiver_resolves_a_chain_of_calls(calls: list[list[str]]) -> None:
    memory = CallTasks()
    assert memory.tasks_of(_call("a1", calls[0])) == tuple(TASKS[t] for t in calls[0])
    for number, (before, ids) in enumerate(itertools.pairwise(calls), start=2):
        changes = delta_of(before, ids)
        cfb = (
            _call(f"a{number}", ids)
            if changes is None
            else _call(f"a{number}", list(changes[1]), since=f"a{number - 1}", dropped=changes[0])
        )
        assert memory.tasks_of(cfb) == tuple(TASKS[t] for t in ids)


def test_a_call_since_an_unseen_or_forgotten_one_does_not_resolve() -> None:
    memory = CallTasks()
    assert memory.tasks_of(_call("a2", ["v1"], since="a1")) is None
    for number in range(1, KEEP_CALLS + 2):
        memory.tasks_of(_call(f"a{number}", ["v1", "v2"]))
    assert memory.tasks_of(_call("b1", [], since="a1", dropped=("v1",))) is None  # forgotten
    assert memory.tasks_of(_call("b2", [], since=f"a{KEEP_CALLS + 1}", dropped=("v1",))) == (TASKS["v2"],)


def test_a_re_auction_is_not_a_base() -> None:
    memory = CallTasks()
    memory.tasks_of(_call("h1", ["v1"], held_by=(("r1",),)))
    assert memory.tasks_of(_call("a2", ["v2"], since="h1")) is None


@pytest.mark.parametrize(
    ("ids", "kw", "says"),
    [
        ([], {}, "at least one task"),
        (["v1"], {"dropped": ("v2",)}, "only a call with since"),
        (["v1"], {"since": "a1", "held_by": (("r1",),)}, "lists its tasks in full"),
    ],
)
def test_calls_that_are_neither_full_nor_changes_are_refused(
    ids: list[str], kw: dict[str, object], says: str
) -> None:
    with pytest.raises(ValidationError, match=says):
        _call("a2", ids, **kw)


def test_a_call_of_changes_may_list_no_task() -> None:
    assert _call("a2", [], since="a1", dropped=("v1",)).tasks == ()
