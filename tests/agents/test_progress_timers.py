"""A robot's leg timers follow its legs: armed once, re-armed after a timer went, even when
the legs did not change (the sync skips only when nothing did)."""

from __future__ import annotations

from agents.envelope import Envelopes
from agents.outbox import Outbox
from agents.progress import ProgressReports, timer_name
from agents.routes import Geometry
from agents.schedule import Schedule, single_job
from meetpoint import World
from protocol.actions import CancelTimer, StartTimer, TimerFired
from protocol.messages import VisitTask


def _synced(progress: ProgressReports) -> list[object]:
    out = Outbox()
    progress.sync_timers(out)
    return out.actions


def test_timers_are_armed_once_and_again_after_one_went() -> None:
    schedule = Schedule(geometry=Geometry(World(bounds=(0, 0, 20, 20))), speed=1.0, origin_position=(1, 1))
    for i, place in enumerate([(5.0, 1.0), (5.0, 9.0)]):
        job = single_job(VisitTask(id=f"v{i}", location=place), "r1", 2.0)
        assert job is not None
        schedule.commit(schedule.insertion_at(job, i, 0.0))
    progress = ProgressReports(schedule, Envelopes("s", "r1"))
    first = _synced(progress)
    assert {a.name for a in first if isinstance(a, StartTimer)} == {
        timer_name(t, w) for t in ("v0", "v1") for w in ("start", "done")
    }
    assert _synced(progress) == []  # nothing changed: nothing to arm
    # the end timer of v1 fires early (nothing completes), legs unchanged: it is armed again
    out = Outbox()
    progress.on_timer(out, TimerFired(name=timer_name("v1", "done")), 1.0)
    again = _synced(progress)
    assert again == [StartTimer(name=timer_name("v1", "done"), at=schedule.legs[1].finish_time)]
    schedule.mark_started("v0")  # a started leg has no start timer any more
    assert _synced(progress) == [CancelTimer(name=timer_name("v0", "start"))]
    schedule.complete("v0")
    assert _synced(progress) == [CancelTimer(name=timer_name("v0", "done"))]
