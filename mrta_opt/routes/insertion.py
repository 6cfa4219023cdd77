"""Cheapest insertion on a fixed-endpoint path (``d``: node distances, ``start`` and ``end``
nodes; an open path ends at a sink at distance 0 from everything).

Three forms of the one primitive: :func:`best_position` (one task, scalar; the heuristics'
inner loops), :func:`insertion_costs` (every candidate at once, numpy) and
:func:`cheapest_order` (order a task set by global cheapest insertion).
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

#: Up to this many tasks the plain O(L^3) cheapest insertion beats the incremental one.
SMALL_INSERTION = 20


class DeadlineReached(Exception):
    """:func:`cheapest_order` passed its deadline before ordering every task."""


def best_position(d: list[list[float]], start: int, end: int, route: Sequence[int], task: int) -> tuple[float, int]:
    """(added length, position) of the cheapest place for ``task`` in ``route``
    (ties: the earliest position)."""
    dt = d[task]
    prev = start
    best, best_pos = float("inf"), 0
    for pos, nxt in enumerate(route):
        c = dt[prev] + dt[nxt] - d[prev][nxt]
        if c < best - 1e-12:
            best, best_pos = c, pos
        prev = nxt
    c = dt[prev] + dt[end] - d[prev][end]
    if c < best - 1e-12:
        best, best_pos = c, len(route)
    return best, best_pos


def insertion_costs(c: np.ndarray, path: Sequence[int], cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Added cost (by the node cost matrix ``c``) and position of the cheapest place of every
    task in ``cand`` on ``path`` (start, tasks..., end); ties: the earliest position."""
    seq = np.asarray(path)
    prev, nxt = seq[:-1], seq[1:]
    extra = c[np.ix_(prev, cand)] + c[np.ix_(cand, nxt)].T - c[prev, nxt][:, None]
    return extra.min(0), extra.argmin(0)


def cheapest_order(
    d: list[list[float]], start: int, end: int, tasks: Sequence[int], deadline: float = math.inf
) -> list[int]:
    """Order ``tasks`` by global cheapest insertion: repeatedly insert the task whose best
    insertion adds the least length (ties: lower task index). O(|tasks|^2) updates. Raises
    :class:`DeadlineReached` when ``deadline`` (a ``time.perf_counter()`` value) passes first
    (checked once per insertion of the incremental version, for more than
    :data:`SMALL_INSERTION` tasks)."""
    todo = sorted(set(int(j) for j in tasks))
    if len(todo) <= 1:
        return todo
    if len(todo) <= SMALL_INSERTION:
        return _cheapest_order_small(d, start, end, todo)
    # best[j] = (cost, prev node): insert j right after `prev` on the current path.
    nxt_of = {start: end}
    best = {j: (d[start][j] + d[j][end] - d[start][end], start) for j in todo}
    while best:
        if deadline < math.inf and time.perf_counter() >= deadline:
            raise DeadlineReached
        j = min(best, key=lambda t: (best[t][0], t))
        _, a = best.pop(j)
        b = nxt_of[a]
        nxt_of[a] = j
        nxt_of[j] = b
        for u, (cu, pu) in list(best.items()):
            du = d[u]
            if pu == a:
                # the edge u was going to split is gone: rescan the path.
                cbest, pbest = float("inf"), start
                p = start
                while True:  # start == end on closed paths: test after the step
                    q = nxt_of[p]
                    c = du[p] + du[q] - d[p][q]
                    if c < cbest - 1e-12:
                        cbest, pbest = c, p
                    p = q
                    if p == end:
                        break
                best[u] = (cbest, pbest)
            else:
                c1 = du[a] + du[j] - d[a][j]
                c2 = du[j] + du[b] - d[j][b]
                if c1 < cu - 1e-12 and c1 <= c2:
                    best[u] = (c1, a)
                elif c2 < cu - 1e-12:
                    best[u] = (c2, j)
    route: list[int] = []
    p = nxt_of[start]
    while p != end:
        route.append(p)
        p = nxt_of[p]
    return route


def _cheapest_order_small(d: list[list[float]], start: int, end: int, todo: list[int]) -> list[int]:
    # Same choices as the incremental version (cost, then task index, then position).
    path = [start, end]
    while todo:
        bc, bj, bp = float("inf"), -1, 0
        for j in todo:
            dj = d[j]
            a = path[0]
            for p in range(1, len(path)):
                b = path[p]
                c = dj[a] + dj[b] - d[a][b]
                if c < bc - 1e-12:
                    bc, bj, bp = c, j, p
                a = b
        path.insert(bp, bj)
        todo.remove(bj)
    return path[1:-1]
