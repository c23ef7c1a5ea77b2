"""Smoke tests of `meetmarket figures`, `meetmarket meet` and the benchmark world generator.

The commands run on tiny inputs and must write non-empty PNGs; bad input must give one clear
line on stderr naming the flag / file / field and the value, exit 2, and no traceback.  The
printed numbers are checked against closed forms (docs/ERRATA.md), not against the solver itself.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from launch_scripts.cli import main
from launch_scripts.scenario.worldgen import random_free_points, random_world

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# Fig. 2 / Fig. 4 robots (ERRATA): R1 (0,0) k=2 from 0 s; R2 (1,0) k=1 from 0.2 s.
PUSH_FIG4 = [
    "meet", "--box", "0,0", "--k-solo", "2", "--helper", "1,0", "--k-helper", "1",
    "--helper-ready", "0.2", "--goal", "0.6,1.2", "--k-joint", "3",
]  # fmt: skip

WALL_TOML = """
[world]
bounds = [0, 0, 10, 6]
clearance = 0.0
obstacles = [[[4, 1], [6, 1], [6, 5], [4, 5]]]
"""


def assert_png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert len(data) > 5000, f"{path} is suspiciously small ({len(data)} bytes)"


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(args)
    except SystemExit as exc:  # argparse reports bad flags this way
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def assert_clean_error(code: int, err: str, *needles: str) -> None:
    assert code == 2
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    for needle in needles:
        assert needle in last, f"{needle!r} not in {last!r}"


# --- figures ----------------------------------------------------------------------------------


def test_figures_writes_every_figure_as_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run_cli(["figures", "--out", str(tmp_path / "figs"), "--dpi", "60"], capsys)
    assert code == 0, err
    written = [Path(line) for line in out.split()]
    names = sorted(p.name for p in written)
    assert names == [
        "fig1_visibility_meet.png",
        "fig2_locus.png",
        "fig3_locus_obstacles.png",
        "fig4_box_push.png",
        "fig5_search_pairs.png",
    ]
    for path in written:
        assert_png(path)


def test_figure_2_draws_the_closed_form_locus_and_meet_points(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Fig. 2's robots (ERRATA): R1 at (0, 0), 2 m/s from 0 s; R2 at (1, 0), 1 m/s from 0.2 s.

    A meet point q at time t has |q| = 2 t and |q - (1, 0)| = t - 0.2; the robots can meet from
    t = 0.4 s (head on: 2 t + (t - 0.2) = 1) to t = 0.8 s (R1 catching up: 2 t - (t - 0.2) = 1).
    """
    from launch_scripts.plots import figures

    drawn: list[Any] = []
    real_save = figures.save

    def keep(fig: Any, path: Path, dpi: int) -> Path:
        drawn.append(fig)
        return real_save(fig, path, dpi)

    monkeypatch.setattr(figures, "save", keep)
    assert_png(figures.figure2(tmp_path, 50))
    (ax,) = drawn[0].axes
    (locus,) = [line for line in ax.get_lines() if line.get_label().startswith("meet locus")]
    assert locus.get_label() == "meet locus, t in [0.4 s, 0.8 s]"
    points = np.column_stack([locus.get_xdata(), locus.get_ydata()])
    assert len(points) > 100
    t = np.hypot(points[:, 0], points[:, 1]) / 2.0  # from |q| = 2 t
    assert np.all((t > 0.4 - 1e-6) & (t < 0.8 + 1e-6))
    np.testing.assert_allclose(np.hypot(points[:, 0] - 1.0, points[:, 1]), t - 0.2, atol=1e-9)
    # the loop reaches both ends of the window: the head-on and the catch-up meetings
    assert t.min() == pytest.approx(0.4, abs=1e-6) and t.max() == pytest.approx(0.8, abs=1e-6)

    # the candidate meet points at t = 0.68 s: circles r1 = 1.36 m round R1, r2 = 0.48 m round R2
    r1, r2 = 1.36, 0.48
    x = (r1**2 - r2**2 + 1.0) / 2.0
    y = math.sqrt(r1**2 - x**2)
    (candidates,) = [c for c in ax.collections if c.get_label().startswith("candidate meet points")]
    found = sorted(map(tuple, np.asarray(candidates.get_offsets()).tolist()), key=lambda q: q[1])
    assert found == [pytest.approx((x, -y), abs=1e-9), pytest.approx((x, y), abs=1e-9)]
    labels = [line.get_label() for line in ax.patches]
    assert "R1 reach at t = 0.68 s (r = 1.36 m)" in labels
    assert "R2 reach at t = 0.68 s (r = 0.48 m)" in labels


def test_figures_only_draws_the_chosen_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run_cli(["figures", "--out", str(tmp_path), "--only", "2", "--dpi", "50"], capsys)
    assert code == 0
    assert [Path(p).name for p in out.split()] == ["fig2_locus.png"]


def test_figures_out_that_is_a_file_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "taken"
    target.write_text("not a directory")
    code, _, err = run_cli(["figures", "--out", str(target)], capsys)
    assert_clean_error(code, err, "--out", str(target), "not a directory")


# --- meet: rendezvous ---------------------------------------------------------------------------


def test_meet_rendezvous_in_free_plane_is_the_closed_form(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # T* = max(s1, s2, (L + k1 s1 + k2 s2) / (k1 + k2)) = (1 + 0.2) / 3 = 0.4 s, at x = 0.8.
    args = ["meet", "--a", "0,0", "--ka", "2", "--b", "1,0", "--kb", "1", "--sb", "0.2", "--json"]
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    r = json.loads(out)
    assert r["time"] == pytest.approx(0.4, abs=1e-9)
    assert r["point"] == pytest.approx([0.8, 0.0], abs=1e-9)
    assert r["a"]["wait"] == pytest.approx(0.0, abs=1e-9)
    assert r["b"]["wait"] == pytest.approx(0.0, abs=1e-9)


def test_meet_rendezvous_around_a_wall_with_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = tmp_path / "wall.toml"
    world.write_text(WALL_TOML)
    plot = tmp_path / "meet.png"
    args = ["meet", "--world", str(world), "--a", "1,3", "--ka", "1", "--b", "9,3", "--kb", "1",
            "--plot", str(plot)]  # fmt: skip
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    # Equal speeds: they meet half way along the shortest path over two corners of the wall.
    half = (2 * math.hypot(3, 2) + 2) / 2
    assert f"{half:.4f} s" in out
    assert "meet point" in out
    assert_png(plot)


def test_meet_rendezvous_negative_coordinates_and_region(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["meet", "--a", "-2,0", "--ka", "1", "--b", "2,0", "--kb", "1",
            "--region", "-0.5,1 0.5,1 0.5,2 -0.5,2", "--json"]  # fmt: skip
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    r = json.loads(out)
    # Earliest point of the square region for two robots of equal speed: its bottom midpoint.
    assert r["point"] == pytest.approx([0.0, 1.0], abs=1e-6)
    assert r["time"] == pytest.approx(math.hypot(2, 1), abs=1e-6)


# --- meet: box push ---------------------------------------------------------------------------


def test_meet_box_push_fig4_solo_beats_team(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plot = tmp_path / "push.png"
    code, out, err = run_cli([*PUSH_FIG4, "--plot", str(plot)], capsys)
    assert code == 0, err
    solo = math.hypot(0.6, 1.2) / 2
    assert f"solo finish   {solo:.4f} s" in out
    assert "team finish   0.782" in out  # ERRATA: about 0.7821 s
    assert "better        solo" in out
    assert_png(plot)


def test_meet_box_push_json_k_solo_zero_is_null(capsys: pytest.CaptureFixture[str]) -> None:
    args = [a if a != "2" else "0" for a in PUSH_FIG4] + ["--json"]
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    r = json.loads(out)
    assert r["solo_finish_time"] is None  # impossible alone, strict JSON
    assert r["better"] == "team"
    assert r["finish_time"] == pytest.approx(r["team_finish_time"])
    for key in ("pairs_total", "pairs_evaluated", "seconds"):
        assert key in r["stats"]


def test_meet_gathering_of_three_is_where_all_arrive_together(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # (1, 2) is sqrt(5) m from (0, 0) and (2, 4), 2 sqrt(5) m from (5, 0) at twice the speed: all
    # three arrive at sqrt(5) s.  No point is earlier: robots 1 and 3 alone need sqrt(5) s (half
    # of their 2 sqrt(5) m gap at 1 m/s each), and (1, 2) is their midpoint.
    plot = tmp_path / "gather.png"
    args = ["meet", "--movers", "0,0,1;5,0,2;2,4,1", "--json", "--plot", str(plot)]
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    r = json.loads(out)
    assert r["kind"] == "gather" and len(r["robots"]) == 3
    assert r["time"] == pytest.approx(math.sqrt(5.0), abs=1e-9)
    assert r["point"] == pytest.approx([1.0, 2.0], abs=1e-9)
    assert [s["wait"] for s in r["robots"]] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    assert_png(plot)
    # A ready time delays one robot: the others wait for it.
    code, out, err = run_cli(["meet", "--movers", "0,0,1;4,0,1,3", "--json"], capsys)
    assert code == 0, err
    r = json.loads(out)
    assert r["time"] == pytest.approx(3.5, abs=1e-9)  # max(s, (L + k1 s1 + k2 s2)/(k1 + k2)) = 7/2


# --- meet: bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--a", "1;2", "--ka", "1", "--b", "0,0", "--kb", "1"], ["--a", "1;2"]),
        (["--a", "0,0", "--ka", "-1", "--b", "1,0", "--kb", "1"], ["--ka", "-1"]),
        (["--a", "0,0", "--ka", "nan", "--b", "1,0", "--kb", "1"], ["--ka", "nan"]),
        (["--a", "0,0", "--ka", "1", "--b", "1,0"], ["--kb"]),
        ([], ["nothing to compute"]),
        (["--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1", "--goal", "2,2"], ["not both"]),
        ([*PUSH_FIG4[1:-2]], ["--k-joint"]),
        (
            ["--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1", "--region", "0,0 1,1"],
            ["--region"],
        ),
        (["--movers", "0,0,1"], ["--movers", "at least 2 robots"]),
        (["--movers", "0,0,1;5,0"], ["--movers", "robot 2", "X,Y,K"]),
        (["--movers", "0,0,1;5,0,-2"], ["--movers", "robot 2", "speed must be > 0"]),
        (["--movers", "0,0,1;5,0,1", "--a", "1,1"], ["not both", "--a"]),
    ],
)
def test_meet_bad_flags_are_one_line_errors(
    args: list[str], needles: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run_cli(["meet", *args], capsys)
    assert_clean_error(code, err, *needles)


def test_meet_point_inside_an_obstacle_names_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    world = tmp_path / "wall.toml"
    world.write_text(WALL_TOML)
    args = ["meet", "--world", str(world), "--a", "5,3", "--ka", "1", "--b", "9,3", "--kb", "1"]
    code, _, err = run_cli(args, capsys)
    assert_clean_error(code, err, "--a", "5,3", "inside an obstacle")


@pytest.mark.parametrize(
    ("toml", "needles"),
    [
        ("[world]\nbounds = [0, 0, 10]\n", ["world.bounds", "[0, 0, 10]"]),
        ("[world]\nbounds = [0, 0, 10, 6]\nclearance = -1\n", ["world.clearance", "-1"]),
        (
            "[world]\nbounds = [0, 0, 10, 6]\nobstacles = [[[1, 1], [2, 'x'], [1, 2]]]\n",
            ["world.obstacles[0][1][1]", "'x'"],
        ),
        (
            "[world]\nbounds = [0, 0, 10, 6]\nobstacles = [[[1, 1], [2, 2]]]\n",
            ["world.obstacles[0]"],
        ),
        (
            "[world]\nbounds = [0, 0, 10, 6]\nobstacles = [[[1, 1], [3, 3], [3, 1], [1, 3]]]\n",
            ["obstacles[0]"],
        ),  # self-intersecting bow tie: reported by meetpoint, file named
        ("[world\n", ["invalid TOML"]),
        ("[world]\nbounds = [0, 0, 10, 6]\nobstacle = []\n", ["world.obstacle", "unknown"]),
    ],
)
def test_meet_bad_world_file_names_file_and_field(
    toml: str, needles: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    world = tmp_path / "bad.toml"
    world.write_text(toml)
    args = ["meet", "--world", str(world), "--a", "0.5,0.5", "--ka", "1", "--b", "9,5", "--kb", "1"]
    code, _, err = run_cli(args, capsys)
    assert_clean_error(code, err, str(world), *needles)


def test_meet_missing_world_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.toml"
    args = ["meet", "--world", str(missing), "--a", "0,0", "--ka", "1", "--b", "1,0", "--kb", "1"]
    code, _, err = run_cli(args, capsys)
    assert_clean_error(code, err, "--world", str(missing), "no such file")


def test_meet_plot_into_missing_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plot = tmp_path / "no" / "such" / "dir.png"
    code, _, err = run_cli([*PUSH_FIG4, "--plot", str(plot)], capsys)
    assert_clean_error(code, err, "--plot", "does not exist")


def test_meet_plot_to_a_file_name_that_is_no_image_format(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "push.txt"
    code, _, err = run_cli([*PUSH_FIG4, "--plot", str(plot)], capsys)
    assert_clean_error(code, err, "--plot", str(plot), "'txt' is not an image format")
    assert not plot.exists()


def test_meet_bad_input_from_a_real_process_has_no_traceback(tmp_path: Path) -> None:
    world = tmp_path / "wall.toml"
    world.write_text(WALL_TOML)
    proc = subprocess.run(
        [sys.executable, "-m", "launch_scripts.cli", "meet", "--world", str(world),
         "--box", "5,3", "--k-solo", "1", "--helper", "1,1", "--k-helper", "1",
         "--goal", "9,3", "--k-joint", "2"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert "--box" in proc.stderr and "5,3" in proc.stderr


# --- the benchmarks' world generator ----------------------------------------------------------


@pytest.mark.parametrize("target", [3, 17, 50, 203])
def test_random_world_hits_the_vertex_count_with_disjoint_valid_obstacles(target: int) -> None:
    spec = random_world(target, seed=target)
    assert spec.vertex_count == target
    inner = box(*spec.bounds).buffer(-spec.gap * 0.999)
    polys = [Polygon(o) for o in spec.obstacles]
    for p in polys:
        assert p.is_valid and p.area > 0
        assert p.exterior.is_ccw
        assert inner.contains(p)
    for i, p in enumerate(polys):
        for q in polys[i + 1 :]:
            assert p.distance(q) >= spec.gap * 0.999


def test_random_world_is_deterministic_and_seed_dependent() -> None:
    assert random_world(60, seed=3) == random_world(60, seed=3)
    assert random_world(60, seed=3).obstacles != random_world(60, seed=4).obstacles


def test_random_free_points_keep_their_margin() -> None:
    import numpy as np

    spec = random_world(40, seed=1)
    pts = random_free_points(spec, 50, np.random.default_rng(0))
    assert len(pts) == 50
    polys = [Polygon(o) for o in spec.obstacles]
    xmin, ymin, xmax, ymax = spec.bounds
    margin = spec.gap / 2 * 0.999
    for x, y in pts:
        from shapely.geometry import Point

        assert all(p.distance(Point(x, y)) >= margin for p in polys)
        assert min(x - xmin, xmax - x, y - ymin, ymax - y) >= margin  # and from the boundary
