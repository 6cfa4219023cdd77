"""One plan drawn on the map (matplotlib): tasks as dots sized by reward, robots as squares
at their start positions, each robot's route in its colour. The report's route maps
(:func:`mrta_opt.bench.plots.routes_figure`) and ``mrta plot`` draw with it."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")  # headless (CI, servers); never open a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mrta_opt.instance import Instance  # noqa: E402


def robot_colour(i: int) -> Any:
    """Robot ``i``'s colour (tab20, cycling)."""
    return plt.get_cmap("tab20")(i % 20)


def draw_plan(ax, inst: Instance, routes: Mapping[str, Sequence[str]] | None) -> None:
    """Draw ``inst`` and ``routes`` (robot id -> task ids; None: the map alone) on ``ax``:
    every task a grey dot (size ~ reward), a served task in its robot's colour, every robot a
    square in its colour at its start, each route a line from there (back there when the
    instance returns to start). Axes: equal aspect, map-unit labels; the title is the caller's."""
    rsize = 20 + 80 * (inst.reward / max(1e-9, float(inst.reward.max()))) if inst.n else np.zeros(0)
    ax.scatter(inst.task_pos[:, 0], inst.task_pos[:, 1], s=rsize, c="lightgrey", edgecolors="grey", zorder=2)
    for i, rid in enumerate(inst.robot_ids):
        tasks = [inst.task_index(t) for t in (routes or {}).get(rid, [])]
        colour = robot_colour(i)
        ax.scatter(*inst.robot_pos[i], marker="s", s=45, color=colour, edgecolors="black", zorder=4)
        if not tasks:
            continue
        path = [inst.robot_pos[i]] + [inst.task_pos[j] for j in tasks]
        if inst.return_to_start:
            path.append(inst.robot_pos[i])
        xy = np.array(path)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=1.4, zorder=3)
        ax.scatter(inst.task_pos[tasks, 0], inst.task_pos[tasks, 1], s=rsize[tasks], color=colour, zorder=3)


def style_map_axes(ax) -> None:
    """The map axes' house style: equal aspect, small ticks, map-unit labels."""
    ax.set_aspect("equal", adjustable="datalim")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (map units)", fontsize=7)
    ax.set_ylabel("y (map units)", fontsize=7)
