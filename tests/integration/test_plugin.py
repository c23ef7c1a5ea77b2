"""The pytest plugin as a user sees it: the README's example test, run as its own test suite in a
fresh directory (``pytester``), where only the installed plugin can provide the fixtures; and its
hub start-up, which waits for its own hub."""

from __future__ import annotations

import re
import socket
import sys
from pathlib import Path

import pytest

from launch_scripts.runtime.credentials import write_swarm_keys
from launch_scripts.testing.plugin import StartProc
from launch_scripts.testing.processes import start_hub

pytestmark = pytest.mark.integration

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_example() -> str:
    text = README.read_text(encoding="utf-8")
    match = re.search(r"<!-- plugin example -->\n```python\n(.*?)```", text, re.S)
    assert match, "README.md has no plugin example"
    return match[1]


def test_the_readme_example_is_ten_lines_of_test() -> None:
    body = [line for line in readme_example().splitlines() if line.strip()]
    assert len(body) <= 12 and body[0].startswith("from ") and any(" def test_" in f" {b}" for b in body)


@pytest.mark.timeout(180)
def test_the_readme_example_passes_with_the_installed_plugin(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_readme=readme_example())
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-q", timeout=170)
    result.assert_outcomes(passed=1)


@pytest.mark.timeout(180)
def test_a_broken_expectation_fails_with_what_arrived(pytester: pytest.Pytester) -> None:
    """The example can fail: a robot that never announces itself gets no call for bids."""
    broken = readme_example().replace("me.send(RobotState(", "(RobotState(", 1)
    assert broken != readme_example()
    broken = broken.replace("timeout=30)\n    plan", "timeout=3)\n    plan", 1)
    pytester.makepyfile(test_readme=broken)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-q", timeout=170)
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*TimeoutError: r1: no call_for_bids*"])


def test_a_hub_that_cannot_bind_its_port_is_an_error_even_if_the_port_answers(
    meetmarket_dir: Path, meetmarket_procs: StartProc
) -> None:
    """``start_hub`` waits for its own hub: a port taken between ``free_tcp_port`` and the hub's
    bind answers connections (someone else listens there) while this hub exits."""
    with socket.socket() as squatter:
        squatter.bind(("127.0.0.1", 0))
        squatter.listen()
        port = squatter.getsockname()[1]
        keys = meetmarket_dir / "keys"
        write_swarm_keys(keys, "small", ("r1", "r2"), f"tls/127.0.0.1:{port}")
        with pytest.raises(RuntimeError, match=r"(?s)the hub exited with .*Address already in use"):
            start_hub(meetmarket_dir, meetmarket_procs, keys=keys)


def test_two_processes_started_under_one_name_keep_their_own_logs(
    meetmarket_dir: Path, meetmarket_procs: StartProc
) -> None:
    """A second process under a name already used (a twin robot, a restart) gets its own log file:
    opening the first one's again would truncate what the first one wrote."""
    script = "import sys; print(sys.argv[1], flush=True)"
    first = meetmarket_procs("r1", [sys.executable, "-c", script, "first"])
    assert first.wait(30) == 0
    second = meetmarket_procs("r1", [sys.executable, "-c", script, "second"])
    assert second.wait(30) == 0
    assert (first.log(), second.log()) == ("first\n", "second\n")
    assert first.log_path != second.log_path and second.log_path.name == "r1-2.log"
