"""Bad input no other test gives, found by throwing held-out values at every command: each must
be one line on stderr naming the flag and the value, exit 2, and no traceback; and text from a
robot must reach the terminal as plain text.

(Scenario-file fields with NaN, infinity, negative or huge speeds, zero-area or self-intersecting
obstacles, starts inside obstacles, unreachable tasks, duplicate ids, empty robot lists and
unicode ids are refused in one line already; ``launch/test_scenario.py``,
``launch/test_scenario_limits.py`` and ``launch/test_held_out_worlds.py`` hold them.)
"""

from __future__ import annotations

import io

import pytest
from rich.console import Console

from launch_scripts.drive.sim import simulate
from launch_scripts.evaluation.results import print_results_table, printable
from launch_scripts.scenario.generate import generate_scenario
from tests.support.cli_errors import assert_one_line, run_cli

MARKED_UP = "[/bold] \x1b[2J\x1b]0;owned\x07 \u202egnp.exe\u200b\nnext line"


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--a", "1e300,0", "--ka", "1", "--b", "1,0", "--kb", "1"], ("--a", "1e+300", "out of range")),
        (["--a", "0,0", "--ka", "1", "--b", "0,-2e6", "--kb", "1"], ("--b", "-2e+06", "out of range")),
        (["--movers", "0,0,1;1e7,0,1"], ("--movers (robot 2)", "1e+07", "out of range")),
        (["--box", "0,0", "--k-solo", "1", "--helper", "1,0", "--k-helper", "1", "--goal", "9e9,0",
          "--k-joint", "1"], ("--goal", "9e+09", "out of range")),
    ],
)  # fmt: skip
def test_meet_with_a_coordinate_beyond_the_geometrys_range_is_one_line(
    args: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    assert_one_line(*run_cli(["meet", *args], capsys), *needles)


PUSH = [
    "--box",
    "0,0",
    "--k-solo",
    "1",
    "--helper",
    "1,0",
    "--k-helper",
    "1",
    "--goal",
    "3,0",
    "--k-joint",
    "1",
]


def _with(args: list[str], flag: str, value: str) -> list[str]:
    return [value if i and args[i - 1] == flag else a for i, a in enumerate(args)]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (
            ["--a", "0,0", "--ka", "1e300", "--b", "1,0", "--kb", "1"],
            ("--ka", "speed 1e+300", "out of range"),
        ),
        (["--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1e-12"], ("--kb", "speed 1e-12", "out of range")),
        (["--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1", "--sa", "1e300"], ("--sa", "time 1e+300")),
        (_with(PUSH, "--k-solo", "1e300"), ("--k-solo", "speed 1e+300", "(or 0)")),
        (_with(PUSH, "--k-helper", "1e300"), ("--k-helper", "speed 1e+300", "out of range")),
        (_with(PUSH, "--k-joint", "1e300"), ("--k-joint", "speed 1e+300", "out of range")),
        ([*PUSH, "--box-ready", "1e300"], ("--box-ready", "time 1e+300", "out of range")),
        (["--movers", "0,0,1;1,0,1e300"], ("--movers", "robot 2", "speed 1e+300", "out of range")),
        (["--movers", "0,0,1,1e300;1,0,1"], ("--movers", "robot 1", "time 1e+300", "out of range")),
    ],
)
def test_meet_with_a_speed_or_time_beyond_the_geometrys_range_names_the_flag(
    args: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = run_cli(["meet", *args], capsys)
    assert_one_line(code, err, *needles)
    assert "Mover." not in err and "joint_speed" not in err  # meetpoint's field names are not the flags


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--seeds", "99999999999999999999999"], ("--seeds", "99999999999999999999999")),
        (["--first-seed", "-5"], ("--first-seed", "-5")),
        (["--robots", "300"], ("--robots", "300")),
        (["--tasks", "1001"], ("--tasks", "1001")),
        (["--node-limit", "0"], ("--node-limit", "0")),
    ],
)
def test_experiment_with_counts_no_scenario_accepts_is_one_line(
    args: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str], tmp_path: object
) -> None:
    assert_one_line(*run_cli(["experiment", *args, "--out", str(tmp_path)], capsys), *needles)


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["simulate", "warehouse", "--workers", "0"], ("--workers", "'0'", "--help")),
        (["run", "--robots", "x"], ("--robots", "'x'")),
        (["meet", "--a", "nan,0"], ("--a", "'nan'")),
        (["protocol", "schema"], ("--out",)),
        (["bogus"], ("'bogus'",)),
    ],
)
def test_a_flag_argparse_refuses_is_one_line_without_the_usage_block(
    args: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str]
) -> None:
    assert_one_line(*run_cli(args, capsys), *needles)


def test_printable_escapes_control_and_invisible_characters_and_keeps_the_rest() -> None:
    assert printable("plain [b]text[/b] ü 🤖") == "plain [b]text[/b] ü 🤖"
    assert printable(MARKED_UP) == "[/bold] \\x1b[2J\\x1b]0;owned\\x07 \\u202egnp.exe\\u200b\\nnext line"


def test_a_task_reason_with_markup_and_escapes_prints_as_plain_text() -> None:
    results = simulate(generate_scenario(0, 2, 2)).results  # the results JSON, as a dict
    results["tasks"][0]["reason"] = f"r1 failed: {MARKED_UP}"
    stream = io.StringIO()
    print_results_table(results, Console(file=stream, width=400, force_terminal=True))
    printed = stream.getvalue()
    assert f"r1 failed: {printable(MARKED_UP)}" in printed
    assert "\x07" not in printed and "\u202e" not in printed and "\x1b[2J" not in printed
