"""Exact shortest path from a robot's start through all its tasks (Held–Karp DP, numpy).

``dp[j, S]`` = shortest path that leaves the start, visits exactly the task set ``S`` (a
bitmask) and ends at task ``j ∈ S``. Layers of equal popcount are filled in turn, one numpy
pass per (layer, last task j, previous task i): ``acc = min(acc, dp[i, S ∖ {j}] + D[i, j])``.
Memory is ``2^n · n`` numbers (n = 20: 21M float32 = 80 MB), work ``O(2^n · n²)``; n = 20
took 2.0 s of CPU time on this project's box. No torch: usable on its own for evaluation.

The path is recovered by recomputing each argmin while walking back, so no parent table is
kept; its length is then recomputed in float64 from the coordinates (the float32 table used
for n > 16 only decides the order).
"""

from __future__ import annotations

import numpy as np

from mrta_opt.errors import InputError

MAX_TASKS = 20


def _popcount(x: np.ndarray) -> np.ndarray:
    counts = np.zeros_like(x)
    y = x.copy()
    while y.any():
        counts += y & 1
        y >>= 1
    return counts


def path_length(start_xy, task_xy, order, closed: bool = False) -> float:
    """Length of start → tasks in ``order`` (→ start if ``closed``), float64."""
    pts = np.vstack([np.asarray(start_xy, float).reshape(1, 2),
                     np.asarray(task_xy, float).reshape(-1, 2)[list(order)]])
    total = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    if closed and len(order):
        total += float(np.linalg.norm(pts[-1] - pts[0]))
    return total


def held_karp(start_xy, task_xy, closed: bool = False) -> tuple[float, list[int]]:
    """Optimal (length, order) for start_xy ``[2]`` and task_xy ``[n, 2]``, n <= 20.

    ``closed=True`` adds the leg back to the start (``return_to_start``).
    """
    task = np.asarray(task_xy, dtype=np.float64).reshape(-1, 2)
    start = np.asarray(start_xy, dtype=np.float64).reshape(2)
    n = len(task)
    if n > MAX_TASKS:
        raise InputError("task_xy", f"Held–Karp is limited to {MAX_TASKS} tasks, got {n}")
    if n == 0:
        return 0.0, []
    dtype = np.float64 if n <= 16 else np.float32
    dist = np.linalg.norm(task[:, None] - task[None], axis=-1).astype(dtype)
    d0 = np.linalg.norm(task - start, axis=-1).astype(dtype)
    full = (1 << n) - 1
    # Task-major layout dp[j, S]: each (layer, j, i) step is one contiguous take/add/minimum
    # into preallocated buffers (fresh temporaries per step cost more in page faults than math).
    dp = np.full((n, full + 1), np.inf, dtype=dtype)
    dp[np.arange(n), 1 << np.arange(n)] = d0
    masks = np.arange(full + 1, dtype=np.int64)
    pop = _popcount(masks)
    by_size = np.argsort(pop, kind="stable")
    bounds = np.searchsorted(pop[by_size], np.arange(n + 2))
    width = int(np.diff(bounds).max())
    acc_buf, tmp_buf = np.empty(width, dtype), np.empty(width, dtype)
    for k in range(2, n + 1):
        layer = masks[by_size[bounds[k]:bounds[k + 1]]]
        for j in range(n):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            acc, tmp = acc_buf[:len(prev)], tmp_buf[:len(prev)]
            acc.fill(np.inf)
            for i in range(n):
                # dp[i, S∖{j}] is +inf when i is not in S∖{j}, so such i never win the min.
                if i != j:
                    np.take(dp[i], prev, out=tmp)
                    tmp += dist[i, j]
                    np.minimum(acc, tmp, out=acc)
            dp[j, with_j] = acc
    last = dp[:, full] + (d0 if closed else 0)
    j = int(np.argmin(last))
    order, mask = [j], full
    while mask != (1 << j):
        prev = mask ^ (1 << j)
        cand = dp[:, prev] + dist[:, j]
        cand[j] = np.inf
        i = int(np.argmin(cand))
        order.append(i)
        mask, j = prev, i
    order.reverse()
    return path_length(start, task, order, closed), order
