"""A process that knows its box-push workload loads the compiled search at start; a small one
does not (``launch_scripts.drive.build.buy_compiled_search``).

Each case runs in a fresh interpreter (a test worker may have loaded numba before) and records,
at every box-push question, whether the compiled search was already loaded: a simulation of a
push-heavy generated market asks its first question on it, the bundled scenarios (all five in
one process, as the README's commands run them) never load numba at all.  A robot process
(``meetmarket agent``) does not buy: a swarm starts one per robot, and on a fresh install each
would compile the kernels at once; it keeps the rent-or-buy rule.  With a build of the kernels
ahead of time (``meetpoint._ahead``) the compiled search is loaded without numba.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from launch_scripts.bench.market import make_scenario
from launch_scripts.bench.scaling import parse_size
from launch_scripts.drive import ahead_build
from launch_scripts.drive.build import BUY_COMPILED_SEARCH_AT, expected_push_questions
from launch_scripts.scenario.schema import bundled_scenario_path, bundled_scenarios, load_scenario
from launch_scripts.testing.processes import python_json
from meetpoint import _ahead
from tests.support.search_kernels import built_ahead

SIMULATE = """
import json, os, sys
os.environ.update({env!r})
import agents.routes as routes
from launch_scripts.bench.market import make_scenario
from launch_scripts.bench.scaling import parse_size
from launch_scripts.drive.sim import simulate
from launch_scripts.scenario.schema import bundled_scenario_path, load_scenario

asked = []  # per question: was the compiled search loaded?
plain = routes.box_push


def box_push(*args, **kwargs):
    from meetpoint.search import compiled_search_loaded

    asked.append(compiled_search_loaded())
    return plain(*args, **kwargs)


routes.box_push = box_push
names = {names!r}
for name in names:
    if "x" in name:
        scenario = make_scenario(parse_size(name), 0)
    else:
        scenario = load_scenario(bundled_scenario_path(name))
    assert simulate(scenario).finished, name
print(json.dumps({{"asked": asked, "numba": "numba" in sys.modules}}))
"""


@pytest.mark.parametrize("build", ["built ahead", "no build"])
def test_a_push_heavy_simulation_asks_its_first_question_on_the_compiled_search(
    build: str, tmp_path: Path
) -> None:
    """With a build of the kernels for this code the process never imports numba; without one
    (an empty build directory, the background build off) it runs on numba's kernels."""
    size = "6x20-mixed"
    scenario = make_scenario(parse_size(size), 0)
    assert expected_push_questions(scenario) >= BUY_COMPILED_SEARCH_AT
    if build == "built ahead":
        built_ahead()
        env = {}
    else:
        env = {_ahead.DIRECTORY_VARIABLE: str(tmp_path), ahead_build.SWITCH: "0"}
    seen = python_json(SIMULATE.format(env=env, names=[size]))
    asked = seen["asked"]
    assert isinstance(asked, list) and len(asked) > 0, "the market asked box-push questions"
    assert all(asked), "every question, the first too, on the compiled search"
    assert seen["numba"] is (build == "no build")
    assert list(tmp_path.iterdir()) == [], "nothing built with the background build off"


@pytest.mark.parametrize("build", ["built ahead", "no build"])
def test_the_bundled_scenarios_never_load_numba(build: str, tmp_path: Path) -> None:
    """They do not buy; with a build they ask every question on it (it costs no numba), without
    one none on the compiled search."""
    names = bundled_scenarios()
    for name in names:
        scenario = load_scenario(bundled_scenario_path(name))
        assert expected_push_questions(scenario) < BUY_COMPILED_SEARCH_AT, name
    if build == "built ahead":
        built_ahead()
        env = {}
    else:
        env = {_ahead.DIRECTORY_VARIABLE: str(tmp_path), ahead_build.SWITCH: "0"}
    seen = python_json(SIMULATE.format(env=env, names=names))
    asked = seen["asked"]
    assert isinstance(asked, list) and len(asked) > 0, "the bundled markets ask box-push questions"
    assert all(asked) if build == "built ahead" else not any(asked)
    assert seen["numba"] is False
