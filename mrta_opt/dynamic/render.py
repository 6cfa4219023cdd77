"""One frame of a running episode as an RGB array (the Gymnasium env's ``render_mode="rgb_array"``).

The map of :func:`mrta_opt.bench.plots.routes_plot`, live: tasks by status (open, held by a
robot, done; unreleased ones are not drawn), each robot where it is now with the tasks it
still holds as a path, and the clock, round and return in the title. Drawn with matplotlib's
Agg canvas directly (no pyplot, no window, no global backend switch).
"""

from __future__ import annotations

import numpy as np

from mrta_opt.dynamic.simulator import BUSY, DONE, GONE, HELD, IDLE, OPEN, PENDING, STANDBY, Simulator

#: Frame size in pixels (width, height).
SIZE = (640, 560)
_ROBOT_STATE = {STANDBY: "standby", IDLE: "idle", BUSY: "busy", GONE: "gone"}


def frame(sim: Simulator, *, size: tuple[int, int] = SIZE) -> np.ndarray:
    """``[height, width, 3]`` uint8 picture of ``sim``'s current state."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    inst = sim.instance
    dpi = 80
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.08, 0.08, 0.66, 0.82))
    status = sim.t_status
    pos = inst.task_pos
    for st, style in (
        (DONE, dict(marker="x", c="0.55", s=30, label="done")),
        (OPEN, dict(marker="o", facecolors="none", edgecolors="tab:blue", s=40, label="open")),
        (HELD, dict(marker="o", c="tab:orange", s=40, label="held")),
    ):
        sel = status == st
        if sel.any():
            ax.scatter(pos[sel, 0], pos[sel, 1], zorder=2, **style)
    colours = [f"C{i % 10}" for i in range(inst.m)]
    for i in range(inst.m):
        r = sim.robot_state(i)
        if r.status == PENDING:
            continue
        x, y = r.position
        queue = list(r.queue)
        if queue:
            xs = [x] + [float(pos[j, 0]) for j in queue]
            ys = [y] + [float(pos[j, 1]) for j in queue]
            ax.plot(xs, ys, "-", color=colours[i], lw=1.2, alpha=0.8, zorder=1)
        gone = r.status == GONE
        ax.scatter(
            [x],
            [y],
            marker="s",
            s=70,
            c=colours[i],
            edgecolors="k",
            alpha=0.3 if gone else 1.0,
            zorder=3,
            label=f"{inst.robot_ids[i]} ({_ROBOT_STATE.get(r.status, '?')})",
        )
    ax.set_xlim(0, inst.width)
    ax.set_ylim(0, inst.height)
    ax.set_aspect("equal", adjustable="box")
    ax.set_title(
        f"t = {sim.time:.1f}   round {sim.rounds}   return {sim.episode_return:.1f}   "
        f"tasks done {int((status == DONE).sum())}/{inst.n}",
        fontsize=10,
    )
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles[:16], labels[:16], loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    canvas.draw()
    rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    fig.clear()
    return rgb
