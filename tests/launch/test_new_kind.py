"""A new task kind is one module per layer plus one registration line (docs/EXTENDING.md).

The test registers toy kinds the way docs/EXTENDING.md says, then loads a scenario file that
uses them and runs it in the simulator (which carries every message as encoded bytes, so the
new kind crosses the wire codec too).  Finish times are checked against straight-line geometry
computed here (the world has no obstacles), not against the planner.

- ``survey``: one robot drives to ``start``, then scans along the segment to ``end`` at
  ``scan_speed`` (m/s): a protocol module (wire model + scenario entry) and an agents module
  (the pricing hook); no offline hook, so the offline optimum refuses it in one line.
- ``lift``: a box only three robots can lift together and no robot knows how to price: the wire
  takes three-robot plans while it is registered, and the robots do not bid, so the market fails
  it after its idle rounds instead of crashing.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import ClassVar, Literal

import pytest
from pydantic import ValidationError

from agents import kinds
from agents.kinds import KindPricing
from agents.routes import Geometry, Point, Route, TimedPoint
from agents.schedule import Job
from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.offline import TaskTimer
from launch_scripts.evaluation.results import validate_results
from launch_scripts.scenario.schema import ScenarioError, load_scenario
from protocol.codec import decode, encode
from protocol.fields import Identifier, NonNegative, Positive
from protocol.fields import Point as WirePoint
from protocol.messages import Bid, Bids, PlanSummary
from protocol.tasks import TASK_KINDS, Place, TaskEntry, TaskKind, WireTask
from protocol.tasks.kind import StrictNonNegative, StrictPoint, StrictPositive

# ----------------------------------------------------------------------------- the survey kind
# What protocol/tasks/survey.py would hold.


class SurveyTask(WireTask):
    """Drive to ``start``, then scan along the straight segment to ``end`` at ``scan_speed``."""

    ROLES: ClassVar[tuple[str, ...]] = ("survey",)

    kind: Literal["survey"] = "survey"
    id: Identifier
    start: WirePoint
    end: WirePoint
    scan_speed: Positive
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        return frozenset({1})


class SurveySpec(TaskEntry):
    kind: Literal["survey"]
    start: StrictPoint
    end: StrictPoint
    scan_speed: StrictPositive

    def to_task(self) -> SurveyTask:
        return SurveyTask(
            id=self.id, start=self.start, end=self.end, scan_speed=self.scan_speed, release_at=self.release_at
        )

    def places(self) -> tuple[Place, ...]:
        return (Place("start", "start", self.start), Place("end", "end", self.end))


# What agents/tasks/survey.py would hold.


class SurveyPricing(KindPricing):
    kind = "survey"

    def solo_role(self, task: WireTask) -> str | None:
        return "survey"

    def solo_duration(self, geo: Geometry, job: Job, speed: float, start: Point) -> tuple[float, Point]:
        task = job.task
        assert isinstance(task, SurveyTask)
        scan = min(speed, task.scan_speed)
        return geo.distance(start, task.start) / speed + geo.distance(task.start, task.end) / scan, task.end

    def walk(self, geo: Geometry, job: Job, speed: float, route: Route) -> tuple[TimedPoint, ...]:
        task = job.task
        assert isinstance(task, SurveyTask)
        route.move_along(geo.path(route.position, task.start), speed)
        route.move_along(geo.path(task.start, task.end), min(speed, task.scan_speed))
        return ()


# ----------------------------------------------------------------------------- the lift kind


class LiftTask(WireTask):
    """Three robots lift the box at ``at`` together."""

    ROLES: ClassVar[tuple[str, ...]] = ("lifter",)
    MAX_TEAM_SIZE: ClassVar[int] = 3

    kind: Literal["lift"] = "lift"
    id: Identifier
    at: WirePoint
    release_at: NonNegative = 0.0

    def team_sizes(self) -> frozenset[int]:
        return frozenset({3})


class LiftSpec(TaskEntry):
    kind: Literal["lift"]
    at: StrictPoint
    hold_time: StrictNonNegative = 0.0

    def to_task(self) -> LiftTask:
        return LiftTask(id=self.id, at=self.at, release_at=self.release_at)

    def places(self) -> tuple[Place, ...]:
        return (Place("at", "box", self.at),)


@pytest.fixture
def toy_kinds() -> Iterator[None]:
    try:
        # The registration lines (protocol/tasks/__init__.py, agents/tasks/__init__.py).
        TASK_KINDS.register(TaskKind("survey", SurveyTask, SurveySpec))
        TASK_KINDS.register(TaskKind("lift", LiftTask, LiftSpec))
        kinds.register(SurveyPricing())
        yield
    finally:  # leave the registries as the other tests expect them
        if kinds.pricing_for("survey").kind == "survey":
            kinds.unregister("survey")
        for name in ("lift", "survey"):
            if name in TASK_KINDS:
                TASK_KINDS.unregister(name)


SCENARIO = """
name = "toy"
seed = 1
[world]
bounds = [0, 0, 20, 10]
[[robots]]
id = "r1"
position = [1, 1]
speed = 1.0
[[robots]]
id = "r2"
position = [19, 9]
speed = 0.5
[[tasks]]
id = "s1"
kind = "survey"
start = [4, 1]
end = [4, 7]
scan_speed = 0.25
[[tasks]]
id = "v1"
kind = "visit"
location = [18, 9]
service_time = 2.0
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "toy.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_registered_kind_loads_runs_and_reports(toy_kinds: None, tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, SCENARIO))
    survey = scenario.task("s1")
    assert isinstance(survey, SurveySpec) and survey.scan_speed == 0.25

    result = simulate(scenario)
    assert result.finished
    validate_results(result.results)  # the results model takes any registered kind
    tasks = {t["id"]: t for t in result.results["tasks"]}
    assert tasks["s1"]["kind"] == "survey" and tasks["s1"]["status"] == "done"
    # Oracle: r1 is the only robot near enough to win s1 (r2 is 15 m away at half the speed);
    # it drives 3 m at 1 m/s, then scans 6 m at 0.25 m/s.
    assert tasks["s1"]["team"] == ["r1"]
    assert tasks["s1"]["finish_time"] == pytest.approx(3.0 + 6.0 / 0.25, abs=1e-6)
    # r2 walks 1 m at 0.5 m/s and serves 2 s.
    assert tasks["v1"]["team"] == ["r2"]
    assert tasks["v1"]["finish_time"] == pytest.approx(2.0 + 2.0, abs=1e-6)
    route = next(r["route"] for r in result.results["robots"] if r["id"] == "r1")
    assert [round(v, 6) for v in route[-1][1:]] == [4.0, 7.0]  # r1 ends at the survey's end


def test_a_registered_kind_is_checked_like_the_others(toy_kinds: None, tmp_path: Path) -> None:
    bad_field = SCENARIO.replace("scan_speed = 0.25", "scan_speed = 0")
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.scan_speed: Input should be greater than 0"):
        load_scenario(_write(tmp_path, bad_field))
    outside = SCENARIO.replace("end = [4, 7]", "end = [4, 12]")
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.end: survey task 's1': end is outside the world"):
        load_scenario(_write(tmp_path, outside))


def test_an_unregistered_kind_is_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"tasks\[0\]") as err:
        load_scenario(_write(tmp_path, SCENARIO))
    assert "\n" not in str(err.value) and "survey" in str(err.value)


def test_the_offline_optimum_refuses_a_kind_without_its_hook(toy_kinds: None, tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, SCENARIO))
    with pytest.raises(ValueError, match="the offline optimum has no hook for task kind 'survey'"):
        TaskTimer(scenario)


def test_team_size_is_the_kinds_not_the_wire_formats(toy_kinds: None) -> None:
    bid = Bid(
        task_id="l1", price=3.0, plan=PlanSummary(robots=("r1", "r2", "r3"), start_time=0.0, finish_time=3.0)
    )
    frame = Bids(swarm="s", sender="r1", msg_id="m1", auction_id="a1", bids=(bid,), total=1)
    assert decode(encode(frame)) == frame


def test_the_wire_bound_follows_the_registered_kinds() -> None:
    # The built-in kinds take teams of up to 8 (a gathering, a heavy push): nine are refused.
    with pytest.raises(ValidationError, match="at most 8 items"):
        PlanSummary(robots=tuple(f"r{i}" for i in range(9)), start_time=0.0, finish_time=3.0)


def test_a_kind_no_robot_can_price_fails_cleanly(toy_kinds: None, tmp_path: Path) -> None:
    text = SCENARIO + '[[robots]]\nid = "r3"\nposition = [10, 5]\nspeed = 1.0\n'
    text += '[[tasks]]\nid = "l1"\nkind = "lift"\nat = [10, 2]\n'
    result = simulate(load_scenario(_write(tmp_path, text)))
    assert result.finished
    tasks = {t["id"]: t for t in result.results["tasks"]}
    assert tasks["l1"]["status"] == "failed" and tasks["l1"]["team"] == []
    assert tasks["l1"]["reason"] == "no valid bid in 3 consecutive auction rounds"
    assert tasks["s1"]["status"] == "done" and tasks["v1"]["status"] == "done"
    assert math.isfinite(result.end_time)


def test_a_kind_registers_once_and_under_its_own_tag() -> None:
    from protocol.tasks.visit import KIND as VISIT

    with pytest.raises(ValueError, match="task kind 'visit' is already registered"):
        TASK_KINDS.register(VISIT)
    with pytest.raises(ValueError, match=r"SurveyTask\.kind must be Literal\['lift'\]"):
        TASK_KINDS.register(TaskKind("lift", SurveyTask, LiftSpec))
    assert TASK_KINDS.names() == ("visit", "push", "rendezvous", "gather")


def test_the_auctioneer_takes_the_team_size_the_kind_declares(toy_kinds: None) -> None:
    from tests.support.auctioneer import Market, refusals, sends

    def market() -> Market:
        m = Market([LiftTask(id="l1", at=(5.0, 5.0))], robots=("r1", "r2", "r3"))
        m.join("r1", "r2", "r3")
        return m

    m = market()
    assert refusals(m.bid("r1", "l1", 5.0, team=("r1", "r2"))) == ["wrong_team_size"]
    m.reply("r2", "r1", "l1")  # r3 never answers
    assert refusals(m.bid("r1", "l1", 6.0, team=("r1", "r2", "r3"))) == []
    out = m.fire("deadline")
    assert refusals(out) == ["pair_without_consent"] and not sends(out, "award")

    m = market()
    m.reply("r2", "r1", "l1")
    m.reply("r3", "r1", "l1")
    m.bid("r1", "l1", 6.0, team=("r1", "r2", "r3"))
    awards = sends(m.fire("deadline"), "award")
    assert {a.to for a in awards} == {"r1", "r2", "r3"}
    assert all(a.message.plan.robots == ("r1", "r2", "r3") for a in awards)
