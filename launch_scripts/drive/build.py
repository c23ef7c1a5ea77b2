"""The market's machines for a scenario, with one set of timing rules for every driver.

The simulator, ``meetmarket auctioneer``/``agent`` (and through them ``meetmarket run`` and the
robot host) all build their machines here, so a simulated and a live market differ only in
:func:`market_config`'s clock rule:

- simulated (``time_scale=None``): the ``[sim]`` bid window and ack timeout, in market seconds;
  robots start awarded work right at the auction's deadline (messages take no market time);
- live (``time_scale`` market seconds per wall second): the ``[market]`` bid window, ack timeout
  and join timeout are wall seconds, scaled to market seconds; robots plan awarded
  work to start :data:`AWARD_MARGIN` wall seconds after the deadline (an award reaches a live
  robot some milliseconds late);
- live with a held clock (``hold=True``: the auctioneer stops the market clock while it
  deliberates, :mod:`launch_scripts.runtime.clock_hold`): as the simulator, a round's deadline is
  its opening instant and robots start awarded work right then (the clock waits for the bids and
  the awards); the ``[market]`` bid window is the wall time a round may hold the clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from agents.robot import RobotAgent
    from agents.routes import Geometry
    from auctioneer.auctioneer import Auctioneer
    from auctioneer.config import MarketConfig
    from launch_scripts.scenario.schema import Scenario

AWARD_MARGIN = 0.1
"""Wall seconds between an auction's deadline and the earliest start of the work it awards (live)."""


def market_config(scenario: Scenario, time_scale: float | None = None, *, hold: bool = False) -> MarketConfig:
    """The auctioneer's settings for ``scenario``: simulated (``None``) or live at ``time_scale``
    (``hold``: on a clock that stops while the market deliberates)."""
    market = scenario.market
    if time_scale is None:  # the [sim] values are market seconds already
        return market.model_copy(
            update={"bid_window": scenario.sim.bid_window, "ack_timeout": scenario.sim.ack_timeout}
        )
    return market.model_copy(
        update={
            "bid_window": 0.0 if hold else market.bid_window * time_scale,
            "ack_timeout": market.ack_timeout * time_scale,
            "join_timeout": market.join_timeout * time_scale,
        }
    )


def start_margin(time_scale: float | None, *, hold: bool = False) -> float:
    """Market seconds a robot adds to an auction's deadline for the earliest start of its award
    (none when simulated, or when the clock waits for the award: ``hold``)."""
    return 0.0 if time_scale is None or hold else AWARD_MARGIN * time_scale


def build_auctioneer(
    scenario: Scenario, *, swarm: str | None = None, time_scale: float | None = None, hold: bool = False
) -> Auctioneer:
    """The auctioneer of ``scenario`` (swarm id: ``swarm``, default the scenario's name; ``hold``:
    live on a clock that stops while it deliberates)."""
    from auctioneer.auctioneer import Auctioneer

    return Auctioneer(
        swarm or scenario.name,
        scenario.protocol_tasks(),
        market_config(scenario, time_scale, hold=hold),
        scenario.robot_ids,
        cancellations=scenario.cancellations,
    )


def build_robot(
    scenario: Scenario,
    robot_id: str,
    *,
    swarm: str | None = None,
    time_scale: float | None = None,
    geometry: Geometry | None = None,
    hold: bool = False,
    team_tasks: bool | None = None,
) -> RobotAgent:
    """Robot ``robot_id`` of ``scenario``; ``geometry``: paths already planned in its world;
    ``hold``: live on a clock that stops while the market deliberates.  It shares its state with
    its peers only when the market has team tasks (peers read it only to choose partners):
    ``team_tasks``, :func:`has_team_tasks` of ``scenario`` if the caller found it already (it
    reads every task: once per scenario, not once per robot)."""
    from agents.robot import RobotAgent

    spec = scenario.robot(robot_id)
    return RobotAgent(
        spec.id,
        swarm or scenario.name,
        scenario.world,
        spec.position,
        spec.speed,
        start_margin=start_margin(time_scale, hold=hold),
        share_state=has_team_tasks(scenario) if team_tasks is None else team_tasks,
        geometry=geometry,
        pair_slots=scenario.market.pair_slots,
        before_meetings=scenario.market.insert_before_meetings,
        swap_candidates=scenario.market.swap_candidates,
    )


BUY_COMPILED_SEARCH_AT = 120
"""Expected box-push questions of a simulation (:func:`expected_push_questions`) from which the
simulator loads the compiled box-push search at start (:func:`meetpoint.load_compiled_search`)
instead of leaving it to the rent-or-buy rule (``meetpoint.search.COMPILED_ABOVE``).

From the measured costs (docs/BENCHMARKS.md, "The box-push search compiled"): in the benchmark
worlds a numpy question costs ~11.5 ms and a compiled one ~1.5 ms, and loading numba ~0.7 s of
CPU.  Renting, a process switches after ~0.6 s of numpy work, ~60 questions, and then pays the
load too: buying up front saves those ~0.6 s when the process gets that far, and wastes the load
(~0.7 s; 6-7 s on the first run after installing, when numba compiles) when it does not.  The
threshold is twice the ~60 questions, so a process buys only when it would reach the switch even
if its questions cost half the benchmark's; small worlds' questions are cheaper still (the
bundled warehouse asks ~200 and never switches), and the bundled scenarios expect 2-80.

All this is about numba's kernels: with a build of the kernels ahead of time for this code
(``meetpoint._ahead``, ~10 ms to load) every process uses the build from its first question, and
buying only starts that build in the background when there is none."""


def expected_push_questions(scenario: Scenario) -> int:
    """Box-push questions a simulation of ``scenario`` (every robot in one process) can expect:
    push tasks x robots x partners (each robot prices each push task with each other robot).
    Robot processes do not buy: a swarm starts one per robot, and each would compile at once.

    A count, not a forecast: the 10 x 40 mixed benchmark expects 1,350 in the simulator and asks
    ~1,000; a bundled scenario's world is small, its questions cheap."""
    pushes = sum(1 for task in scenario.tasks if task.kind == "push")
    robots = len(scenario.robots)
    return pushes * robots * (robots - 1)


def buy_compiled_search(scenario: Scenario) -> bool:
    """Load the compiled box-push search now if :func:`expected_push_questions` reaches
    :data:`BUY_COMPILED_SEARCH_AT`; whether it did.  Same results either way (the compiled kernels
    give the numpy bits), only the CPU time differs."""
    if expected_push_questions(scenario) < BUY_COMPILED_SEARCH_AT:
        return False
    from launch_scripts.drive.ahead_build import start_background_build
    from meetpoint import load_compiled_search

    load_compiled_search()
    start_background_build()  # unless built: the next process loads the build, not numba
    return True


def has_team_tasks(scenario: Scenario) -> bool:
    """Whether a team may bid for some task of ``scenario`` (``team_bids`` on, and a task whose
    kind takes two robots or more)."""
    return scenario.market.team_bids and any(max(t.team_sizes()) > 1 for t in scenario.protocol_tasks())


@dataclass(frozen=True)
class Machines:
    """One auctioneer and one robot agent per robot (in the scenario's order)."""

    auctioneer: Auctioneer
    robots: dict[str, RobotAgent]


def build_machines(
    scenario: Scenario, *, swarm: str | None = None, time_scale: float | None = None
) -> Machines:
    """Every machine of ``scenario``, as :func:`build_auctioneer` and :func:`build_robot` make them."""
    team_tasks = has_team_tasks(scenario)
    return Machines(
        auctioneer=build_auctioneer(scenario, swarm=swarm, time_scale=time_scale),
        robots={
            robot_id: build_robot(
                scenario, robot_id, swarm=swarm, time_scale=time_scale, team_tasks=team_tasks
            )
            for robot_id in scenario.robot_ids
        },
    )
