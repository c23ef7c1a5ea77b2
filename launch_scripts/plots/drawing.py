"""Drawing helpers shared by ``meetmarket figures`` and ``meetmarket meet --plot``: colours,
obstacles with their clearance, world bounds, paths, and axes in metres.

Images are written with matplotlib's Agg backend (no display needed).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch

Point = tuple[float, float]

# Colours
OBSTACLE = "#303030"
INFLATED = "#b8b8b8"
ROBOT_A = "#d62728"  # red, like the paper's robots
ROBOT_B = "#1f77b4"
MEET = "#2ca02c"
GOAL = "#9467bd"
GRAPH = "#9a9a9a"


def new_axes(width: float = 7.0, height: float = 5.0, ncols: int = 1) -> tuple[Figure, Any]:
    fig, axes = plt.subplots(1, ncols, figsize=(width, height), layout="constrained")
    return fig, axes


def draw_obstacles(
    ax: Axes, obstacles: Iterable[Sequence[Point]], clearance: float = 0.0, label: bool = True
) -> None:
    """Obstacles in dark grey; with ``clearance`` > 0, the inflated outline (what the robot's
    centre must avoid) in light grey behind them."""
    first = True
    for obstacle in obstacles:
        if clearance > 0:
            from shapely.geometry import Polygon

            grown = Polygon(obstacle).buffer(clearance, join_style="mitre")
            ax.add_patch(
                PolygonPatch(
                    list(grown.exterior.coords),
                    closed=True,
                    facecolor=INFLATED,
                    edgecolor="none",
                    zorder=1,
                    label=f"clearance {clearance:g} m" if first and label else None,
                )
            )
        ax.add_patch(
            PolygonPatch(
                list(obstacle),
                closed=True,
                facecolor=OBSTACLE,
                edgecolor="black",
                zorder=2,
                label="obstacle" if first and label else None,
            )
        )
        first = False


def draw_bounds(ax: Axes, bounds: Sequence[float]) -> None:
    xmin, ymin, xmax, ymax = bounds
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="black", lw=1.0)
    pad = 0.02 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)


def draw_path(ax: Axes, path: Sequence[Sequence[float]], **kwargs: Any) -> None:
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    ax.plot(pts[:, 0], pts[:, 1], **kwargs)


def finish_axes(ax: Axes, title: str, legend: str | None = "best") -> None:
    """Equal aspect, labelled axes in metres, a light grid, and the legend: ``"right"`` or
    ``"below"`` put it outside the axes (never over the drawing), else a matplotlib ``loc``."""
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, color="#e6e6e6", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    if legend == "right":
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, framealpha=0.95)
    elif legend == "below":
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, framealpha=0.95)
    elif legend is not None:
        ax.legend(loc=legend, fontsize=8, framealpha=0.9)  # type: ignore[call-overload]


def save(fig: Figure, path: Path, dpi: int) -> Path:
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)  # keep outside legends
    plt.close(fig)
    return path
