"""The pytest plugin as a user sees it: the README's example test, run as its own test suite in a
fresh directory (``pytester``), where only the installed plugin can provide the fixtures."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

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
