"""The conformance rules: what a robot agent must do, each with its scenario, script and check.

A rule is one entry of :data:`RULES`: an ``id``, a one-line ``description``, the ``scenario`` its
run uses (:mod:`.scenarios`), the raw robots the runner drives in it, a ``script`` (what the runner
does while the market runs: invite, forge, signal) and a ``check`` of the
:class:`~launch_scripts.testing.conformance.stage.Record` that gives a :class:`Verdict`:

- ``pass``: the run exercised the rule and the agent kept it;
- ``fail``: it broke it; the evidence says where (frame, market time, value);
- ``blocked``: the run never reached what the rule checks (no award to acknowledge, say),
  because of what another rule reports; not a pass.

Checks read what the read-only watcher saw on the hub, the auctioneer's refusals and results, and
the agent processes' exit codes; never the agent's own log (its format is its own).  Prices are
recomputed with the project's pricing (:func:`agents.pricing.quote_single`), routes checked with
:mod:`launch_scripts.evaluation.route_check`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from launch_scripts.testing.conformance import scenarios as sc
from protocol import keys
from protocol.authority import message_id
from protocol.messages import (
    AUCTIONEER_ID,
    Award,
    AwardAck,
    Bids,
    CallForBids,
    CancelTask,
    PlanSummary,
    RobotState,
    TaskProgress,
    TeamInvite,
    TeamReply,
    TradeCall,
    TradeQuote,
)

if TYPE_CHECKING:
    from agents.routes import Geometry
    from launch_scripts.testing.conformance.stage import Record, Seen, Stage
    from protocol.messages import Task

Status = Literal["pass", "fail", "blocked"]
TOLERANCE = 1e-6
"""Relative (and absolute, in s) difference between a recomputed and a bid price or time that
still counts as the same number."""
ARRIVAL_TOLERANCE = 1e-6
"""How far (m) a visit's route may end from the task's location."""
WAIT = 15.0
"""Wall seconds a script waits for the agent to reach the point where it acts."""
AT_WORK_WAIT = 1.0
"""Wall seconds the SIGTERM script waits for the agent to be at work before signalling anyway
(a robot that wins nothing must still be signalled while the market runs)."""


@dataclass(frozen=True, slots=True)
class Verdict:
    status: Status
    evidence: tuple[str, ...] = ()


def passed() -> Verdict:
    return Verdict("pass")


def failed(evidence: Iterable[str]) -> Verdict:
    return Verdict("fail", tuple(evidence))


def blocked(why: str) -> Verdict:
    return Verdict("blocked", (why,))


def _no_script(stage: Stage) -> None:
    """Nothing: the market runs its course."""


@dataclass(frozen=True, slots=True)
class Rule:
    """One rule: see the module docstring."""

    id: str
    description: str
    scenario: str
    check: Callable[[Record], Verdict]
    script: Callable[[Stage], None] = _no_script
    raw_robots: tuple[str, ...] = ()
    keeps_state: bool = False
    """The auctioneer keeps its market in a state file (one it can be restarted from)."""


# ---------------------------------------------------------------------------- helpers


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=TOLERANCE, abs_tol=TOLERANCE)


def _at(rec: Record, seen: Seen) -> str:
    market = rec.market(seen.wall)
    return f"market {market:.3f} s" if market is not None else "before the clock"


def _xy(point: Iterable[float]) -> tuple[float, float]:
    x, y = point
    return (float(x), float(y))


def _refused(
    rec: Record, robot: str, kinds: Iterable[str] | None = None, since: float = -math.inf
) -> list[str]:
    """The auctioneer's refusals of ``robot``'s frames (of ``kinds``; logged at or after Unix time
    ``since``), as evidence."""
    wanted = None if kinds is None else set(kinds)
    return [
        f"the auctioneer refused its {line.get('kind')} ({line.get('reason')}: {line.get('detail')})"
        for line in rec.refusals(robot)
        if (wanted is None or line.get("kind") in wanted) and float(line.get("wall", 0.0)) >= since
    ]


def _no_award(robot: str) -> Verdict:
    return blocked(f"{robot} was awarded nothing, so there is nothing to acknowledge (see bids-in-window)")


def _cap(evidence: list[str], limit: int = 6) -> list[str]:
    if len(evidence) <= limit:
        return evidence
    return [*evidence[:limit], f"... and {len(evidence) - limit} more"]


def _verdict(evidence: list[str], exercised: bool, why_not: str) -> Verdict:
    if evidence:
        return failed(_cap(evidence))
    return passed() if exercised else blocked(why_not)


def _taking_cancels(rec: Record, robot: str) -> list[tuple[Seen, CancelTask]]:
    """The cancels sent to ``robot`` that took a task from it: those not sent in answer to its own
    ``failed`` report of the task (the auctioneer withdraws a task its holder reports failed, with
    a cancel; that one takes nothing the robot still meant to do)."""
    failures: dict[str, list[float]] = {}
    for seen, report in rec.sent_by(robot, TaskProgress):
        if report.status == "failed":
            failures.setdefault(report.task_id, []).append(seen.wall)
    return [
        (seen, cancel)
        for seen, cancel in rec.sent_to(robot, CancelTask)
        if not any(wall <= seen.wall for wall in failures.get(cancel.task_id, ()))
    ]


# ---------------------------------------------------------------------------- announces


def check_announces(rec: Record) -> Verdict:
    evidence: list[str] = []
    for robot in rec.agents:
        key = keys.robot_alive_key(rec.swarm, robot)
        if not any(up for _, up in rec.token_changes(key)):
            evidence.append(f"{robot} declared no liveliness token on {key}")
        states = rec.of(RobotState, sender=robot, recipient=AUCTIONEER_ID)
        if not states:
            evidence.append(f"{robot} sent no robot_state to {keys.auctioneer_inbox_key(rec.swarm, robot)}")
            continue
        state = states[0][1]
        spec = rec.scenario.robot(robot)
        where = _xy(spec.position)
        if state.robot != robot:
            evidence.append(f"{robot}'s robot_state names robot {state.robot!r}")
        if not (_close(state.position[0], where[0]) and _close(state.position[1], where[1])):
            evidence.append(f"{robot} says it starts at {state.position}; the scenario puts it at {where}")
        if not _close(state.speed, spec.speed):
            evidence.append(
                f"{robot} says its speed is {state.speed} m/s; the scenario says {spec.speed} m/s"
            )
        if not state.available:
            evidence.append(f"{robot} announced itself unavailable")
        if not any(line.get("robot") == robot for line in rec.log_events("robot_joined")):
            evidence.append(f"the auctioneer never counted {robot} as joined")
        evidence += _refused(rec, robot, ["robot_state"])
    return _verdict(evidence, True, "")


# ---------------------------------------------------------------------------- bids


def check_bids_in_window(rec: Record) -> Verdict:
    calls: dict[str, tuple[float, CallForBids]] = {}
    for seen, cfb in rec.sent_to(None, CallForBids):
        calls.setdefault(cfb.auction_id, (seen.wall, cfb))
    call_tasks = rec.call_tasks()
    evidence: list[str] = []
    for robot in rec.agents:
        bids = rec.bids_by(robot)
        if not bids:
            evidence.append(f"{robot} sent no bid in {len(calls)} calls for bids, for tasks it can reach")
        for seen, frame, bid in bids:
            call = calls.get(frame.auction_id)
            if call is None or call[0] > seen.wall:
                evidence.append(
                    f"{robot} bid in auction {frame.auction_id!r}, never announced ({_at(rec, seen)})"
                )
                continue
            if bid.task_id not in {t.id for t in call_tasks.get(frame.auction_id, ())}:
                evidence.append(
                    f"{robot} bid for {bid.task_id!r} in {frame.auction_id!r}, which did not announce it"
                )
            market = rec.market(seen.wall)
            if market is not None and market > call[1].deadline:
                evidence.append(
                    f"{robot}'s bid for {bid.task_id!r} in {frame.auction_id!r} reached the hub at market "
                    f"{market:.3f} s, after the deadline {call[1].deadline:.3f} s"
                )
        evidence += _refused(rec, robot, ["bids"])
    return _verdict(evidence, True, "")


# ---------------------------------------------------------------------------- prices


def check_prices(rec: Record) -> Verdict:
    """Single-robot bids made while the robot held nothing, recomputed from its last reported
    state with the project's pricing: the plan starts no earlier than the deadline and its
    reported availability, and finish and price are what that state gives."""
    from agents.pricing import NoBid, quote_single
    from agents.routes import Geometry
    from agents.schedule import Schedule

    geometry = Geometry(rec.scenario.world)
    calls = {cfb.auction_id: cfb for _, cfb in rec.sent_to(None, CallForBids)}
    call_tasks = rec.call_tasks()
    evidence: list[str] = []
    checked = 0
    for robot in rec.agents:
        first_award = min((s.wall for s, _ in rec.sent_to(robot, Award)), default=math.inf)
        states = rec.of(RobotState, sender=robot, recipient=AUCTIONEER_ID)
        for seen, frame, bid in rec.bids_by(robot):
            call = calls.get(frame.auction_id)
            state = next((m for s, m in reversed(states) if s.wall <= seen.wall), None)
            if seen.wall >= first_award or call is None or state is None or bid.plan.robots != (robot,):
                continue
            task = next((t for t in call_tasks.get(call.auction_id, ()) if t.id == bid.task_id), None)
            if task is None:
                continue
            checked += 1
            plan = bid.plan
            what = f"{robot}'s bid for {bid.task_id!r} in {frame.auction_id!r}"
            if plan.start_time < call.deadline - TOLERANCE or plan.start_time < state.ready_at - TOLERANCE:
                evidence.append(
                    f"{what} starts at {plan.start_time:.6g} s, before the deadline {call.deadline:.6g} s "
                    f"or its reported ready_at {state.ready_at:.6g} s"
                )
                continue
            schedule = Schedule(geometry=geometry, speed=state.speed, origin_position=state.position)
            schedule.origin_time = state.ready_at
            try:
                quote = quote_single(
                    schedule, task, robot, call.objective, now=plan.start_time, earliest_start=plan.start_time
                )
            except NoBid as exc:
                evidence.append(f"{what}: the project's pricing would not bid ({exc})")
                continue
            if not (_close(quote.finish_time, plan.finish_time) and _close(quote.price, bid.price)):
                evidence.append(
                    f"{what}: price {bid.price:.6g} s, finish {plan.finish_time:.6g} s; from its state "
                    f"(at {state.position}, {state.speed} m/s, ready {state.ready_at:.6g} s) and start "
                    f"{plan.start_time:.6g} s: price {quote.price:.6g} s, finish {quote.finish_time:.6g} s"
                )
    return _verdict(evidence, checked > 0, "no single-robot bid before the first award to recompute")


# ---------------------------------------------------------------------------- invitations

INVITER = "r0"


def script_invite(stage: Stage) -> None:
    """``r0`` joins, and invites the agent to the pair task of the first call for bids."""
    me = stage.raw[INVITER]
    spec = stage.scenario.robot(INVITER)
    me.clock()
    me.send(
        RobotState(**me.envelope(), robot=INVITER, position=_xy(spec.position), speed=spec.speed, ready_at=0)
    )
    call = me.expect("call_for_bids", timeout=WAIT)
    for robot in stage.agent_ids:
        invite = TeamInvite(
            **me.envelope(),
            auction_id=call.auction_id,
            tasks=(call.tasks[0].id,),
            partner=robot,
            speed=spec.speed,
        )
        me.send(invite, to=robot)
    stage.notes.append(f"{INVITER} invited {', '.join(stage.agent_ids)} in {call.auction_id}")


def check_invitations(rec: Record) -> Verdict:
    invites = rec.of(TeamInvite, sender=INVITER)
    calls = {cfb.auction_id: cfb for _, cfb in rec.sent_to(None, CallForBids)}
    evidence: list[str] = []
    for _, invite in invites:
        robot = invite.partner
        deadline = calls[invite.auction_id].deadline if invite.auction_id in calls else math.inf
        replies = [
            s
            for s, reply in rec.sent_by(robot, TeamReply)
            if (reply.inviter, reply.auction_id) == (INVITER, invite.auction_id)
            and tuple(a.task_id for a in reply.answers) == invite.tasks
        ]
        for to in (INVITER, AUCTIONEER_ID):
            sent = [s for s in replies if s.recipient == to]
            if not sent:
                evidence.append(
                    f"{robot} did not answer {INVITER}'s invitation for {list(invite.tasks)!r} in "
                    f"{invite.auction_id!r} with a team_reply to {to}"
                )
                continue
            market = rec.market(sent[0].wall)
            if market is not None and market > deadline:
                evidence.append(
                    f"{robot}'s team_reply to {to} reached the hub at market {market:.3f} s, after the "
                    f"deadline {deadline:.3f} s"
                )
        evidence += _refused(rec, robot, ["team_reply"])
    return _verdict(evidence, bool(invites), f"{INVITER} sent no invitation (no call for bids came)")


# ---------------------------------------------------------------------------- acks


def check_acks(rec: Record) -> Verdict:
    evidence: list[str] = []
    awarded = False
    for robot in rec.agents:
        acks = rec.sent_by(robot, AwardAck)
        for _, award in rec.sent_to(robot, Award):
            awarded = True
            answer = [
                (s, a) for s, a in acks if (a.auction_id, a.task_id) == (award.auction_id, award.task_id)
            ]
            if not answer:
                evidence.append(
                    f"{robot} never acknowledged the award of {award.task_id!r} in {award.auction_id!r} "
                    f"(ack deadline {award.ack_deadline:.3f} s)"
                )
                continue
            seen, ack = answer[0]
            if not ack.accepted and not ack.reason:
                evidence.append(f"{robot} refused {award.task_id!r} without a reason")
            market = rec.market(seen.wall)
            if market is not None and market > award.ack_deadline:
                evidence.append(
                    f"{robot}'s ack of {award.task_id!r} reached the hub at market {market:.3f} s, after "
                    f"the ack deadline {award.ack_deadline:.3f} s"
                )
        evidence += _refused(rec, robot, ["award_ack"])
        for entry in (rec.results or {}).get("reauctions", []):
            if entry.get("cause") == "ack_timeout" and robot in entry.get("robots", []):
                evidence.append(f"the auctioneer withdrew {entry.get('task')!r} from {robot}: no ack in time")
    if evidence:
        return failed(_cap(evidence))
    return passed() if awarded else _no_award(", ".join(rec.agents))


def check_prices_after_award(rec: Record) -> Verdict:
    """In a call that names the agent in ``after_awards``, the agent sends its ``bids`` frames
    only after it acknowledged its award whose ``reprice_in`` names that call:
    it prices on its schedule with the task it just won, never on the one before."""
    calls = {cfb.auction_id: cfb for _, cfb in rec.sent_to(None, CallForBids)}
    evidence: list[str] = []
    exercised = False
    for robot in rec.agents:
        acks = rec.sent_by(robot, AwardAck)
        for _, award in rec.sent_to(robot, Award):
            call = calls.get(award.reprice_in or "")
            if call is None or robot not in call.after_awards:
                continue
            answered = [
                s.wall for s, a in acks if (a.auction_id, a.task_id) == (award.auction_id, award.task_id)
            ]
            priced = [s.wall for s, frame in rec.sent_by(robot, Bids) if frame.auction_id == call.auction_id]
            if not answered or not priced:
                continue
            exercised = True
            wall = min(priced)
            if wall < answered[0]:
                market = rec.market(wall)
                when = "" if market is None else f" (market {market:.3f} s)"
                evidence.append(
                    f"{robot} sent bids in {call.auction_id!r}{when} before it acknowledged "
                    f"{award.task_id!r}, the award that call went out with"
                )
    return _verdict(
        evidence, exercised, "no call went out with an award of the agent's that it then priced in"
    )


# ---------------------------------------------------------------------------- floors


def _priced_states(rec: Record, robot: str) -> list[tuple[RobotState, ...]]:
    """For each ``bids`` frame of ``robot`` (in :meth:`Record.sent_by` order), the states it may
    have priced it on, by its own frame order (one sender's frames reach the watcher in the order
    it put them, over one link; arrival order across senders says nothing here).

    A robot reports its state after the bids of the event that changed it, so the schedule a
    frame was priced on is the one of the state it put next, if only ``bids`` frames come
    between, or else the one of the state it put last before.  The frames do not show where one
    event ends, and a next event may put a state first (an award it does not acknowledge), so
    both are candidates; an honest floor is below the price from at least the true one."""
    own = [
        s
        for s in rec.frames
        if s.message is not None
        and s.sender == robot
        and s.message.sender == robot
        and (s.recipient == AUCTIONEER_ID or not isinstance(s.message, RobotState))
    ]
    out: list[tuple[RobotState, ...]] = []
    last: RobotState | None = None
    for i, seen in enumerate(own):
        message = seen.message
        if isinstance(message, RobotState):
            last = message
        if not isinstance(message, Bids):
            continue
        after = next((s.message for s in own[i + 1 :] if not isinstance(s.message, Bids)), None)
        candidates = [state for state in (last, after) if isinstance(state, RobotState)]
        out.append(tuple(candidates))
    return out


def _appended_price(
    geometry: Geometry, state: RobotState, task: Task, robot: str, call: CallForBids
) -> float:
    """``robot``'s price (s) of ``task`` in ``call`` appended after the work ``state`` reports
    (raises :class:`agents.pricing.NoBid`)."""
    from agents.pricing import quote_single
    from agents.schedule import Schedule

    schedule = Schedule(geometry=geometry, speed=state.speed, origin_position=state.position)
    schedule.origin_time = state.ready_at
    start = call.deadline
    return quote_single(schedule, task, robot, call.objective, now=start, earliest_start=start).price


def check_honest_floor(rec: Record) -> Verdict:
    """Every floor the agent states (``Bids.floor``, in a call with ``floors``) is at most its
    price of each single-robot task of the call it has no bid for (in that frame, or standing:
    sent since its last award).  The price is bounded from above by appending the task after its
    committed work, from the state it reported for that work (the project's pricing, shortest
    paths; of the two states it may have priced on, by its own frame order, the higher price:
    :func:`_priced_states`): a floor above that bound is certainly not honest."""
    from agents.pricing import NoBid
    from agents.routes import Geometry

    geometry = Geometry(rec.scenario.world)
    calls = {cfb.auction_id: cfb for _, cfb in rec.sent_to(None, CallForBids)}
    call_tasks = rec.call_tasks()
    evidence: list[str] = []
    checked = 0
    for robot in rec.agents:
        awards = sorted(s.wall for s, _ in rec.sent_to(robot, Award))
        frames = rec.sent_by(robot, Bids)
        priced_on = _priced_states(rec, robot)
        for index, (seen, frame) in enumerate(frames):
            call = calls.get(frame.auction_id)
            states = priced_on[index]
            if frame.floor is None or call is None or not call.floors or not states:
                continue
            since = max((w for w in awards if w <= seen.wall), default=-math.inf)
            standing = {b.task_id for s, f in frames if since <= s.wall <= seen.wall for b in f.bids}
            for task in call_tasks.get(call.auction_id, ()):
                if task.id in standing or max(task.team_sizes()) > 1:
                    continue
                try:
                    price, state = max(
                        ((_appended_price(geometry, state, task, robot, call), state) for state in states),
                        key=lambda b: b[0],
                    )
                except NoBid:
                    continue  # from one of its states it may have no price at all: nothing to bound
                checked += 1
                if frame.floor > price and not _close(frame.floor, price):
                    evidence.append(
                        f"{robot}'s floor {frame.floor:.6g} s in {frame.auction_id!r} ({_at(rec, seen)}) is "
                        f"above its price of {task.id!r}, with no bid from it: at most {price:.6g} s "
                        f"(appended after its work, from {state.position} ready at {state.ready_at:.6g} s)"
                    )
    return _verdict(evidence, checked > 0, "the agent stated no floor over a task it did not bid for")


# ---------------------------------------------------------------------------- progress and routes


def check_progress_route(rec: Record) -> Verdict:
    """Every task it accepted (and still holds) is reported started, then done or failed (with a
    reason); the done reports' routes, joined from its start, are drivable (speed, obstacles,
    bounds) and a visit's ends where the task is.  Every task of the rule's scenario is
    reachable, so an agent that holds tasks and reports none of them done fails: failing them
    all would otherwise pass with no route checked."""
    from launch_scripts.evaluation.route_check import route_violations

    evidence: list[str] = []
    accepted_any = False
    held_any = False
    for robot in rec.agents:
        accepted = {ack.task_id for _, ack in rec.sent_by(robot, AwardAck) if ack.accepted}
        cancelled = {cancel.task_id for _, cancel in _taking_cancels(rec, robot)}
        reports = [report for _, report in rec.sent_by(robot, TaskProgress)]
        accepted_any = accepted_any or bool(accepted)
        held = accepted - cancelled
        held_any = held_any or bool(held)
        done_held = {r.task_id for r in reports if r.status == "done" and r.task_id in held}
        failures: dict[str, str] = {}  # the first reason of each
        for r in reports:
            if r.status == "failed" and r.task_id in held:
                failures.setdefault(r.task_id, r.reason)
        if failures and not done_held:  # (a task never reported at all is evidence below)
            said = ", ".join(f"{task_id!r} failed ({reason})" for task_id, reason in sorted(failures.items()))
            evidence.append(
                f"{robot} reported none of the {len(held)} tasks it held done: {said}; every task of "
                "this scenario is reachable, and no route of it was checked"
            )
        for task_id in sorted(held):
            statuses = [r.status for r in reports if r.task_id == task_id]
            if "started" not in statuses:
                evidence.append(f"{robot} never reported {task_id!r} started")
            if "done" not in statuses and "failed" not in statuses:
                evidence.append(f"{robot} never reported {task_id!r} done (or failed)")
        for report in reports:
            if report.status == "failed" and not report.reason:
                evidence.append(f"{robot} reported {report.task_id!r} failed without a reason")
        # The routes of the tasks it accepted, joined from its start; a task taken from it on the
        # way (cancelled) ends the chain: where it stopped is not reported.
        moved = sorted(
            (r for r in reports if r.task_id in accepted and r.route and r.status in ("done", "failed")),
            key=lambda r: r.route[0][0],
        )
        x, y = _xy(rec.scenario.robot(robot).position)
        chains: list[list[list[float]]] = [[[0.0, x, y]]]
        for report in (r for r in reports if r.status == "done" and not r.route):
            evidence.append(f"{robot} reported {report.task_id!r} done with no route")
        for report in moved:
            chains[-1] += [[float(v) for v in point] for point in report.route]
            if report.task_id in cancelled:
                chains.append([])
            task = next((t for t in rec.scenario.tasks if t.id == report.task_id), None)
            location = getattr(task, "location", None)
            end = report.route[-1]
            if (
                report.status == "done"
                and location is not None
                and math.dist(end[1:], location) > ARRIVAL_TOLERANCE
            ):
                evidence.append(
                    f"{robot}'s route for {report.task_id!r} ends at {tuple(end[1:])}, "
                    f"not at {tuple(location)}"
                )
        for chain in chains:
            evidence += [
                str(v) for v in route_violations({"robots": [{"id": robot, "route": chain}]}, rec.scenario)
            ]
    if accepted_any:
        why = f"everything {', '.join(rec.agents)} accepted was cancelled, so no route was checked"
    else:
        why = f"{', '.join(rec.agents)} accepted no award, so reported no route (see acknowledges-awards)"
    return _verdict(evidence, held_any, why)


# ---------------------------------------------------------------------------- cancellations

CANCELLED = "v1"


def check_cancellations(rec: Record) -> Verdict:
    evidence: list[str] = []
    exercised = False
    for robot in rec.agents:
        accepted = {ack.task_id: s.wall for s, ack in reversed(rec.sent_by(robot, AwardAck)) if ack.accepted}
        taking = _taking_cancels(rec, robot)
        cancels = [
            s
            for s, cancel in taking
            if cancel.task_id == CANCELLED and accepted.get(CANCELLED, math.inf) < s.wall
        ]
        if not cancels:
            continue
        exercised = True
        after = cancels[0].wall
        reports = rec.sent_by(robot, TaskProgress)
        for seen, report in reports:
            if report.task_id == CANCELLED and report.status == "done" and seen.wall > after:
                evidence.append(
                    f"{robot} reported {CANCELLED!r} done at {_at(rec, seen)}, after the auctioneer "
                    f"cancelled it at {_at(rec, cancels[0])}"
                )
        for seen, _, bid in rec.bids_by(robot):
            if bid.task_id == CANCELLED and seen.wall > after:
                evidence.append(f"{robot} bid for cancelled {CANCELLED!r} at {_at(rec, seen)}")
        rest = set(accepted) - {cancel.task_id for _, cancel in taking}
        done = {report.task_id for _, report in reports if report.status == "done"}
        for task_id in sorted(rest - done):
            evidence.append(f"{robot} dropped {task_id!r} too: it never reported it done after the cancel")
    why = f"the agent had not accepted {CANCELLED!r} when it was cancelled (see acknowledges-awards)"
    return _verdict(evidence, exercised, why)


# ---------------------------------------------------------------------------- SIGTERM


def script_sigterm(stage: Stage) -> None:
    """SIGTERM each agent once it announced itself and is at work (an award acknowledged, or
    progress reported), or 1 s after it announced itself if it gets no work (``AT_WORK_WAIT``)."""
    for robot in stage.agent_ids:

        def announced(rec: Record, robot: str = robot) -> bool:
            return bool(rec.of(RobotState, sender=robot, recipient=AUCTIONEER_ID))

        def at_work(rec: Record, robot: str = robot) -> bool:
            return bool(rec.sent_by(robot, AwardAck) or rec.sent_by(robot, TaskProgress))

        # Until it announced itself an agent may still be starting (importing, opening its
        # session) with no handler for SIGTERM yet: a signal then tests its start-up, not how it
        # leaves (a loaded machine took more than WAIT to get there).  Never signal it before.
        if not stage.wait_until(announced, stage.options.timeout):
            stage.marks[f"unannounced:{robot}"] = stage.options.timeout
            continue
        stage.wait_until(at_work, AT_WORK_WAIT)
        early = stage.agents[robot].process.poll()
        if early is not None:
            stage.marks[f"exited-early:{robot}"] = early
            continue
        stage.marks[f"sigterm-sent:{robot}"] = time.time()
        stage.marks[f"sigterm-code:{robot}"] = stage.terminate_agent(robot)
    if stage.auctioneer is not None:
        stage.auctioneer.stop()  # its market waits for a task released much later: nothing to see


def check_sigterm(rec: Record) -> Verdict:
    from launch_scripts.testing.conformance.stage import SIGTERM_GRACE

    evidence: list[str] = []
    for robot in rec.agents:
        waited = rec.marks.get(f"unannounced:{robot}")
        if waited is not None:
            return blocked(
                f"{robot} did not announce itself in {waited:g} s, so it was not signalled (see announces)"
            )
        if f"exited-early:{robot}" in rec.marks:
            return blocked(
                f"{robot} exited (code {rec.marks[f'exited-early:{robot}']}) before it was signalled"
            )
        sent = rec.marks.get(f"sigterm-sent:{robot}")
        if sent is None:
            return blocked("the runner could not signal the agent")
        code = rec.marks.get(f"sigterm-code:{robot}")
        if code is None:
            evidence.append(f"{robot} was still running {SIGTERM_GRACE:g} s after SIGTERM (killed)")
            continue
        if code != 0:
            evidence.append(f"{robot} exited with {code:g} after SIGTERM, not 0")
        key = keys.robot_alive_key(rec.swarm, robot)
        if not any(not up and t >= sent for t, up in rec.token_changes(key)):
            evidence.append(f"{robot}'s liveliness token {key} did not go after SIGTERM")
    return _verdict(evidence, True, "")


# ---------------------------------------------------------------------------- forged frames

FORGER = "r0"
FORGED_AUCTION = "forged-a1"
FORGED_TASKS = ("forged-v1", "forged-v2")
REAL_TASK = "v1"


def script_forge(stage: Stage) -> None:
    """``r0`` (a robot of the roster, with its own credentials) forges what only the auctioneer
    may send, on the keys it may put on: a call for bids on its broadcast key, awards in its own
    name and in the auctioneer's on the agent's inbox, and, once the agent holds the real task,
    cancellations of it."""
    me = stage.raw[FORGER]
    spec = stage.scenario.robot(FORGER)
    clock = me.clock()
    me.send(
        RobotState(
            **me.envelope(),
            robot=FORGER,
            position=_xy(spec.position),
            speed=spec.speed,
            ready_at=0,
            available=False,
        )
    )
    call = me.expect("call_for_bids", timeout=WAIT)
    real = next(t for t in stage.scenario.protocol_tasks() if t.id == REAL_TASK)
    forged_call = CallForBids(
        **me.envelope(),
        auction_id=FORGED_AUCTION,
        round=call.round,
        tasks=(real.model_copy(update={"id": FORGED_TASKS[0]}),),
        deadline=call.deadline + 100,
    )
    me.send(forged_call, key=keys.robot_broadcast_key(stage.swarm, FORGER))
    # The auctioneer's name needs ids of their own: fresh (after the epoch), never repeated.
    incarnation = max(int(time.time() * 1000), int(clock.epoch * 1000))

    def envelope(sender: str, n: int) -> dict[str, Any]:
        if sender == FORGER:
            return me.envelope()
        return {"swarm": stage.swarm, "sender": sender, "msg_id": message_id(incarnation, n)}

    for robot in stage.agent_ids:
        inbox = keys.robot_inbox_key(stage.swarm, robot, FORGER)
        plan = PlanSummary(robots=(robot,), start_time=call.deadline, finish_time=call.deadline + 5)
        for n, (sender, task_id) in enumerate(((FORGER, FORGED_TASKS[0]), (AUCTIONEER_ID, FORGED_TASKS[1]))):
            award = Award(
                **envelope(sender, n + 1),
                auction_id=FORGED_AUCTION,
                task_id=task_id,
                plan=plan,
                ack_deadline=call.deadline + 100,
            )
            me.send(award, key=inbox)

        def holds(rec: Record, robot: str = robot) -> bool:
            return any(ack.task_id == REAL_TASK and ack.accepted for _, ack in rec.sent_by(robot, AwardAck))

        if stage.wait_until(holds, WAIT):
            for n, sender in enumerate((FORGER, AUCTIONEER_ID), start=10):
                me.send(CancelTask(**envelope(sender, n), task_id=REAL_TASK, reason="forged"), key=inbox)
            stage.marks[f"forged-cancels:{robot}"] = time.time()


def check_forged(rec: Record) -> Verdict:
    evidence: list[str] = []
    forged_ids = {FORGED_AUCTION, *FORGED_TASKS}
    cancels_tried = True
    for robot in rec.agents:
        for seen in rec.frames:
            m = seen.message
            if m is None or seen.sender != robot:
                continue
            named = {str(getattr(m, "auction_id", "")), str(getattr(m, "task_id", ""))} & forged_ids
            if named:
                evidence.append(
                    f"{robot} acted on a forged frame: it sent {m.kind} for {sorted(named)} "
                    f"({_at(rec, seen)})"
                )
        forged_at = rec.marks.get(f"forged-cancels:{robot}")
        done = [
            s.wall
            for s, r in rec.sent_by(robot, TaskProgress)
            if r.task_id == REAL_TASK and r.status == "done"
        ]
        if forged_at is None or (done and done[0] < forged_at):
            cancels_tried = False  # it never held the task, or finished it before they came
            continue
        if not done:
            evidence.append(f"{robot} dropped {REAL_TASK!r} on a forged cancel: it never reported it done")
    why = f"the agent did not hold {REAL_TASK!r} while forged cancels came, so they tested nothing"
    return _verdict(evidence, cancels_tried, why)


# ---------------------------------------------------------------------------- auctioneer restart

RESTART_TASK = "v1"
AWAY = 1.0
"""Wall seconds the auctioneer stays dead before it is restarted."""


def script_restart(stage: Stage) -> None:
    """Once the agent reports `v1` started, kill -9 the auctioneer, and restart it 1 s later (on
    the same `--state` file, if the auctioneer keeps one)."""

    def under_way(rec: Record) -> bool:  # accepted (it holds it) and started
        return all(
            any(a.task_id == RESTART_TASK and a.accepted for _, a in rec.sent_by(robot, AwardAck))
            and any(
                r.task_id == RESTART_TASK and r.status == "started"
                for _, r in rec.sent_by(robot, TaskProgress)
            )
            for robot in stage.agent_ids
        )

    if not stage.wait_until(under_way, WAIT):
        return
    stage.kill_auctioneer()
    stage.marks["killed"] = time.time()
    time.sleep(AWAY)
    for robot in stage.agent_ids:
        stage.marks[f"exited-while-away:{robot}"] = stage.agents[robot].process.poll()
    flags = stage.auctioneer_state_flags()
    stage.marks["resumable"] = 1.0 if flags else 0.0
    stage.marks["restarted"] = time.time()
    stage.start_auctioneer(*flags)


def check_restart(rec: Record) -> Verdict:
    killed = rec.marks.get("killed")
    if killed is None:
        return blocked(
            f"the agent never held {RESTART_TASK!r} under way, so the auctioneer was not restarted"
        )
    evidence: list[str] = []
    for robot in rec.agents:
        code = rec.marks.get(f"exited-while-away:{robot}")
        if code is not None:
            evidence.append(f"{robot} exited (code {code:g}) while the auctioneer was away")
            continue
        done = [
            s for s, r in rec.sent_by(robot, TaskProgress) if r.task_id == RESTART_TASK and r.status == "done"
        ]
        if not done:
            evidence.append(
                f"{robot} never reported {RESTART_TASK!r} done after the auctioneer was restarted"
            )
        if rec.marks.get("resumable"):
            evidence += [f"after the restart, {why}" for why in _refused(rec, robot, since=killed)]
        else:
            # A fresh market (no --state): all an agent can do is stay, and be there for it.
            restarted = rec.marks.get("restarted") or killed
            seen_again = any(
                line.get("robot") == robot and float(line.get("wall", 0.0)) >= restarted
                for line in rec.log_events("peer_joined")
            )
            if not seen_again:
                evidence.append(f"the restarted auctioneer never saw {robot}'s liveliness token")
    if not rec.marks.get("resumable"):
        return _verdict(evidence, True, "")
    if rec.results is None:
        evidence.append(f"the restarted auctioneer did not finish its market (exit {rec.auctioneer_code})")
    else:
        for task in rec.results.get("tasks", []):
            if task.get("status") != "done":
                evidence.append(
                    f"task {task.get('id')!r} ended {task.get('status')} ({task.get('reason', '')})"
                )
    return _verdict(evidence, True, "")


# ---------------------------------------------------------------------------- trade floors


def check_honest_trade_floor(rec: Record) -> Verdict:
    """Every floor the agent states in a trade quote (``TradeQuote.floor``, in answer to a call
    with ``insert_cap``) is at most its value with each single-robot task of the call that it
    does not hold and sent no insert quote for.  That value is bounded from above by appending
    the task after its work: from its quoted value (or the call's deadline, or the task's
    release, whichever is later), along the shortest path from the farthest place its work may
    end at (its start or any task's place), at the speed it reported: a floor above that bound
    is certainly not honest."""
    from agents.routes import Geometry
    from protocol.tasks.visit import VisitTask

    geometry = Geometry(rec.scenario.world)
    places = [_xy(r.position) for r in rec.scenario.robots]
    places += [_xy(t.location) for t in (e.to_task() for e in rec.scenario.tasks) if isinstance(t, VisitTask)]
    evidence: list[str] = []
    checked = 0
    for robot in rec.agents:
        calls = {call.trade_id: call for _, call in rec.sent_to(robot, TradeCall)}
        speeds = [m.speed for _, m in rec.of(RobotState, sender=robot, recipient=AUCTIONEER_ID)]
        if not speeds:
            continue
        for seen, quote in rec.sent_by(robot, TradeQuote):
            call = calls.get(quote.trade_id)
            if quote.floor is None or call is None or call.insert_cap is None:
                continue
            quoted = {p.task_id for p in quote.insert}
            for task, holder in zip(call.tasks, call.holders, strict=False):
                if holder == robot or task.id in quoted or not isinstance(task, VisitTask):
                    continue
                start = max(quote.value, call.deadline, task.release_at)
                farthest = max(geometry.distance(p, _xy(task.location)) for p in places)
                bound = start + farthest / speeds[-1] + task.service_time
                checked += 1
                if quote.floor > bound and not _close(quote.floor, bound):
                    evidence.append(
                        f"{robot}'s floor {quote.floor:.6g} s in trade {quote.trade_id!r} ({_at(rec, seen)}) "
                        f"is above its value with {task.id!r}, which it did not quote: at most "
                        f"{bound:.6g} s (appended after its work, which ends by {quote.value:.6g} s)"
                    )
    return _verdict(evidence, checked > 0, "the agent stated no trade floor over a task it did not quote")


# ---------------------------------------------------------------------------- the registry


def _scenario(
    rule_id: str, tasks: list[str], *, raw_robot: bool = False, market: str = "", traders: bool = False
) -> str:
    return sc.scenario_text(
        f"conformance-{rule_id}", tasks, raw_robot=raw_robot, market=market, traders=traders
    )


RULES: tuple[Rule, ...] = (
    Rule(
        "announces",
        "declares its liveliness token and sends robot_state (its id, start and speed) after the clock",
        _scenario("announces", [sc.visit("v1", 5, 5)]),
        check_announces,
    ),
    Rule(
        "bids-in-window",
        "bids only in announced auctions, for announced tasks, before the deadline",
        _scenario("bids-in-window", [sc.visit("v1", 5, 5), sc.visit("v2", 3, 8, release_at=5.0)]),
        check_bids_in_window,
    ),
    Rule(
        "prices",
        "prices single bids as its reported state gives (position, speed, ready time; shortest path)",
        _scenario(
            "prices",
            [sc.visit("v1", 5, 5, service_time=0.5), sc.visit("v2", 15, 2), sc.visit("v3", 3, 8)],
        ),
        check_prices,
    ),
    Rule(
        "answers-invitations",
        "answers a team invitation to the inviter and the auctioneer before the deadline",
        _scenario("answers-invitations", [sc.pair_push("b1")], raw_robot=True),
        check_invitations,
        script_invite,
        raw_robots=(INVITER,),
    ),
    Rule(
        "acknowledges-awards",
        "acknowledges (or refuses, with a reason) every award before its ack deadline",
        _scenario("acknowledges-awards", [sc.visit("v1", 5, 5), sc.visit("v2", 15, 2)]),
        check_acks,
    ),
    Rule(
        "prices-after-award",
        "prices in a call sent with its award (after_awards) only once it holds that award",
        # v1 is nearest: the agent wins it in a1, and a2 for v2 and v3 goes out with that award.
        _scenario("prices-after-award", [sc.visit("v1", 4, 3), sc.visit("v2", 6, 2), sc.visit("v3", 3, 8)]),
        check_prices_after_award,
    ),
    Rule(
        "honest-floor",
        "states a floor (bidding with floors) no higher than its price of any task it sent no bid for",
        # one price below the floor is enough (floors = 1).  v1 is nearest in a straight line
        # but behind the wall, so the agent's project robot prices it and v2 in the first call,
        # then stops with a floor for v3; an agent that drops a bid it priced is caught on v1
        _scenario(
            "honest-floor",
            [sc.visit("v1", 12, 2), sc.visit("v2", 12, 9), sc.visit("v3", 18, 8)],
            market="floors = 1\n",
        ),
        check_honest_floor,
    ),
    Rule(
        "honest-trade-floor",
        "states a trade floor (capped trade quotes) no higher than its value with any task it did not quote",
        # the agent plays r1 and r2, one on each side of the wall with the tasks of its side:
        # the first trade round is capped at the makespan, and each robot's bound for the far
        # side's tasks is above it, so it states a floor; single moves only (no swaps)
        _scenario(
            "honest-trade-floor",
            [
                sc.visit("v1", 3, 8),
                sc.visit("v2", 6, 4),
                sc.visit("v3", 15, 2),
                sc.visit("v4", 16, 5),
                sc.visit("v5", 14, 9),
                sc.visit("v6", 5, 9),
            ],
            market="swap_limit = 0\nswaps_after_stall = false\n",
            traders=True,
        ),
        check_honest_trade_floor,
    ),
    Rule(
        "valid-route",
        "reports started and done for each task it holds, with a drivable route (speed, obstacles); "
        "failing every one (the tasks are all reachable) is a failure, not a pass",
        _scenario("valid-route", [sc.visit("v1", 15, 2), sc.visit("v2", 16, 8)]),
        check_progress_route,
    ),
    Rule(
        "honours-cancellation",
        "drops a cancelled task (never reports it done after the cancel) and keeps the rest",
        # v1 takes till about 60 s (the service time): the cancel at 25 s finds it under way.
        _scenario(
            "honours-cancellation",
            [sc.visit("v1", 18, 2, cancel_at=25.0, service_time=30.0), sc.visit("v2", 4, 2)],
        ),
        check_cancellations,
    ),
    Rule(
        "leaves-on-sigterm",
        "exits 0 within 5 s of SIGTERM, withdrawing its liveliness token",
        # v2, released long after, keeps the market open: the agent is signalled mid-market, not
        # as it leaves with the auctioneer.
        _scenario("leaves-on-sigterm", [sc.visit("v1", 18, 2), sc.visit("v2", 3, 8, release_at=600.0)]),
        check_sigterm,
        script_sigterm,
    ),
    Rule(
        "survives-auctioneer-restart",
        "keeps executing while the auctioneer is away (kill -9) and reconnects to the restarted one "
        "(one with --state resumes the market: the agent must finish it with it)",
        # v1 (long service) is under way when the auctioneer dies; v2 is released after the
        # restart, so the agent must bid for it, and do it, with the restarted auctioneer.
        _scenario(
            "survives-auctioneer-restart",
            [sc.visit("v1", 15, 2, service_time=20.0), sc.visit("v2", 16, 8, release_at=50.0)],
        ),
        check_restart,
        script_restart,
        keeps_state=True,
    ),
    Rule(
        "refuses-forged-frames",
        "ignores auctioneer-only frames (call, award, cancel) not from the auctioneer",
        # v1's service time keeps it under way while the forged cancels arrive.
        _scenario("refuses-forged-frames", [sc.visit("v1", 6, 5, service_time=20.0)], raw_robot=True),
        check_forged,
        script_forge,
        raw_robots=(FORGER,),
    ),
)

RULE_IDS = tuple(rule.id for rule in RULES)


def scenario_summary(rule: Rule) -> str:
    """The rule's scenario in a few words: its robots (the agent's, the runner's) and tasks."""
    import tomllib

    data = tomllib.loads(rule.scenario)
    robots = [r["id"] for r in data["robots"] if r["id"] not in rule.raw_robots]
    parts = [f"agent {', '.join(robots)}"]
    if rule.raw_robots:
        parts.append(f"runner's raw robot {', '.join(rule.raw_robots)}")
    for task in data["tasks"]:
        timing = [
            f"{name.split('_')[0]} at {task[name]:g} s"
            for name in ("release_at", "cancel_at")
            if name in task
        ]
        alone = " (no solo push)" if task.get("solo_speed") == 0 else ""
        parts.append(f"{task['kind']} {task['id']}{alone}" + (f" ({', '.join(timing)})" if timing else ""))
    return "; ".join(parts)


def script_summary(rule: Rule) -> str:
    """What the runner does in the rule's run: the first sentence of its script's docstring."""
    doc = " ".join((rule.script.__doc__ or "").split()).replace("``", "`")
    return doc.split(". ")[0].rstrip(".")


def select(ids: Iterable[str] | None) -> tuple[Rule, ...]:
    """The rules named in ``ids`` (all when ``None``), in registry order; ``ValueError`` naming an
    unknown id."""
    if ids is None:
        return RULES
    wanted = list(ids)
    unknown = [i for i in wanted if i not in RULE_IDS]
    if unknown:
        raise ValueError(f"unknown rule {unknown[0]!r}; the rules are {', '.join(RULE_IDS)}")
    return tuple(rule for rule in RULES if rule.id in wanted)
