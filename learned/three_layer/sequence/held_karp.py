"""Exact shortest path from a robot's start through all its tasks, on points (no instance):
:mod:`mrta_opt.routes.held_karp` over :func:`mrta_opt.routes.distance.legs`, n <= 20
(n = 20 took 2.0 s of CPU time on this project's box). No torch: usable on its own for
evaluation. The float32 table used for n > 16 only decides the order; the length is then
recomputed in float64 from the coordinates.
"""

from __future__ import annotations

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.routes import held_karp as hk
from mrta_opt.routes.distance import legs

MAX_TASKS = hk.MAX_TASKS


def path_length(start_xy, task_xy, order, closed: bool = False, rounding: str = "none") -> float:
    """Length of start → tasks in ``order`` (→ start if ``closed``), float64."""
    pts = np.vstack([np.asarray(start_xy, float).reshape(1, 2), np.asarray(task_xy, float).reshape(-1, 2)[list(order)]])
    if rounding != "none":
        steps = [legs(a, b, rounding)[0, 0] for a, b in zip(pts, [*pts[1:], pts[0]])]
        return float(sum(steps if closed and len(order) else steps[:-1]))
    total = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    if closed and len(order):
        total += float(np.linalg.norm(pts[-1] - pts[0]))
    return total


def held_karp(start_xy, task_xy, closed: bool = False, rounding: str = "none") -> tuple[float, list[int]]:
    """Optimal (length, order) for start_xy ``[2]`` and task_xy ``[n, 2]``, n <= 20.

    ``closed=True`` adds the leg back to the start (``return_to_start``).
    """
    task = np.asarray(task_xy, dtype=np.float64).reshape(-1, 2)
    start = np.asarray(start_xy, dtype=np.float64).reshape(2)
    if len(task) > MAX_TASKS:
        raise InputError("task_xy", f"Held–Karp is limited to {MAX_TASKS} tasks, got {len(task)}")
    if len(task) == 0:
        return 0.0, []
    order = hk.shortest_path(legs(start, task, rounding)[0], legs(task, task, rounding), closed)
    return path_length(start, task, order, closed, rounding), order
