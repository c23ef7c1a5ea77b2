"""A picture of one run: obstacles, robot routes, box routes and meet points (matplotlib, Agg)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from auctioneer.results import Results
from launch_scripts.scenario.schema import Scenario

# How a task's places are drawn, by what they are (``protocol.tasks.Place.what``); the task's
# own place ("") and anything else: a ring.
_MARKERS: dict[str, tuple[str, float, str]] = {
    "": ("o", 7, "tab:blue"),
    "box": ("s", 8, "saddlebrown"),
    "goal": ("*", 11, "saddlebrown"),
}


def plot_routes(scenario: Scenario, results: Mapping[str, Any] | Results, path: str | Path) -> Path:
    """Draw ``results`` (the results JSON of a run of ``scenario``) to the image file ``path``."""
    doc = results if isinstance(results, Results) else Results.model_validate(results)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as PolygonPatch
    from matplotlib.patches import Rectangle

    xmin, ymin, xmax, ymax = scenario.world_spec.bounds
    width, height = xmax - xmin, ymax - ymin
    scale = 10.0 / max(width, height)
    fig, ax = plt.subplots(figsize=(max(4.0, width * scale) + 2.5, max(3.0, height * scale) + 0.8))
    try:
        ax.add_patch(Rectangle((xmin, ymin), width, height, fill=False, lw=1.5, color="black"))
        for poly in scenario.world_spec.obstacles:
            ax.add_patch(PolygonPatch(poly, closed=True, color="0.55", zorder=1))

        status = {t.id: t.status.value for t in doc.tasks}
        for task in scenario.tasks:
            done = status.get(task.id) == "done"
            alpha = 1.0 if done else 0.4
            places = task.places()
            for place in places:
                marker, size, tint = _MARKERS.get(place.what, _MARKERS[""])
                style: dict[str, Any] = {"mfc": "none", "mec": tint} if marker == "o" else {"color": tint}
                ax.plot(*place.point, marker, ms=size, alpha=alpha, zorder=3, **style)
            if places:
                ax.annotate(task.id, places[0].point, textcoords="offset points", xytext=(4, 4), fontsize=8)
            for region in task.regions():
                ax.add_patch(PolygonPatch(region, closed=True, fill=False, ls=":", color="tab:purple"))

        cmap = plt.get_cmap("tab10")
        for i, robot in enumerate(doc.robots):
            route = robot.route
            if not route:
                continue
            colour = cmap(i % 10)
            xs = [p[1] for p in route]
            ys = [p[2] for p in route]
            ax.plot(xs, ys, "-", lw=1.6, color=colour, label=robot.id, zorder=4)
            ax.plot(xs[0], ys[0], "^", ms=8, color=colour, zorder=5)
            ax.plot(xs[-1], ys[-1], "o", ms=4, color=colour, zorder=5)

        for _task_id, route in sorted(doc.box_routes.items()):
            if route:
                xs = [p[1] for p in route]
                ys = [p[2] for p in route]
                # Above the robots' lines: a pushing robot's route runs along the box's.
                ax.plot(xs, ys, ":", lw=3.0, color="saddlebrown", alpha=0.9, zorder=5)

        for outcome in doc.tasks:
            if outcome.meet_point is None:
                continue
            x, y = outcome.meet_point
            ax.plot(x, y, "X", ms=10, color="crimson", zorder=6)
            ax.annotate(
                f"meet {outcome.id}",
                (x, y),
                textcoords="offset points",
                xytext=(5, -10),
                fontsize=8,
                color="crimson",
            )

        ax.set_xlim(xmin - 0.02 * width, xmax + 0.02 * width)
        ax.set_ylim(ymin - 0.02 * height, ymax + 0.02 * height)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{scenario.name}: makespan {doc.makespan:.1f} s, total time {doc.total_time:.1f} s")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, title="robots")
        fig.tight_layout()
        path = Path(path)
        if path.parent != Path():
            path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)
    return path
