"""``meetmarket figures --out DIR``: the paper's figures, redrawn with ERRATA's numbers.

Every number drawn or printed comes from :mod:`meetpoint` at run time (nothing is hard-coded but
the inputs of each figure), so a figure is also a visual check of the solver:

* ``fig1_visibility_meet.png`` — Fig. 1: the visibility graph of a five-obstacle world (left) and
  the time-optimal meet on the shortest path when the left robot is twice as fast (right).
* ``fig2_locus.png`` — Fig. 2: the Theorem 2 locus for k1 = 2, k2 = 1, d = 1, dt = 0.2 s with the
  reach circles at t = 0.68 s and the valid window [0.4 s, 0.8 s] (ERRATA; the paper printed 0.6).
* ``fig3_locus_obstacles.png`` — Fig. 3: the locus from the robots' last visibility nodes in the
  Fig. 1 world; points inside obstacles are discarded (and points the last nodes cannot see).
* ``fig4_box_push.png`` — Fig. 4: the box-push optimum (k_joint = 3, goal (0.6, 1.2)) against
  pushing alone, and the finish time along the locus.
* ``fig5_search_pairs.png`` — the node-pair search (Sec. IV): which node pairs one bounded
  box-push search evaluated and which it pruned.

Images are written with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.patches import Circle

from launch_scripts.plots.drawing import (
    GOAL,
    GRAPH,
    MEET,
    ROBOT_A,
    ROBOT_B,
    draw_bounds,
    draw_obstacles,
    draw_path,
    finish_axes,
    new_axes,
    save,
)
from meetpoint.types import polyline_length

Point = tuple[float, float]
Array = npt.NDArray[np.float64]

# The Fig. 1 world (metres): five obstacles between two robots on the far left and right.  As in
# the paper, R1's last visibility node is the bottom corner of the six-sided obstacle and R2 sees
# the meet point from its start (Fig. 3).
FIG1_OBSTACLES: list[list[Point]] = [
    [(2.0, 1.0), (3.2, 1.4), (2.9, 3.0), (1.6, 2.7)],
    [(4.6, 3.0), (5.6, 3.5), (5.6, 4.7), (4.6, 5.2), (3.6, 4.7), (3.6, 3.5)],
    [(5.4, 0.7), (6.0, 2.4), (4.2, 2.2)],
    [(6.6, 3.6), (7.8, 3.6), (7.8, 5.4), (6.6, 5.4)],
    [(7.0, 1.0), (7.4, 2.0), (8.6, 1.8), (8.2, 2.9), (6.6, 2.7)],
]
FIG1_BOUNDS = (0.0, 0.0, 10.0, 6.0)
FIG1_A: Point = (0.5, 3.8)
FIG1_B: Point = (9.5, 3.1)
FIG1_KA, FIG1_KB = 2.0, 1.0

# Fig. 2 / Fig. 4 (ERRATA): R1 at (0, 0) from t = 0, R2 at (d, 0) from dt.
FIG2_K1, FIG2_K2, FIG2_D, FIG2_DT, FIG2_T = 2.0, 1.0, 1.0, 0.2, 0.68
FIG4_GOAL: Point = (0.6, 1.2)
FIG4_K_JOINT = 3.0


def locus_branches(
    p1: Point,
    p2: Point,
    k1: float,
    k2: float,
    dt: float,
    window: tuple[float, float],
    samples: int = 600,
    horizon: float | None = None,
) -> tuple[Array, list[Array]]:
    """Sampled meet times in ``window`` and, per time, the 0-2 locus points (Thm 2 + Cor. 1).

    An unbounded window (``math.inf``) is cut at ``horizon`` seconds after its start.
    """
    from meetpoint import meet_points

    lo, hi = window
    if not math.isfinite(hi):
        hi = lo + (horizon if horizon is not None else 2.0 * math.dist(p1, p2) / max(k1, k2) + 1.0)
    # Denser near the ends, where the locus turns fastest.
    u = (1.0 - np.cos(np.linspace(0.0, math.pi, samples))) / 2.0
    times = lo + (hi - lo) * u
    pts = [np.asarray(meet_points(p1, p2, k1, k2, dt, float(t)), dtype=float).reshape(-1, 2) for t in times]
    return times, pts


def split_branches(p1: Point, p2: Point, times: Array, pts: list[Array]) -> tuple[Array, Array]:
    """The two branches of a sampled locus (left and right of the line p1 -> p2), each ordered in t,
    joined into one closed loop through the window's end points."""
    ux, uy = p2[0] - p1[0], p2[1] - p1[1]
    left: list[Array] = []
    right: list[Array] = []
    for group in pts:
        for q in group:
            side = ux * (q[1] - p1[1]) - uy * (q[0] - p1[0])
            (left if side >= 0 else right).append(q)
            if len(group) == 1:  # a touching point lies on both branches
                (right if side >= 0 else left).append(q)
    left_arr = np.asarray(left, dtype=np.float64).reshape(-1, 2)
    right_arr = np.asarray(right, dtype=np.float64).reshape(-1, 2)
    return left_arr, right_arr


def draw_locus(ax: Axes, p1: Point, p2: Point, times: Array, pts: list[Array], **kwargs: Any) -> None:
    left, right = split_branches(p1, p2, times, pts)
    loop = np.vstack([left, right[::-1]]) if len(right) else left
    if len(loop):
        ax.plot(loop[:, 0], loop[:, 1], **kwargs)


# --- the figures -------------------------------------------------------------------------------


def fig1_world() -> Any:
    from meetpoint import World

    return World(obstacles=FIG1_OBSTACLES, bounds=FIG1_BOUNDS, clearance=0.0)


def visibility_edges(world: Any, nodes: Sequence[Point]) -> list[tuple[Point, Point]]:
    """Every pair of nodes that see each other (the paper's full visibility graph, Fig. 1)."""
    return [(a, b) for i, a in enumerate(nodes) for b in nodes[i + 1 :] if world.visible(a, b)]


def figure1(out: Path, dpi: int) -> Path:
    from meetpoint import Mover, rendezvous

    world = fig1_world()
    a, b = Mover(FIG1_A, FIG1_KA), Mover(FIG1_B, FIG1_KB)
    meeting = rendezvous(world, a, b)
    corners = [p for o in FIG1_OBSTACLES for p in o]
    edges = visibility_edges(world, [FIG1_A, FIG1_B, *corners])
    path = world.path(FIG1_A, FIG1_B)
    length = world.distance(FIG1_A, FIG1_B)

    fig, (left, right) = new_axes(13.0, 5.4, ncols=2)
    for ax in (left, right):
        draw_bounds(ax, FIG1_BOUNDS)
        draw_obstacles(ax, FIG1_OBSTACLES)
    for i, (p, q) in enumerate(edges):
        left.plot(
            [p[0], q[0]],
            [p[1], q[1]],
            color=GRAPH,
            lw=0.6,
            zorder=1,
            label=f"visibility edge ({len(edges)})" if i == 0 else None,
        )
    left.scatter(*zip(*corners, strict=True), s=12, color="black", zorder=3, label="corner (node)")
    for ax in (left, right):
        ax.scatter(
            *FIG1_A,
            s=90,
            color=ROBOT_A,
            zorder=5,
            edgecolor="black",
            label=f"R1 (k1 = {FIG1_KA:g} m/s)",
        )
        ax.scatter(
            *FIG1_B,
            s=90,
            color=ROBOT_B,
            zorder=5,
            edgecolor="black",
            label=f"R2 (k2 = {FIG1_KB:g} m/s)",
        )
    finish_axes(left, "Fig. 1 (left): visibility graph (obstacle corners and robots)", "below")

    draw_path(
        right,
        path,
        color="black",
        lw=1.2,
        ls="--",
        zorder=3,
        label=f"shortest path R1-R2, {length:.3f} m",
    )
    draw_path(
        right,
        meeting.path_a,
        color=ROBOT_A,
        lw=2.6,
        zorder=4,
        label=f"R1 to meet: {polyline_length(meeting.path_a):.3f} m",
    )
    draw_path(
        right,
        meeting.path_b,
        color=ROBOT_B,
        lw=2.6,
        zorder=4,
        label=f"R2 to meet: {polyline_length(meeting.path_b):.3f} m",
    )
    right.scatter(
        *meeting.point,
        s=120,
        color=MEET,
        edgecolor="black",
        zorder=6,
        label=f"meet point ({meeting.point[0]:.3f}, {meeting.point[1]:.3f}), t = {meeting.time:.3f} s",
    )
    finish_axes(
        right,
        "Fig. 1 (right): time-optimal meet, R1 twice as fast (Thm 1: d1 = 2/3 d_P)",
        legend="below",
    )
    return save(fig, out / "fig1_visibility_meet.png", dpi)


def figure2(out: Path, dpi: int) -> Path:
    from meetpoint import meet_points, meet_window

    k1, k2, d, dt, t_show = FIG2_K1, FIG2_K2, FIG2_D, FIG2_DT, FIG2_T
    p1, p2 = (0.0, 0.0), (d, 0.0)
    window = meet_window(d, k1, k2, dt)
    if window is None:
        raise RuntimeError("meet_window returned no window for the Fig. 2 robots")
    lo, hi = window
    times, pts = locus_branches(p1, p2, k1, k2, dt, window)
    shown = np.asarray(meet_points(p1, p2, k1, k2, dt, t_show), dtype=float).reshape(-1, 2)

    fig, ax = new_axes(7.5, 6.4)
    # Reach circles at a few times, lighter (the paper's solid = R1, dashed = R2).
    for t in np.linspace(lo, hi, 5):
        ax.add_patch(Circle(p1, k1 * t, fill=False, color=ROBOT_A, alpha=0.18, lw=0.8))
        if t >= dt:
            ax.add_patch(Circle(p2, k2 * (t - dt), fill=False, color=ROBOT_B, alpha=0.25, lw=0.8, ls="--"))
    ax.add_patch(
        Circle(
            p1,
            k1 * t_show,
            fill=False,
            color=ROBOT_A,
            lw=1.4,
            label=f"R1 reach at t = {t_show:g} s (r = {k1 * t_show:.2f} m)",
        )
    )
    ax.add_patch(
        Circle(
            p2,
            k2 * (t_show - dt),
            fill=False,
            color=ROBOT_B,
            lw=1.4,
            ls="--",
            label=f"R2 reach at t = {t_show:g} s (r = {k2 * (t_show - dt):.2f} m)",
        )
    )
    draw_locus(
        ax,
        p1,
        p2,
        times,
        pts,
        color="black",
        lw=2.2,
        label=f"meet locus, t in [{lo:.3g} s, {hi:.3g} s]",
    )
    for t, name in ((lo, "t_l"), (hi, "t_u")):
        q = np.asarray(meet_points(p1, p2, k1, k2, dt, t), dtype=float).reshape(-1, 2)
        if len(q):
            ax.scatter(q[:1, 0], q[:1, 1], marker="s", s=40, color="black", zorder=6)
            ax.annotate(f"{name} = {t:.3g} s", q[0], textcoords="offset points", xytext=(6, -14), fontsize=9)
    ax.scatter(
        shown[:, 0],
        shown[:, 1],
        s=80,
        color=MEET,
        edgecolor="black",
        zorder=7,
        label=f"candidate meet points at t = {t_show:g} s",
    )
    for q in shown:
        ax.annotate(f"({q[0]:.3f}, {q[1]:.3f})", q, textcoords="offset points", xytext=(8, 4), fontsize=9)
    ax.scatter(
        *p1,
        s=90,
        color=ROBOT_A,
        edgecolor="black",
        zorder=8,
        label=f"R1 (0, 0), k1 = {k1:g} m/s, from 0 s",
    )
    ax.scatter(
        *p2,
        s=90,
        color=ROBOT_B,
        edgecolor="black",
        zorder=8,
        label=f"R2 ({d:g}, 0), k2 = {k2:g} m/s, from {dt:g} s",
    )
    r = k1 * hi
    ax.set_xlim(-r * 1.05, r * 1.05)
    ax.set_ylim(-r * 1.05, r * 1.05)
    finish_axes(
        ax,
        f"Fig. 2: meet locus, k1 = {k1:g}, k2 = {k2:g}, d = {d:g} m, dt = {dt:g} s\n"
        f"valid meet times [{lo:.3g} s, {hi:.3g} s] (ERRATA; printed as [0.4, 0.6])",
        legend="lower left",
    )
    return save(fig, out / "fig2_locus.png", dpi)


def last_node(path: Sequence[Sequence[float]]) -> tuple[Point, float]:
    """A path's last bend before its end point (its start if straight) and the length up to it."""
    pts = [(float(p[0]), float(p[1])) for p in path]
    if len(pts) < 2:
        return pts[0], 0.0
    return pts[-2], polyline_length(pts[:-1])


def _scatter(ax: Axes, pts: Sequence[Point], **kwargs: Any) -> None:
    if pts:
        xs, ys = zip(*pts, strict=True)
        ax.scatter(xs, ys, **kwargs)


def figure3(out: Path, dpi: int) -> Path:
    from meetpoint import Mover, meet_window, rendezvous

    world = fig1_world()
    k1, k2 = FIG1_KA, FIG1_KB
    meeting = rendezvous(world, Mover(FIG1_A, k1), Mover(FIG1_B, k2))
    n1, l1 = last_node(meeting.path_a)
    n2, l2 = last_node(meeting.path_b)
    tau1, tau2 = l1 / k1, l2 / k2  # arrival times at the last nodes (s)
    dt = tau2 - tau1
    d = math.dist(n1, n2)
    window = meet_window(d, k1, k2, dt)
    if window is None:
        raise RuntimeError("no meet window from the Fig. 3 last nodes")
    _, pts = locus_branches(n1, n2, k1, k2, dt, window, samples=1500, horizon=6.0)
    xmin, ymin, xmax, ymax = FIG1_BOUNDS
    valid, hidden, blocked, outside = [], [], [], []
    for group in pts:
        for q in group:
            qt = (float(q[0]), float(q[1]))
            if not (xmin <= qt[0] <= xmax and ymin <= qt[1] <= ymax):
                outside.append(qt)
            elif not world.is_free(qt):
                blocked.append(qt)
            elif world.visible(n1, qt) and world.visible(n2, qt):
                valid.append(qt)
            else:
                hidden.append(qt)

    fig, ax = new_axes(12.5, 5.6)
    draw_bounds(ax, FIG1_BOUNDS)
    draw_obstacles(ax, FIG1_OBSTACLES)
    draw_path(ax, meeting.path_a, color=ROBOT_A, lw=2.0, zorder=4, label="R1's path (Fig. 1)")
    draw_path(ax, meeting.path_b, color=ROBOT_B, lw=2.0, zorder=4, label="R2's path (Fig. 1)")
    _scatter(
        ax,
        valid,
        s=6,
        color=MEET,
        zorder=5,
        label=f"meet locus: free, seen from both last nodes ({len(valid)} samples)",
    )
    _scatter(
        ax,
        hidden,
        s=6,
        color="#ff9f1c",
        zorder=5,
        label=f"free but hidden from a last node: discarded ({len(hidden)})",
    )
    _scatter(
        ax,
        blocked,
        s=9,
        marker="x",
        lw=0.8,
        color="#e377c2",
        zorder=5,
        label=f"inside an obstacle: discarded ({len(blocked)})",
    )
    _scatter(
        ax, outside, s=4, color="#c7c7c7", zorder=5, label=f"outside the world: discarded ({len(outside)})"
    )
    ax.scatter(
        *n1,
        s=110,
        marker="D",
        color=ROBOT_A,
        edgecolor="black",
        zorder=7,
        label=f"R1's last node ({n1[0]:.2f}, {n1[1]:.2f}), reached at {tau1:.3f} s",
    )
    ax.scatter(
        *n2,
        s=110,
        marker="D",
        color=ROBOT_B,
        edgecolor="black",
        zorder=7,
        label=f"R2's last node ({n2[0]:.2f}, {n2[1]:.2f}), reached at {tau2:.3f} s",
    )
    ax.scatter(
        *meeting.point,
        s=130,
        color="white",
        edgecolor="black",
        zorder=8,
        lw=1.6,
        label=f"time-optimal meet (Fig. 1), t = {meeting.time:.3f} s",
    )
    ax.scatter(*FIG1_A, s=80, color=ROBOT_A, edgecolor="black", zorder=6)
    ax.scatter(*FIG1_B, s=80, color=ROBOT_B, edgecolor="black", zorder=6)
    lo, hi = window
    hi_txt = "inf" if not math.isfinite(hi) else f"{hi:.3f}"
    finish_axes(
        ax,
        "Fig. 3: meet locus from the last visibility nodes\n"
        f"d = {d:.3f} m, dt = {dt:.3f} s, t in [{lo:.3f}, {hi_txt}] s after R1 "
        "reaches its node",
        legend="right",
    )
    return save(fig, out / "fig3_locus_obstacles.png", dpi)


def figure4(out: Path, dpi: int) -> Path:
    from meetpoint import Mover, World, box_push, meet_window

    k1, k2, d, dt, k3 = FIG2_K1, FIG2_K2, FIG2_D, FIG2_DT, FIG4_K_JOINT
    p1, p2, goal = (0.0, 0.0), (d, 0.0), FIG4_GOAL
    world = World(obstacles=[], bounds=None, clearance=0.0)  # the free plane of Figs. 2 and 4
    plan = box_push(world, Mover(p1, k1, 0.0), Mover(p2, k2, dt), goal, k3)
    window = meet_window(d, k1, k2, dt)
    if window is None or plan.meet is None:
        raise RuntimeError("the Fig. 4 robots have no team plan")
    times, pts = locus_branches(p1, p2, k1, k2, dt, window, samples=1200)
    m = plan.meet.point
    team, solo = plan.team_finish_time, plan.solo_finish_time
    better = "pushing alone" if solo <= team else "the team"

    fig, (ax, ax_t) = new_axes(13.0, 6.4, ncols=2)
    draw_locus(ax, p1, p2, times, pts, color="#7f7f7f", lw=1.4, label="meet locus (Fig. 2)")
    draw_path(
        ax,
        [p1, goal],
        color=ROBOT_A,
        lw=1.6,
        ls="--",
        zorder=3,
        label=f"solo push at {k1:g} m/s: finish {solo:.4f} s",
    )
    draw_path(ax, plan.meet.path_a, color=ROBOT_A, lw=2.4, zorder=4, label="box (R1) to the meet")
    draw_path(ax, plan.meet.path_b, color=ROBOT_B, lw=2.4, zorder=4, label="R2 to the meet")
    draw_path(
        ax, [m, goal], color=MEET, lw=2.4, zorder=4, label=f"joint push at {k3:g} m/s: finish {team:.4f} s"
    )
    ax.scatter(
        *m,
        s=120,
        color=MEET,
        edgecolor="black",
        zorder=6,
        label=f"best team meet ({m[0]:.3f}, {m[1]:.3f}) at t = {plan.meet.time:.3f} s",
    )
    ax.scatter(
        *p1, s=90, color=ROBOT_A, edgecolor="black", zorder=7, label="R1 with the box at (0, 0), from 0 s"
    )
    ax.scatter(
        *p2,
        s=90,
        color=ROBOT_B,
        edgecolor="black",
        zorder=7,
        label=f"R2 at ({d:g}, 0), {k2:g} m/s, from {dt:g} s",
    )
    ax.scatter(*goal, s=180, marker="*", color=GOAL, edgecolor="black", zorder=7, label=f"goal {goal}")
    ax.text(
        0.98,
        0.03,
        f"{better} is better:\nsolo {solo:.4f} s < team {team:.4f} s"
        if solo <= team
        else f"{better} is better:\nteam {team:.4f} s < solo {solo:.4f} s",
        transform=ax.transAxes,
        ha="right",
        va="bottom",
        fontsize=10,
        bbox={"boxstyle": "round", "facecolor": "#fff6d5", "edgecolor": "#c9a227"},
    )
    ax.set_xlim(-0.3, 1.8)
    ax.set_ylim(-0.5, 1.35)
    finish_axes(ax, f"Fig. 4: box push, k_joint = {k3:g} m/s, goal {goal}", legend="below")

    # Finish time along each branch of the locus: tau(t) = t + |goal - m(t)| / k3 (Sec. III).
    upper, lower = _branch_times(p1, p2, times, pts)
    for (tt, qq), name, style in (
        (upper, "upper branch (y > 0)", "-"),
        (lower, "lower branch (y < 0)", "--"),
    ):
        if len(tt):
            tau = tt + np.hypot(goal[0] - qq[:, 0], goal[1] - qq[:, 1]) / k3
            ax_t.plot(tt, tau, color="black", ls=style, lw=1.5, label=f"team finish, {name}")
    ax_t.axhline(solo, color=ROBOT_A, ls=":", lw=1.8, label=f"solo finish {solo:.4f} s")
    ax_t.scatter(
        [plan.meet.time],
        [team],
        s=80,
        color=MEET,
        edgecolor="black",
        zorder=5,
        label=f"team optimum {team:.4f} s at t = {plan.meet.time:.3f} s",
    )
    ax_t.set_xlabel("meet time t (s)")
    ax_t.set_ylabel("finish time at the goal (s)")
    ax_t.set_title("finish time if they meet on the locus at time t (Sec. III, Eqn. 13)", fontsize=10)
    ax_t.grid(True, color="#e6e6e6", lw=0.6)
    ax_t.legend(fontsize=8, loc="upper left")
    return save(fig, out / "fig4_box_push.png", dpi)


def _branch_times(
    p1: Point, p2: Point, times: Array, pts: list[Array]
) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
    """(times, points) of the locus left of p1 -> p2 and of the one right of it."""
    ux, uy = p2[0] - p1[0], p2[1] - p1[1]
    branches: dict[bool, tuple[list[float], list[Array]]] = {True: ([], []), False: ([], [])}
    for t, group in zip(times, pts, strict=True):
        for q in group:
            side = ux * (q[1] - p1[1]) - uy * (q[0] - p1[0]) >= 0
            branches[side][0].append(float(t))
            branches[side][1].append(q)
    out = []
    for side in (True, False):
        tt, qq = branches[side]
        out.append((np.asarray(tt), np.asarray(qq, dtype=float).reshape(-1, 2)))
    return out[0], out[1]


# Fig. 5: a mid-sized random world where the bounded search has something to prune.
FIG5_VERTICES = 60
FIG5_SEED = 5


def figure5(out: Path, dpi: int) -> Path:
    from launch_scripts.scenario.worldgen import random_free_points, random_world
    from meetpoint import Mover, World, box_push

    spec = random_world(FIG5_VERTICES, seed=FIG5_SEED)
    world = World(**spec.as_kwargs())  # type: ignore[arg-type]
    rng = np.random.default_rng(FIG5_SEED)
    box_p, helper_p, goal = random_free_points(spec, 3, rng)
    box, helper, k_joint = Mover(box_p, 0.5), Mover(helper_p, 1.0), 1.5
    trace = _trace_pairs(world, box, helper, goal, k_joint)
    plan = box_push(world, box, helper, goal, k_joint, search="bounded")
    evaluated, pruned = trace["evaluated"], trace["pruned"]
    total = len(evaluated) + len(pruned)

    fig, (ax, ax_m) = new_axes(15.0, 7.2, ncols=2)
    draw_bounds(ax, spec.bounds)
    draw_obstacles(ax, spec.obstacles)
    for i, (p, q) in enumerate(evaluated):
        ax.plot(
            [p[0], q[0]],
            [p[1], q[1]],
            color="#ff7f0e",
            lw=0.9,
            alpha=0.85,
            zorder=3,
            label=f"evaluated pair: box-side node - helper-side node ({len(evaluated)})" if i == 0 else None,
        )
    if plan.meet is not None:
        draw_path(ax, plan.meet.path_a, color=ROBOT_A, lw=2.2, zorder=5, label="box to the meet")
        draw_path(ax, plan.meet.path_b, color=ROBOT_B, lw=2.2, zorder=5, label="helper to the meet")
        ax.scatter(
            *plan.meet.point,
            s=110,
            color=MEET,
            edgecolor="black",
            zorder=7,
            label=f"team meet, team finish {plan.team_finish_time:.3f} s",
        )
    draw_path(
        ax,
        plan.box_route,
        color=GOAL,
        lw=2.0,
        ls="--",
        zorder=5,
        label=f"box route ({'team' if plan.uses_team else 'solo'}), finish {plan.finish_time:.3f} s",
    )
    ax.scatter(
        *box_p,
        s=120,
        marker="s",
        color=ROBOT_A,
        edgecolor="black",
        zorder=8,
        label=f"box, alone {box.speed:g} m/s (solo {plan.solo_finish_time:.3f} s)",
    )
    ax.scatter(
        *helper_p, s=90, color=ROBOT_B, edgecolor="black", zorder=8, label=f"helper, {helper.speed:g} m/s"
    )
    ax.scatter(*goal, s=170, marker="*", color=GOAL, edgecolor="black", zorder=8, label="goal")
    finish_axes(
        ax,
        f"Fig. 5 (left): the {len(evaluated)} node pairs a bounded search evaluated (joint {k_joint:g} m/s)",
        legend="below",
    )

    # Right: every pair as a cell, box-side nodes by geodesic distance from the box, helper-side
    # nodes by distance from the helper, so the evaluated ones cluster where bounds are low.
    box_nodes = sorted({p for p, _ in evaluated + pruned}, key=lambda p: world.distance(box_p, p))
    helper_nodes = sorted({q for _, q in evaluated + pruned}, key=lambda q: world.distance(helper_p, q))
    bi = {p: i for i, p in enumerate(box_nodes)}
    hi = {q: j for j, q in enumerate(helper_nodes)}
    grid = np.zeros((len(box_nodes), len(helper_nodes)))
    for p, q in evaluated:
        grid[bi[p], hi[q]] = 1.0
    from matplotlib.colors import ListedColormap

    ax_m.imshow(
        grid,
        cmap=ListedColormap(["#e8e8e8", "#ff7f0e"]),
        vmin=0,
        vmax=1,
        origin="lower",
        interpolation="nearest",
        aspect="equal",
    )
    if plan.meet is not None and len(plan.meet.path_a) >= 2 and len(plan.meet.path_b) >= 2:
        best = (tuple(plan.meet.path_a[-2]), tuple(plan.meet.path_b[-2]))  # last nodes passed
        if best[0] in bi and best[1] in hi:
            ax_m.scatter(
                [hi[best[1]]],
                [bi[best[0]]],
                marker="*",
                s=160,
                color="black",
                zorder=5,
                label="the optimum's pair (last nodes passed)",
            )
    ax_m.set_xlabel("helper-side node (nearest to the helper first)")
    ax_m.set_ylabel("box-side node (nearest to the box first)")
    share = 100.0 * len(evaluated) / max(total, 1)
    ax_m.set_title(
        f"Fig. 5 (right): evaluated (orange) vs pruned (grey) pairs: "
        f"{len(evaluated)} of {total} ({share:.1f} %)",
        fontsize=10,
    )
    from matplotlib.patches import Patch

    handles, _ = ax_m.get_legend_handles_labels()
    ax_m.legend(
        handles=[
            *handles,
            Patch(color="#ff7f0e", label=f"evaluated ({len(evaluated)})"),
            Patch(color="#e8e8e8", label=f"pruned ({len(pruned)})"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=3,
        fontsize=8,
    )
    return save(fig, out / "fig5_search_pairs.png", dpi)


def _trace_pairs(world: Any, box: Any, helper: Any, goal: Point, k_joint: float) -> dict[str, Any]:
    """Evaluated and pruned node pairs of one bounded search, as point pairs.

    ``trace_pairs`` was planned for :mod:`meetpoint.search` and landed in :mod:`meetpoint.boxpush`
    (which owns the box-push set-up); take it from wherever it is.
    """
    from meetpoint import boxpush, search

    trace_fn = getattr(search, "trace_pairs", None) or boxpush.trace_pairs
    trace = trace_fn(world, box, helper, goal, k_joint)
    if isinstance(trace, dict):
        evaluated, pruned = trace["evaluated"], trace["pruned"]
    else:
        evaluated, pruned = trace
    return {"evaluated": list(evaluated), "pruned": list(pruned)}


FIGURES: dict[str, Callable[[Path, int], Path]] = {
    "1": figure1,
    "2": figure2,
    "3": figure3,
    "4": figure4,
    "5": figure5,
}


# --- command line ------------------------------------------------------------------------------


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Write PNGs of the paper's Figs. 1-4 with ERRATA's corrected numbers, and Fig. 5 "
        "(node pairs a bounded box-push search evaluated vs pruned)."
    )
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="directory for the PNGs (created if missing)"
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=sorted(FIGURES),
        metavar="N",
        help="draw only these figures (1-5; default all)",
    )
    parser.add_argument("--dpi", type=int, default=130, help="resolution (default 130)")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if not (40 <= args.dpi <= 600):
        print(f"meetmarket figures: error: --dpi must be in 40..600, got {args.dpi}", file=sys.stderr)
        return 2
    if out.exists() and not out.is_dir():
        print(
            f"meetmarket figures: error: --out {out}: exists and is not a directory",
            file=sys.stderr,
        )
        return 2
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(
            f"meetmarket figures: error: --out {out}: cannot create it ({exc.strerror})",
            file=sys.stderr,
        )
        return 2
    for key in args.only or sorted(FIGURES):
        try:
            path = FIGURES[key](out, args.dpi)
        except OSError as exc:
            print(
                f"meetmarket figures: error: cannot write figure {key} into {out}: {exc.strerror or exc}",
                file=sys.stderr,
            )
            return 2
        print(path)
    return 0
