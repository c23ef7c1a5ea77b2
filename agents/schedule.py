"""A robot's committed work as a timeline of legs, and where a new task fits best.

A *job* is what the robot promised to do for one task; a *leg* is that job timed: when the robot
leaves, when it finishes, and its timed route from the end of its previous leg.  Legs run back to
back in list order; a leg departs at ``max(previous finish, job.not_before)``.

Single-robot jobs (a visit, pushing a box alone) are *flexible*: inserting a task before them
delays them.  Two kinds of leg are *anchors* that nothing may be inserted before:

- a leg already started (the robot is on its way), and
- a pair leg (pushing with a helper, a rendezvous).  Its meeting point and meeting time are shared
  with the partner, who planned its own day around them; moving them would break the partner's
  plan.  So its meeting time never moves; only the approach to the meeting is re-planned when an
  earlier task is cancelled (the robot then waits longer at the meeting).  A new pair leg goes
  after the anchor: at the end of the committed work, or between flexible legs, which it then
  delays (:meth:`Schedule.insertion_at`, :mod:`agents.pair_insertion`).

Times are seconds on the market clock, distances metres, speeds m/s.  Speeds are physical: no
timed route is faster than the robot that drives it (a pushed box moves no faster than its
pusher, a team no faster than its slowest member; ``agents/tasks/push.py``).

Marginal cost of a new task at insertion position ``i`` (the price of a single bid):

- ``makespan`` (MiniMax): the robot's schedule end time after insertion (absolute, s);
- ``total-time`` (MiniSum): the increase of the sum of the finish times of the robot's tasks
  (the new task's finish plus the delay it causes to every later task, s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from agents.kinds import ClockPlan, NotPriced, pricing_for
from agents.routes import TIME_TOLERANCE, WAIT_NOISE, Geometry, Point, Route, TimedPoint, route_until
from meetpoint import GeometryError
from protocol.messages import Objective
from protocol.tasks import WireTask

Task = WireTask
Role = str
"""What a robot does for a task, one of its kind's ``ROLES`` (``protocol/tasks``): ``visit``;
``solo-push``; ``pusher`` reaches the box first and pushes it to the meeting, ``helper`` walks to
the meeting, both then push together; ``meet`` is one side of a rendezvous.  A kind's team roles
(``agents/kinds``) are the pair roles."""


_MAX_TIMED_JOBS = 1_000
"""Jobs (task, role) whose durations a schedule remembers; past this many, all are forgotten."""


_MAX_PLACES = 256
"""Departure places remembered per job; past this many, that job's are forgotten."""


_MAX_ANCHORS = 64
"""Remembered insertion anchors per version of a schedule (one per call time asked)."""


_Timings = dict[Point, tuple[float, Point]]
"""One job's remembered durations: departure place -> (seconds, where the job ends)."""


_TIE = 1e-9
"""Seconds within which two insertion costs count as a tie (float noise): the earlier position
wins it."""


_SUM_ROUNDING = 1e-10
"""Relative margin taken off a clock plus the float sum of the durations still to come, to make
it a certain lower bound of the re-timed clock at the end (each of the at most a few thousand
float additions of the re-timing, and of the sum, rounds by at most 2**-53 relative)."""


def _improves(key: tuple[float, float, int], best: tuple[float, float, int]) -> bool:
    """Whether the insertion cost ``key`` (main cost, other cost, position) beats ``best``."""
    return key[0] < best[0] - _TIE or (key[0] <= best[0] + _TIE and key[1:] < best[1:])


class MissedMeeting(ValueError):
    """A pair leg cannot reach its meeting by the agreed time from where the robot would start."""


class StaleInsertion(ValueError):
    """An insertion was computed against an older version of the schedule."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    """What a robot promised to do for ``task``, independent of when it starts.

    ``not_before`` (s) is the earliest departure (a task cannot start before it was awarded).
    Pair roles carry the shared ``meet_point`` (m) and ``meet_time`` (s); ``team`` lists the
    robots in plan order (the pusher first).  A team that moves together after meeting (a pair
    push) also carries ``team_speed`` (m/s), the speed it moves at (its kind's
    :meth:`~agents.kinds.KindPricing.team_speed` of the members' speeds): every member times its
    leg with the same number.
    """

    task: Task
    role: Role
    team: tuple[str, ...]
    not_before: float = 0.0
    meet_point: Point | None = None
    meet_time: float | None = None
    team_speed: float | None = None
    is_pair: bool = field(init=False, repr=False, compare=False)
    """Whether the role is one of its kind's team roles (a pair leg: an anchor); set once, as
    pricing asks it of every leg at every position."""

    def __post_init__(self) -> None:
        if self.role not in type(self.task).ROLES:
            raise ValueError(
                f"role {self.role!r} does not fit task {self.task.id!r} of kind {self.task.kind!r}"
            )
        hook = pricing_for(self.task.kind)
        object.__setattr__(self, "is_pair", self.role in hook.team_roles)  # frozen: set once here
        hook.check_job(self)
        if self.is_pair and (self.meet_point is None or self.meet_time is None):
            raise ValueError(f"role {self.role!r} needs meet_point and meet_time")

    @property
    def task_id(self) -> str:
        return self.task.id


def single_job(task: Task, robot: str, not_before: float) -> Job | None:
    """The job of doing ``task`` alone, or ``None`` if one robot cannot do it.

    It leaves no earlier than ``not_before`` (s), nor before the task's ``release_at``.
    """
    role = pricing_for(task.kind).solo_role(task)
    if role is None:
        return None
    return Job(task=task, role=role, team=(robot,), not_before=solo_not_before(task, not_before))


def solo_not_before(task: Task, not_before: float) -> float:
    """The departure floor (s) of :func:`single_job`: ``not_before``, or the task's release."""
    return max(not_before, task.release_at)


def can_do_alone(task: Task) -> bool:
    """Whether :func:`single_job` makes a job of ``task`` (one robot can do it)."""
    return pricing_for(task.kind).solo_role(task) is not None


@dataclass(frozen=True, slots=True, kw_only=True)
class Leg:
    """A job timed: departure ``start_time``, ``finish_time`` (s), and the robot's ``route``.

    ``route`` runs from the end of the previous leg (its finish time and place; an idle robot
    waits there) to this leg's end.  ``box_route`` is the box's timed route for a push the robot
    leads (alone, or as the pusher of a pair), from the moment the box starts moving.
    """

    job: Job
    start_time: float
    finish_time: float
    route: tuple[TimedPoint, ...]
    box_route: tuple[TimedPoint, ...] = ()

    @property
    def task_id(self) -> str:
        return self.job.task.id  # Job.task_id, inlined: asked of every leg by every call

    @property
    def end_position(self) -> Point:
        _, x, y = self.route[-1]
        return (x, y)


def job_duration(geo: Geometry, job: Job, speed: float, start: Point) -> tuple[float, Point]:
    """Seconds a flexible job takes from departure at ``start``, and where it ends."""
    return pricing_for(job.task.kind).solo_duration(geo, job, speed, start)


def job_end(job: Job) -> Point:
    """Where the flexible ``job`` leaves the robot (the place :func:`job_duration` returns)."""
    return pricing_for(job.task.kind).solo_end(job)


def build_leg(geo: Geometry, job: Job, speed: float, prev_time: float, prev_pos: Point) -> Leg:
    """Time ``job`` for a robot (``speed`` m/s) that ended its previous leg at ``prev_pos`` at
    ``prev_time``.  Raises :class:`MissedMeeting` if a pair leg cannot make its meeting, and
    ``meetpoint.GeometryError`` if a place is unreachable."""
    start = max(prev_time, job.not_before)
    route = Route(prev_time, prev_pos)
    route.wait_until(start)
    box_route = pricing_for(job.task.kind).walk(geo, job, speed, route)
    return Leg(job=job, start_time=start, finish_time=route.time, route=route.result(), box_route=box_route)


def leg_timing(
    geo: Geometry, job: Job, speed: float, prev_time: float, prev_pos: Point
) -> tuple[float, Point]:
    """``(finish_time, end_position)`` of :func:`build_leg` for a flexible ``job``, bit for bit,
    without building its route (:meth:`~agents.kinds.KindPricing.solo_clock`)."""
    return pricing_for(job.task.kind).solo_clock(geo, job, speed, prev_time, prev_pos)


def job_meeting(job: Job) -> tuple[Point, float]:
    """A team job's meeting point (m) and time (s)."""
    assert job.meet_point is not None and job.meet_time is not None  # checked in Job
    return job.meet_point, job.meet_time


def check_on_time(task_id: str, role: str, arrival: float, meet_time: float) -> None:
    """Raise :class:`MissedMeeting` if arriving at ``arrival`` (s) misses ``meet_time`` (s)."""
    if arrival > meet_time + TIME_TOLERANCE:
        raise MissedMeeting(
            f"task {task_id!r} ({role}): arrives at the meeting at {arrival:.6f} s, "
            f"after the agreed meeting time {meet_time:.6f} s"
        )


@dataclass(slots=True, kw_only=True, eq=False)
class Insertion:
    """The outcome of inserting ``job`` at position ``index`` of a schedule (not yet committed).

    ``start_time``/``finish_time`` (s) are the new leg's; ``makespan`` is the robot's schedule end
    after insertion (s); ``added_finish_time`` the increase of the sum of its tasks' finish times
    (s).  Most insertions priced are never committed, so a flexible job's leg is only timed here
    (:func:`leg_timing`) and :attr:`leg` builds it when first asked, to the same times; the legs
    after it are only timed too, and :meth:`Schedule.commit` builds them.

    Read-only by convention, not frozen: every best insertion priced makes one, and a frozen
    dataclass's ``__init__`` (a generic ``object.__setattr__`` per field) costs it about three
    times a plain one's.  Compared and hashed by identity.
    """

    job: Job
    index: int
    version: int
    makespan: float
    added_finish_time: float
    start_time: float
    finish_time: float
    departure: tuple[Geometry, float, float, Point]
    """What :func:`build_leg` takes besides the job: geometry, speed (m/s), and the end of the
    previous leg (s, m)."""
    built: Leg | None = field(default=None, repr=False, compare=False)

    @property
    def leg(self) -> Leg:
        """The new leg, built on first use (:func:`build_leg`, the times above to the bit)."""
        if self.built is None:
            geo, speed, t, here = self.departure
            self.built = build_leg(geo, self.job, speed, t, here)
        assert self.built is not None
        return self.built

    def cost(self, objective: Objective) -> float:
        """The marginal cost under ``objective`` (the price of a single bid), s."""
        return self.makespan if objective == "makespan" else self.added_finish_time


@dataclass(frozen=True, slots=True, kw_only=True)
class Removal:
    """What dropping a task did: the ``removed`` leg (cut at the time it stopped if it had
    started), the legs re-timed after it, and pair legs that can no longer make their meeting
    (dropped too, each with a reason)."""

    removed: Leg
    was_started: bool
    retimed: tuple[Leg, ...]
    missed: tuple[tuple[Leg, str], ...] = ()


@dataclass(frozen=True, slots=True, kw_only=True)
class _LegTimes:
    """What pricing reads of each leg of one version of a schedule (:meth:`Schedule._timing`)."""

    legs: tuple[Leg, ...]
    listed: list[Leg]
    """The same legs as a list, to compare with :attr:`Schedule.legs` without copying it."""
    not_before: list[float]
    finish: list[float]
    end: list[Point]
    pair: list[bool]
    departs: list[tuple[float, Point]]
    """Per position ``k >= 1``: the finish time (s) and end of ``legs[k - 1]``, where a job
    inserted there departs (entry 0 stands for the schedule's origin, read afresh)."""
    follow: list[tuple[float, float, float, Point] | None]
    """Per leg ``k >= 1`` once asked (``None`` until then): its departure floor, its
    :meth:`Schedule._follow` seconds, its finish time (s) and its end, what re-timing it after
    an insertion before it reads."""
    index: dict[str, int]
    """Task id -> the position of its first leg (:meth:`Schedule.index_of`)."""
    next_pair: list[int]
    """Per position ``k`` (and ``len(legs)``): the first pair leg at or after it (``len(legs)``
    if none), where re-timing the legs after an insertion stops."""
    memos: list[_Timings | None]
    """The :meth:`Schedule._memo` of each leg's job once asked (``None`` until then): an
    insertion at position ``k`` times ``legs[k]`` from where the new job ends."""
    rest: list[float | None]
    """Per leg ``k`` once asked (``None`` until then): the float sum of the :attr:`follow`
    seconds of legs ``k .. len(legs) - 1`` (``-inf`` if one is negative: no bound), and 0.0 at
    ``len(legs)`` (:meth:`Schedule._rest`)."""
    plans: list[ClockPlan | Literal[False] | None]
    """Per leg ``k >= 1`` once asked (``None`` until then): its kind's
    :meth:`~agents.kinds.KindPricing.solo_plan` departing where ``legs[k - 1]`` ends (``False``:
    a pair leg, or a kind with no plan), what :meth:`Schedule._insertion` re-times it by."""
    anchors: dict[tuple[float, bool], tuple[frozenset[str], int]] = field(default_factory=dict)
    """:meth:`Schedule.insertion_anchor` per (now, before_meetings), with the started legs it
    was found for."""


@dataclass(slots=True)
class Schedule:
    """The committed, unfinished legs of one robot (``speed`` m/s), in order.

    ``origin_time``/``origin_position``: where and when the last finished leg ended (at first,
    the robot's start).  ``version`` changes whenever the legs change, so a computed
    :class:`Insertion` can tell it is stale.
    """

    geometry: Geometry
    speed: float
    origin_position: Point
    origin_time: float = 0.0
    legs: list[Leg] = field(default_factory=list)
    version: int = 0
    started: set[str] = field(default_factory=set)
    before_meetings: bool = False
    """Whether a new job may go before a pair leg whose meeting it still lets the robot make
    (the meeting, and so everything after the pair leg, does not move): see
    :meth:`insertion_anchor`."""
    _tail: list[tuple[Job, Job, float, Point] | None] = field(default_factory=list, repr=False, compare=False)
    """Memo of :meth:`_follow`: entry ``k`` is the duration (s) and end of ``legs[k]`` after
    ``legs[k - 1]``, with both jobs, so a changed leg is never read from a stale entry."""
    _durations: dict[tuple[str, str], tuple[Task, _Timings]] = field(
        default_factory=dict, repr=False, compare=False
    )
    """Memo of :meth:`_duration`: (task id, role) -> (the task, its :meth:`_memo`)."""
    _timed: _LegTimes | None = field(default=None, repr=False, compare=False)
    """Memo of :meth:`_timing`, for the legs it names."""

    # ------------------------------------------------------------------ queries

    @property
    def end_time(self) -> float:
        """When the robot is free after its committed work (s); in the past if it is idle."""
        return self.legs[-1].finish_time if self.legs else self.origin_time

    @property
    def end_position(self) -> Point:
        """Where the robot is after its committed work (m)."""
        return self.legs[-1].end_position if self.legs else self.origin_position

    def availability(self, not_before: float) -> tuple[Point, float]:
        """Position and ready time after committed work, no earlier than ``not_before``."""
        return self.end_position, max(self.end_time, not_before)

    def index_of(self, task_id: str) -> int | None:
        return self._timing().index.get(task_id)

    def leg(self, task_id: str) -> Leg | None:
        i = self.index_of(task_id)
        return None if i is None else self.legs[i]

    def is_started(self, leg: Leg, now: float) -> bool:
        return leg.task_id in self.started or leg.start_time < now - TIME_TOLERANCE

    def anchor(self, now: float) -> int:
        """Index of the last leg nothing may be inserted before, or -1: a pair leg, or a leg that
        has departed by ``now`` (``start_time <= now``; inclusive, so a leg due to leave at the
        very instant an award arrives is not overtaken whichever of the two a driver runs first).
        """
        timed = self._timing()
        legs, pair, started = timed.legs, timed.pair, self.started
        for i in range(len(legs) - 1, -1, -1):
            leg = legs[i]
            if pair[i] or leg.job.task.id in started or leg.start_time <= now + TIME_TOLERANCE:
                return i
        return -1

    def insertion_anchor(self, now: float) -> int:
        """Index of the last leg a new job may not go before: :meth:`anchor`, or with
        ``before_meetings`` only a leg that has departed by ``now`` (a pair leg's meeting time is
        then a deadline the legs before it must keep; a position that breaks it is infeasible).

        Remembered per ``now`` for the legs as they are, while the started legs are the same:
        every task priced in one call asks it again."""
        timed = self._timing()
        key = (now, self.before_meetings)
        known = timed.anchors.get(key)
        if known is not None and known[0] == self.started:
            return known[1]
        if not self.before_meetings:
            found = self.anchor(now)
        else:
            found = -1
            legs, started = self.legs, self.started
            for i in range(len(legs) - 1, -1, -1):
                leg = legs[i]
                if leg.job.task.id in started or leg.start_time <= now + TIME_TOLERANCE:
                    found = i
                    break
        if len(timed.anchors) < _MAX_ANCHORS:
            timed.anchors[key] = (frozenset(self.started), found)
        return found

    def insertion_positions(self, now: float) -> range:
        """Where a new job may go at time ``now``: after the insertion anchor, up to the end."""
        return range(self.insertion_anchor(now) + 1, len(self.legs) + 1)

    def _previous_end(self, index: int) -> tuple[float, Point]:
        if index == 0:
            return self.origin_time, self.origin_position
        prev = self.legs[index - 1]
        return prev.finish_time, prev.end_position

    def _follow(self, k: int) -> tuple[float, Point]:
        """:func:`job_duration` of ``legs[k]`` (k >= 1) departing where ``legs[k - 1]``'s job ends.

        A flexible job ends at a fixed place (the visit's location, the push's goal), so this
        does not depend on where an inserted task goes: every insertion position of every task
        priced against this schedule reads the same value, computed once.
        """
        prev, job = self.legs[k - 1].job, self.legs[k].job
        if len(self._tail) < len(self.legs):
            self._tail.extend([None] * (len(self.legs) - len(self._tail)))
        entry = self._tail[k]
        if entry is None or entry[0] is not prev or entry[1] is not job:
            duration, end = job_duration(self.geometry, job, self.speed, job_end(prev))
            entry = (prev, job, duration, end)
            self._tail[k] = entry
        return entry[2], entry[3]

    def _rest(self, timed: _LegTimes, k: int) -> float:
        """:attr:`_LegTimes.rest` of leg ``k``, filled back from the last one known (and the
        :attr:`_LegTimes.follow` of those legs not re-timed yet)."""
        rest, follow = timed.rest, timed.follow
        m = k
        while rest[m] is None:
            m += 1
        total = rest[m]
        assert total is not None  # rest[len(legs)] is 0.0
        for j in range(m - 1, k - 1, -1):
            step = follow[j]
            if step is None:  # a seeded scan may leave a position before re-timing it
                seconds, end = self._follow(j)
                step = follow[j] = (timed.not_before[j], seconds, timed.finish[j], end)
            seconds = step[1]
            total = total + seconds if seconds >= 0.0 else -math.inf
            rest[j] = total
        return total

    def _duration(self, job: Job, start: Point) -> tuple[float, Point]:
        """:func:`job_duration` of the flexible ``job`` departing ``start``, memoised: it depends
        on the task, the role and the place only (``KindPricing.solo_duration``), and every round
        prices the same open tasks from the same few places of this schedule."""
        memo = self._memo(job)
        found = memo.get(start)
        return self._time_from(memo, job, start) if found is None else found

    def _memo(self, job: Job) -> _Timings:
        """The remembered :func:`job_duration` of ``job`` by departure place, ``(s, end)`` each:
        one dictionary per task and role, so pricing looks a place up without building a key;
        a new task object under a known id starts afresh."""
        key = (job.task.id, job.role)
        found = self._durations.get(key)
        if found is None or found[0] is not job.task:
            if len(self._durations) >= _MAX_TIMED_JOBS:
                self._durations.clear()  # forgotten values are recomputed the same
            found = self._durations[key] = (job.task, {})
        return found[1]

    def _time_from(self, memo: _Timings, job: Job, start: Point) -> tuple[float, Point]:
        """:func:`job_duration` of ``job`` from ``start``, kept in ``memo`` (its :meth:`_memo`)."""
        found = job_duration(self.geometry, job, self.speed, start)
        if len(memo) >= _MAX_PLACES:
            memo.clear()
        memo[start] = found
        return found

    def _first_pricing(self, job: Job, memo: _Timings, indices: Sequence[int], timed: _LegTimes) -> None:
        """For a flexible ``job`` never timed from anywhere (its ``memo`` is empty): ask its kind
        for its durations from every position's departure place in one call, and for those of
        the legs it would delay first from where it ends, one call per kind
        (:meth:`~agents.kinds.KindPricing.solo_durations`, ``durations_from``): the same values
        as one by one.  A start where one raises is left to the re-timing, which raises the same
        error at the same position."""
        ends, legs, next_pair = timed.end, timed.legs, timed.next_pair
        starts = list(dict.fromkeys(self.origin_position if i == 0 else ends[i - 1] for i in indices))
        if len(starts) > 1:  # one start: the re-timing's own look-up costs the same
            found = pricing_for(job.task.kind).solo_durations(self.geometry, job, self.speed, starts)
            for start, timing in zip(starts, found, strict=True):
                if timing is not None:
                    memo[start] = timing
        delays = [legs[i].job for i in indices if i < next_pair[i]]
        if len(delays) < 2:
            return  # no kind with two legs to time from there
        try:
            end = job_end(job)
        except NotPriced:
            return  # a kind with no fixed end: the re-timing times each leg as it goes
        by_kind: dict[str, list[Job]] = {}
        for later in delays:
            by_kind.setdefault(later.task.kind, []).append(later)
        for kind, jobs in by_kind.items():
            if len(jobs) > 1:
                found = pricing_for(kind).durations_from(self.geometry, jobs, self.speed, end)
                for later, timing in zip(jobs, found, strict=True):
                    if timing is not None:
                        memo = self._memo(later)
                        if len(memo) >= _MAX_PLACES:
                            memo.clear()
                        memo[end] = timing

    def _timing(self) -> _LegTimes:
        """Per leg: its departure floor, finish time (s), whether it is a pair leg, and (filled
        on demand) its :meth:`_follow`, for the legs as they are now: made once per change of
        the schedule, read by every insertion position of every task priced."""
        timed = self._timed
        if timed is None or timed.listed != self.legs:
            legs = tuple(self.legs)
            finish = [leg.finish_time for leg in legs]
            end = [leg.end_position for leg in legs]
            timed = _LegTimes(
                legs=legs,
                listed=list(legs),
                not_before=[leg.job.not_before for leg in legs],
                finish=finish,
                end=end,
                pair=[leg.job.is_pair for leg in legs],
                departs=[(self.origin_time, self.origin_position), *zip(finish, end, strict=True)],
                follow=[None] * len(legs),
                index={},
                next_pair=[len(legs)] * (len(legs) + 1),
                rest=[*([None] * len(legs)), 0.0],
                memos=[None] * len(legs),
                plans=[None] * len(legs),
            )
            for i in range(len(legs) - 1, -1, -1):  # the first leg of a task id wins
                timed.index[legs[i].job.task.id] = i
                timed.next_pair[i] = i if timed.pair[i] else timed.next_pair[i + 1]
            self._timed = timed
        return timed

    def _cheap_costs(self, job: Job, index: int) -> tuple[float, float]:
        """(makespan, added finish time) of inserting ``job`` at ``index`` from durations alone;
        ``inf`` when it would make the robot miss a later pair leg's meeting."""
        return self._position_costs(job, (index,))[0]

    def _position_costs(
        self, job: Job, indices: Sequence[int], choosing_makespan: bool = False
    ) -> list[tuple[float, float]]:
        """:meth:`_cheap_costs` at each of ``indices`` (one pass over the memos for them all);
        ``choosing_makespan`` as in :meth:`_scan`."""
        return self._scan(job, indices, choosing_makespan)[0]

    def _scan(
        self, job: Job, indices: Sequence[int], choosing_makespan: bool = False
    ) -> tuple[list[tuple[float, float]], tuple[float, float, int] | None]:
        """:meth:`_cheap_costs` at each of ``indices`` (one pass over the memos for them all),
        and where it prunes (below) the key ``(makespan, added, index)`` it chose: the one
        :meth:`best_insertion` would choose among these costs (``None`` where it does not prune).

        The same arithmetic, in the same order, as re-timing each later leg with
        ``max(t, not_before) + duration``: ``max`` keeps ``t`` unless the floor is later.

        ``choosing_makespan``: for :meth:`best_insertion` under ``makespan``, which chooses among
        ``indices`` in order (:func:`_improves`).  Where no pair leg is at or after the first
        index (nothing can be missed), a position stops being re-timed once its clock is above
        the makespan of the position chosen so far by more than the tie margin: the clock never
        goes back, so it could not be chosen; it costs ``(inf, inf)``.  A position is also left
        right after the first leg it delays when a certain lower bound of its final clock is
        above that limit: every later leg takes its :attr:`_LegTimes.follow` seconds (>= 0) and
        waits for nothing, at best, so the clock ends no earlier than its value there plus the
        sum of those seconds, less :data:`_SUM_ROUNDING` (:meth:`_rest`).  Only a position the
        re-timing would also stop is left: its clock could only end above the limit.

        Before any position is chosen, the limit is that of the last position (the end of the
        schedule, the cheapest to time) plus twice the tie margin (:meth:`_seeded_limit`): the
        positions it stops could not have been chosen in the end, and the first position kept
        beats each of them by more than the tie margin (checked: if it does not, the scan runs
        again without that limit), so the choice among the others is the same.
        """
        timed = self._timing()
        n = len(timed.legs)
        mine = self._memo(job)
        if not mine and not job.is_pair:
            self._first_pricing(job, mine, indices, timed)
        prune = choosing_makespan and bool(indices) and not job.is_pair and timed.next_pair[indices[0]] == n
        if prune and len(indices) > 1 and indices[-1] == n:
            seeded = self._scan_positions(
                job, mine, indices, timed, True, self._seeded_limit(job, mine, timed)
            )
            if seeded is not None:
                return seeded
        found = self._scan_positions(job, mine, indices, timed, prune, math.inf)
        assert found is not None  # only a seeded scan gives up
        return found

    def _seeded_limit(self, job: Job, mine: _Timings, timed: _LegTimes) -> float:
        """The clock (s) of ``job`` appended at the end of the schedule, plus twice the tie
        margin: the limit a makespan scan starts with (:meth:`_scan`)."""
        n = len(timed.legs)
        t, here = timed.departs[n] if n else (self.origin_time, self.origin_position)
        timing = mine.get(here)
        duration, _ = self._time_from(mine, job, here) if timing is None else timing
        return max(t, job.not_before) + duration + 2.0 * _TIE

    def _scan_positions(
        self,
        job: Job,
        mine: _Timings,
        indices: Sequence[int],
        timed: _LegTimes,
        prune: bool,
        seed: float,
    ) -> tuple[list[tuple[float, float]], tuple[float, float, int] | None] | None:
        """:meth:`_scan` with ``prune`` decided and its limit before a position is chosen
        (``seed``, s; ``inf``: none); ``None`` where a finite ``seed`` cannot be shown not to
        change the choice."""
        legs = timed.legs
        n = len(legs)
        not_before, finish, departs, follow, next_pair, memos = (
            timed.not_before,
            timed.finish,
            timed.departs,
            timed.follow,
            timed.next_pair,
            timed.memos,
        )
        floor0 = job.not_before
        out: list[tuple[float, float]] = []
        best: tuple[float, float, int] | None = None
        limit = seed  # stays inf without prune
        rest = timed.rest
        for index in indices:
            t, here = departs[index] if index else (self.origin_time, self.origin_position)
            timing = mine.get(here)  # _duration, inlined: the hot path
            duration, here = self._time_from(mine, job, here) if timing is None else timing
            if floor0 > t:
                t = floor0
            t += duration
            added = t
            stop = next_pair[index]  # the flexible legs index .. stop - 1 are re-timed
            if index < stop:  # the first departs where the new job ends
                memo = memos[index]
                if memo is None:
                    memo = memos[index] = self._memo(legs[index].job)
                timing = memo.get(here)
                duration, here = self._time_from(memo, legs[index].job, here) if timing is None else timing
                floor = not_before[index]
                if floor > t:
                    t = floor
                t += duration
                added += t - finish[index]
                if limit != math.inf and t >= 0.0:  # pruning, and a limit
                    least = rest[index + 1]
                    if least is None:
                        least = self._rest(timed, index + 1)
                    if (t + least) * (1.0 - _SUM_ROUNDING) > limit:
                        out.append((math.inf, math.inf))
                        continue
                for k in range(index + 1, stop):
                    if t > limit:
                        break
                    step = follow[k]
                    if step is None:
                        seconds, end = self._follow(k)
                        step = follow[k] = (not_before[k], seconds, finish[k], end)
                    floor, duration, done, here = step
                    if floor > t:
                        t = floor
                    t += duration
                    added += t - done
            if prune:
                if t > limit:
                    out.append((math.inf, math.inf))
                    continue
                key = (t, added, index)
                if best is None:
                    if out and not t < seed - _TIE:
                        return None  # the seed stopped a position this one may not beat
                    best, limit = key, t + _TIE
                elif _improves(key, best):
                    best, limit = key, key[0] + _TIE
            if stop == n:
                out.append((t, added))
                continue
            # A pair leg's meeting does not move: if the robot still makes it, nothing from
            # there on changes (same finish, same place); if not, this position is out.
            try:
                build_leg(self.geometry, legs[stop].job, self.speed, t, here)
            except (MissedMeeting, GeometryError):
                out.append((math.inf, math.inf))
            else:
                out.append((finish[-1], added))
        return out, best

    def insertion_at(self, job: Job, index: int, now: float) -> Insertion:
        """Insert ``job`` at position ``index`` (must be after the anchor), re-timing the flexible
        legs after it.  A pair job keeps its meeting: raises :class:`MissedMeeting` if it cannot
        make it from the end of the leg before ``index``."""
        if self.index_of(job.task_id) is not None:
            raise ValueError(f"task {job.task_id!r} is already in the schedule")
        allowed = self.insertion_positions(now)
        if index not in allowed:
            raise ValueError(f"cannot insert {job.task_id!r} at position {index}: allowed {list(allowed)}")
        return self._insertion(job, index)

    def _insertion(self, job: Job, index: int) -> Insertion:
        """:meth:`insertion_at` without its checks: the new leg built, the later legs timed.

        A flexible leg with a clock plan (:meth:`_plan`) is re-timed by it, written out
        (:func:`agents.kinds.plan_clock`, the same arithmetic in the same order); any other by
        :func:`leg_timing` or :func:`build_leg`.  Once the clock and place a leg departs from
        are those it departs from now, the legs from there on are timed as they are (each was
        built from the one before it: the same inputs give the same bits), so their finish times
        are read, not re-timed."""
        timed = self._timing()
        t0, here0 = timed.departs[index] if index else (self.origin_time, self.origin_position)
        first: Leg | None = None
        if job.is_pair:  # built now: it raises MissedMeeting if it cannot make its meeting
            first = build_leg(self.geometry, job, self.speed, t0, here0)
            t, here = first.finish_time, first.end_position
        else:
            t, here = leg_timing(self.geometry, job, self.speed, t0, here0)
        start, finish = max(t0, job.not_before), t
        finishes = [t]
        legs, pair, geo, speed = timed.legs, timed.pair, self.geometry, self.speed
        ends, done, not_before, plans = timed.end, timed.finish, timed.not_before, timed.plans
        n = len(legs)
        for k in range(index, n):
            if k > index:
                place = ends[k - 1]
                if here is place or here == place:
                    if t == done[k - 1]:  # departs as it does now: the rest is as it is
                        finishes += done[k:]
                        break
                    plan = plans[k]
                    if plan is None:
                        plan = self._plan(timed, k)
                    if plan is not False:  # plan_clock, written out
                        floor = not_before[k]
                        if floor > t + WAIT_NOISE:
                            t = floor
                        for seconds in plan[0]:
                            t += seconds
                        stay = t + plan[2]
                        if stay > t + WAIT_NOISE:
                            t = stay
                        here = plan[1]
                        finishes.append(t)
                        continue
            later = legs[k].job
            if pair[k]:  # keeps its meeting, or raises MissedMeeting
                leg = build_leg(geo, later, speed, t, here)
                t, here = leg.finish_time, leg.end_position
            else:
                t, here = leg_timing(geo, later, speed, t, here)
            finishes.append(t)
        added = sum(finishes) - sum(done[index:])
        return Insertion(
            job=job,
            index=index,
            version=self.version,
            makespan=finishes[-1],
            added_finish_time=added,
            start_time=start if first is None else first.start_time,
            finish_time=finish,
            departure=(self.geometry, self.speed, t0, here0),
            built=first,
        )

    def _plan(self, timed: _LegTimes, k: int) -> ClockPlan | Literal[False]:
        """:attr:`_LegTimes.plans` of leg ``k`` (k >= 1), asked of its kind now."""
        job = timed.legs[k].job
        found = None
        if not timed.pair[k]:
            found = pricing_for(job.task.kind).solo_plan(self.geometry, job, self.speed, timed.end[k - 1])
        plan: ClockPlan | Literal[False] = False if found is None else found
        timed.plans[k] = plan
        return plan

    def best_insertion(self, job: Job, objective: Objective, now: float) -> Insertion:
        """The insertion of ``job`` with the least marginal cost under ``objective``.

        Ties go to the smaller cost under the other objective, then to the earlier position.
        Raises ``meetpoint.GeometryError`` if the task's places are unreachable.
        """
        if self.index_of(job.task_id) is not None:
            raise ValueError(f"task {job.task_id!r} is already in the schedule")
        positions = self.insertion_positions(now)
        costs, chosen = self._scan(job, positions, choosing_makespan=objective == "makespan")
        if chosen is not None:
            # the scan pruned: it chose among the positions as the loop below would, and with
            # no pair leg from the first position on, the insertion cannot miss a meeting
            return self._insertion(job, chosen[2])
        best: tuple[float, float, int] | None = None
        keys: list[tuple[float, float, int]] = []
        for index, (makespan, added) in zip(positions, costs, strict=True):
            key = (makespan, added, index) if objective == "makespan" else (added, makespan, index)
            keys.append(key)
            if best is None or _improves(key, best):
                best = key
        assert best is not None  # the end of the schedule is always a position
        try:
            return self._insertion(job, best[2])
        except MissedMeeting:
            # float noise at a meeting's deadline: the next best place that keeps every meeting
            for key in sorted(k for k in keys if k != best and math.isfinite(k[0])):
                try:
                    return self._insertion(job, key[2])
                except MissedMeeting:
                    continue
            raise

    # ------------------------------------------------------------------ changes

    def commit(self, insertion: Insertion) -> None:
        """Make ``insertion`` part of the schedule (raises :class:`StaleInsertion`)."""
        if insertion.version != self.version:
            raise StaleInsertion(
                f"insertion of {insertion.job.task_id!r} was computed for schedule version "
                f"{insertion.version}, the schedule is at version {self.version}"
            )
        leg = insertion.leg
        legs = [leg]
        for later in self.legs[insertion.index :]:
            leg = build_leg(self.geometry, later.job, self.speed, leg.finish_time, leg.end_position)
            legs.append(leg)
        self.legs[insertion.index :] = legs
        self.version += 1

    def plan_pair_leg(self, job: Job) -> Leg:
        """Time the pair ``job`` after all committed work (raises :class:`MissedMeeting`)."""
        if not job.is_pair:
            raise ValueError(f"job {job.task_id!r} ({job.role}) is not a pair job")
        if self.index_of(job.task_id) is not None:
            raise ValueError(f"task {job.task_id!r} is already in the schedule")
        return build_leg(self.geometry, job, self.speed, self.end_time, self.end_position)

    def append_pair(self, job: Job) -> Leg:
        """Append the pair ``job`` after all committed work (raises :class:`MissedMeeting`)."""
        leg = self.plan_pair_leg(job)
        self.legs.append(leg)
        self.version += 1
        return leg

    def mark_started(self, task_id: str) -> None:
        self.started.add(task_id)

    def complete(self, task_id: str) -> list[Leg]:
        """Finish every leg up to and including ``task_id``'s; returns them in order."""
        index = self.index_of(task_id)
        if index is None:
            return []
        done = self.legs[: index + 1]
        del self.legs[: index + 1]
        last = done[-1]
        self.origin_time, self.origin_position = last.finish_time, last.end_position
        for leg in done:
            self.started.discard(leg.task_id)
        self.version += 1
        return done

    def remove(self, task_id: str, now: float) -> Removal | None:
        """Drop ``task_id``; a started leg stops where the robot is at ``now``.

        The legs after it are re-timed (flexible ones move earlier; pair ones keep their meeting
        and wait longer, or are dropped as missed if the new approach would be late).
        Returns ``None`` if the task is not in the schedule.
        """
        index = self.index_of(task_id)
        if index is None:
            return None
        leg = self.legs[index]
        started = self.is_started(leg, now)
        removed = leg
        if started:
            if index != 0:
                raise RuntimeError(
                    f"task {task_id!r} started while earlier legs are unfinished: complete them first"
                )
            route = route_until(leg.route, now)
            _, x, y = route[-1]
            if len(route) > 1 and not self.geometry.world.is_free((x, y)):
                # Float noise put the stopping point a hair inside an obstacle's margin, where no
                # path may start: stop at the last waypoint passed instead (waiting there).
                _, x, y = route[-2]
                route = (*route[:-1], (route[-1][0], x, y))
            box = leg.box_route
            box_cut = route_until(box, now) if box and box[0][0] <= now else ()
            removed = Leg(
                job=leg.job,
                start_time=leg.start_time,
                finish_time=max(now, leg.start_time),
                route=route,
                box_route=box_cut,
            )
            self.origin_time, self.origin_position = max(now, self.origin_time), (x, y)
        del self.legs[index]
        self.started.discard(task_id)
        retimed, missed = self._retime_from(index)
        self.version += 1
        return Removal(removed=removed, was_started=started, retimed=retimed, missed=missed)

    def _retime_from(self, index: int) -> tuple[tuple[Leg, ...], tuple[tuple[Leg, str], ...]]:
        t, here = self._previous_end(index)
        kept: list[Leg] = []
        missed: list[tuple[Leg, str]] = []
        for old in self.legs[index:]:
            try:
                leg = build_leg(self.geometry, old.job, self.speed, t, here)
            except MissedMeeting as exc:
                missed.append((old, str(exc)))
                continue
            kept.append(leg)
            t, here = leg.finish_time, leg.end_position
        self.legs[index:] = kept
        for leg, _ in missed:
            self.started.discard(leg.task_id)
        return tuple(kept), tuple(missed)
