"""A robot's progress on its committed work: the timers of its legs' starts and ends, the
``TaskProgress`` reports they trigger (and those of legs whose timers came late), and the
record of what it reported, which a restarted auctioneer asks for again (``Resync``).

A component of :class:`agents.robot.RobotAgent` holding its own state (armed timers, the
auction of each committed award, the tasks reported done, every report sent), given the
robot's schedule and its message envelope; the agent calls it on timers, on every event (to
catch up and re-arm) and when it gives up a leg.  Times are market seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

from agents.outbox import Outbox
from agents.routes import TIME_TOLERANCE
from agents.schedule import Leg, Schedule
from protocol.actions import CancelTimer, Send, StartTimer, TimerFired
from protocol.messages import AUCTIONEER_ID, MAX_REASON_CHARS, Holding, Resync, SyncReport, TaskProgress

_TIMER_PREFIX = "task:"


def timer_name(task_id: str, what: Literal["start", "done"]) -> str:
    """The timer a robot sets for the start or the end of its leg of ``task_id``."""
    return f"{_TIMER_PREFIX}{task_id}:{what}"


class ProgressReports:
    """The progress reports of the legs of ``schedule``, sent with ``envelope``'s ids."""

    def __init__(self, schedule: Schedule, envelope: Callable[[], dict[str, Any]]) -> None:
        self.schedule = schedule
        self._envelope = envelope
        self._timers: dict[str, float] = {}
        self.awarded_in: dict[str, str] = {}
        """Task id -> the auction of its committed award."""
        self.finished: dict[str, str] = {}
        """Task id -> the auction of the award under which it reported the task done."""
        self.reports: list[TaskProgress] = []
        """Every task report sent, to send again when a restarted auctioneer asks (``Resync``)."""
        self._synced: tuple[list[Leg], set[str]] | None = None
        """The legs (the same objects) and started tasks the armed timers were last made to
        match (:meth:`sync_timers`); ``None`` once a timer went, or before the first sync."""

    def on_timer(self, out: Outbox, timer: TimerFired, now: float) -> None:
        self._timers.pop(timer.name, None)
        self._synced = None
        if not timer.name.startswith(_TIMER_PREFIX):
            out.log("debug", "unknown_timer", name=timer.name)
            return
        task_id, _, what = timer.name[len(_TIMER_PREFIX) :].rpartition(":")
        leg = self.schedule.leg(task_id)
        if leg is None:
            return  # a timer of a task that finished or was dropped
        if what == "start":
            self._finish_before(out, task_id, now)
            self._start(out, leg, now)
        elif what == "done" and leg.finish_time <= now + TIME_TOLERANCE:
            self._complete_through(out, task_id, now)

    def _start(self, out: Outbox, leg: Leg, now: float) -> None:
        if leg.task_id in self.schedule.started:
            return
        self.schedule.mark_started(leg.task_id)
        # Report the planned instants: they are what the route shows, even if a live timer is late.
        self.report(out, leg, "started", leg.start_time, with_route=False)

    def _finish_before(self, out: Outbox, task_id: str, now: float) -> None:
        """Complete the legs before ``task_id`` that are due (timers at equal times, any order)."""
        index = self.schedule.index_of(task_id)
        if index:
            previous = self.schedule.legs[index - 1]
            if previous.finish_time <= now + TIME_TOLERANCE:
                self._complete_through(out, previous.task_id, now)

    def _complete_through(self, out: Outbox, task_id: str, now: float) -> None:
        for leg in list(self.schedule.legs):
            self._start(out, leg, now)
            if leg.task_id == task_id:
                break
        for leg in self.schedule.complete(task_id):
            self.report(out, leg, "done", leg.finish_time)

    def catch_up(self, out: Outbox, now: float) -> None:
        """Report legs whose times passed without their timer (a late live timer)."""
        for leg in list(self.schedule.legs):
            if leg.finish_time < now - TIME_TOLERANCE:
                self._complete_through(out, leg.task_id, now)
            elif leg.start_time < now - TIME_TOLERANCE:
                self._start(out, leg, now)
                break
            else:
                break

    def report(
        self,
        out: Outbox,
        leg: Leg,
        status: Literal["started", "done", "failed"],
        now: float,
        *,
        reason: str = "",
        with_route: bool = True,
    ) -> None:
        msg = TaskProgress(
            **self._envelope(),
            task_id=leg.task_id,
            status=status,
            time=now,
            reason=reason[:MAX_REASON_CHARS],
            route=leg.route if with_route else (),
            box_route=leg.box_route if with_route else (),
            meet_point=leg.job.meet_point,
            auction_id=self.awarded_in[leg.task_id],  # every leg comes from a committed award
        )
        out.actions.append(Send(to=AUCTIONEER_ID, message=msg))
        self.reports.append(msg)
        if status == "done":
            self.finished[leg.task_id] = msg.auction_id
            out.log("info", "task_done", task=leg.task_id, auction=msg.auction_id, time=now)

    def sync_timers(self, out: Outbox) -> None:
        """Arm the start and end timers of my legs as they are now, and cancel the others.

        Every event the robot handles ends here, and most change nothing: when the legs are
        the same objects (a leg is frozen: same times) and the same tasks have started as at
        the last sync, with no timer gone since, the timers already match."""
        legs, started = self.schedule.legs, self.schedule.started
        synced = self._synced
        if synced is not None and synced[0] == legs and synced[1] == started:
            return
        self._synced = (list(legs), set(started))
        wanted: dict[str, float] = {}
        for leg in self.schedule.legs:
            if leg.task_id not in self.schedule.started:
                wanted[timer_name(leg.task_id, "start")] = leg.start_time
            wanted[timer_name(leg.task_id, "done")] = leg.finish_time
        for name in sorted(set(self._timers) - set(wanted)):
            out.actions.append(CancelTimer(name=name))
            del self._timers[name]
        for name, at in wanted.items():
            if self._timers.get(name) != at:
                out.actions.append(StartTimer(name=name, at=at))
                self._timers[name] = at

    def answer_resync(self, out: Outbox, resync: Resync) -> int:
        """Tell a restarted auctioneer what this robot holds and finished, then send every task
        report again (it may have lost them in its restart; it drops the copies it has).
        Returns how many tasks the ``SyncReport`` names."""
        held = [
            Holding(
                task_id=leg.task_id,
                auction_id=self.awarded_in[leg.task_id],
                status="started" if leg.task_id in self.schedule.started else "committed",
            )
            for leg in self.schedule.legs
        ]
        held += [Holding(task_id=t, auction_id=a, status="done") for t, a in self.finished.items()]
        report = SyncReport(**self._envelope(), resync_term=resync.term, held=tuple(held))
        out.actions.append(Send(to=AUCTIONEER_ID, message=report))
        for sent in self.reports:
            again = sent.model_copy(update={"msg_id": self._envelope()["msg_id"], "resent": True})
            out.actions.append(Send(to=AUCTIONEER_ID, message=again))
        return len(held)
