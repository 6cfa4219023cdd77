"""A first feasible plan fast enough for the largest legal instance: the heuristics' fallback
when their own construction cannot finish inside the time limit.

Rounds of *cheapest append*, all robots at once in numpy: in each round every robot still
growing takes the free task that fits its remaining capacity and adds the most value at the end
of its route, ``reward - distance_cost * (d[last][j] + d[j][end] - d[last][end])``, if that is
above EPS. Robots are served in order of that value (ties: lower robot index); one whose task
was just taken by a better robot takes its next best instead (each robot keeps as many
candidates as there are robots, so one always remains). Each round reads one distance row per
growing robot, so memory stays O((n + m) · m) and a round costs O(n · m). Every round ends with
a feasible plan, so the deadline may stop it at any round; finally each route is pruned
(:meth:`~mrta_opt.routes.kit.RouteKit.prune`) and dropped when it is not worth its activation
cost. Deterministic for a given instance.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mrta_opt.routes.distance import legs
from mrta_opt.routes.kit import RouteKit
from mrta_opt.tolerances import EPS


def first_plan(kit: RouteKit, deadline: float = math.inf) -> list[list[int]]:
    """The plan described in the module docstring, stopped at ``deadline`` (a
    ``time.perf_counter()`` value) after the round in progress."""
    n, m, inst = kit.n, kit.m, kit.instance
    routes: list[list[int]] = [[] for _ in range(m)]
    if n == 0 or m == 0:
        return routes
    reward = np.asarray(kit.reward, dtype=float)
    demand = np.asarray(kit.demand_np, dtype=float).reshape(n, -1)
    room = np.array(kit.cap_np, dtype=float).reshape(m, -1)  # capacity left, per robot
    free = np.ones(n, dtype=bool)
    # back[i, j]: the leg from task j to robot i's end (0 for open routes, which end at the sink)
    if kit.closed:
        ends = kit._ends_xy if kit._ends_xy is not None else inst.robot_pos
        back = legs(ends, inst.task_pos, inst.distance_rounding)
    else:
        back = np.zeros((m, n))
    last = [kit.start(i) for i in range(m)]
    close = np.array([kit.dist[kit.start(i)][kit.end(i)] for i in range(m)])  # d[last][end]
    growing = list(range(m))
    dc = kit.dc
    while growing and free.any() and time.perf_counter() < deadline:
        act = np.array(growing)
        rows = np.stack([np.asarray(kit.dist[last[i]])[:n] for i in growing])
        gain = reward[None, :] - dc * (rows + back[act] - close[act][:, None])
        ok = np.broadcast_to(free, gain.shape).copy()
        for kk in range(demand.shape[1]):
            ok &= demand[None, :, kk] <= room[act, kk][:, None]
        gain[~ok] = -np.inf
        top = min(n, len(growing))
        cand = np.argpartition(-gain, top - 1, axis=1)[:, :top] if top < n else np.tile(np.arange(n), (len(act), 1))
        cg = np.take_along_axis(gain, cand, axis=1)
        best = cg.max(axis=1)
        still: list[int] = []
        for r in sorted(range(len(act)), key=lambda r: (-best[r], growing[r])):
            i = growing[r]
            if not best[r] > EPS:
                continue  # nothing worth adding: this robot is done
            for c in np.lexsort((cand[r], -cg[r])).tolist():
                j = int(cand[r, c])
                if not cg[r, c] > EPS:
                    break
                if free[j]:
                    free[j] = False
                    routes[i].append(j)
                    room[i] -= demand[j]
                    last[i] = j
                    close[i] = kit.dist[j][kit.end(i)]
                    break
            still.append(i)
        growing = sorted(still)
    out: list[list[int]] = []
    for i, route in enumerate(routes):
        route = kit.prune(i, route) if route else route
        out.append(route if route and kit.value(i, route) > EPS else [])
    return out
