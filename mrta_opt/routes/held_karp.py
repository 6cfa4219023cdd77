"""Held–Karp: the shortest path from a start through every task subset (numpy DP).

``dp[j, S]`` = shortest path that leaves the start, visits exactly the task set ``S`` (a
bitmask) and ends at task ``j ∈ S``. Layers of equal popcount are filled in turn, one numpy
pass per (layer, last task j, previous task i): ``acc = min(acc, dp[i, S ∖ {j}] + D[i, j])``.
Memory is ``2^n · n`` numbers (float32 beyond 16 tasks: n = 20 is 80 MB), work
``O(2^n · n²)``. Orders are recovered by recomputing each argmin while walking back, so no
parent table is kept; ties go to the lower task index.
"""

from __future__ import annotations

import numpy as np

from mrta_opt.errors import InputError

MAX_TASKS = 20


def _popcount(x: np.ndarray) -> np.ndarray:
    counts: np.ndarray = np.zeros_like(x)
    y = x.copy()
    while y.any():
        counts += y & 1
        y >>= 1
    return counts


def table(start_leg: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """``dp [n, 2^n]`` for start legs ``[n]`` and task distances ``[n, n]`` (n <= 20)."""
    n = len(start_leg)
    if n > MAX_TASKS:
        raise InputError("tasks", f"Held–Karp is limited to {MAX_TASKS} tasks, got {n}")
    dtype = np.float64 if n <= 16 else np.float32
    dist = np.asarray(dist, dtype)
    full = (1 << n) - 1
    # Task-major layout dp[j, S]: each (layer, j, i) step is one contiguous take/add/minimum
    # into preallocated buffers (fresh temporaries per step cost more in page faults than math).
    dp = np.full((n, full + 1), np.inf, dtype=dtype)
    dp[np.arange(n), 1 << np.arange(n)] = np.asarray(start_leg, dtype)
    masks = np.arange(full + 1, dtype=np.int64)
    pop = _popcount(masks)
    by_size = np.argsort(pop, kind="stable")
    bounds = np.searchsorted(pop[by_size], np.arange(n + 2))
    width = int(np.diff(bounds).max())
    acc_buf, tmp_buf = np.empty(width, dtype), np.empty(width, dtype)
    for k in range(2, n + 1):
        layer = masks[by_size[bounds[k] : bounds[k + 1]]]
        for j in range(n):
            with_j = layer[(layer >> j) & 1 == 1]
            prev = with_j ^ (1 << j)
            acc, tmp = acc_buf[: len(prev)], tmp_buf[: len(prev)]
            acc.fill(np.inf)
            for i in range(n):
                # dp[i, S∖{j}] is +inf when i is not in S∖{j}, so such i never win the min.
                if i != j:
                    np.take(dp[i], prev, out=tmp)
                    np.add(tmp, dist[i, j], out=tmp)
                    np.minimum(acc, tmp, out=acc)
            dp[j, with_j] = acc
    return dp


def lengths(dp: np.ndarray, start_leg: np.ndarray, closed: bool) -> np.ndarray:
    """``[2^n]`` shortest path length through each subset (``closed``: back to the start too);
    0 for the empty set."""
    out = (dp + (np.asarray(start_leg)[:, None] if closed else 0.0)).min(axis=0)
    out[0] = 0.0
    return out


def order(dp: np.ndarray, dist: np.ndarray, start_leg: np.ndarray, mask: int, closed: bool) -> list[int]:
    """The visiting order of the shortest path through the subset ``mask``."""
    if mask == 0:
        return []
    dist = np.asarray(dist, dp.dtype)
    j = int(np.argmin(dp[:, mask] + (np.asarray(start_leg, dp.dtype) if closed else 0)))
    seq = [j]
    while mask != (1 << j):
        prev = mask ^ (1 << j)
        cand = dp[:, prev] + dist[:, j]
        cand[j] = np.inf
        i = int(np.argmin(cand))
        seq.append(i)
        mask, j = prev, i
    return seq[::-1]


def shortest_path(start_leg: np.ndarray, dist: np.ndarray, closed: bool = False) -> list[int]:
    """The order of the shortest path through every task (``closed``: back to the start)."""
    n = len(start_leg)
    if n == 0:
        return []
    return order(table(start_leg, dist), dist, start_leg, (1 << n) - 1, closed)
