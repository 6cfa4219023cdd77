"""A first feasible plan fast enough for the largest legal instance: the heuristics' fallback
when their own construction cannot finish inside the time limit.

Rounds of *cheapest append*: in each round every robot still growing (in index order) takes
the free task that fits its remaining capacity and adds the most value at the end of its route,
``reward - distance_cost * (d[last][j] + d[j][end] - d[last][end])`` (one numpy pass over the
tasks; ties: the lower task index), if that is above EPS; else it stops growing. Each step
reads one distance row, so memory stays O((n + m) · (routes' length)) and a round costs
O(n · m) in numpy (a few ms at n = 10 000, m = 100). Every step leaves a feasible plan, so the
deadline may stop it anywhere (checked every 32 robots); finally each route is pruned
(:meth:`~mrta_opt.routes.kit.RouteKit.prune`) and dropped when it is not worth its activation
cost. Deterministic for a given instance.
"""

from __future__ import annotations

import math
import time

import numpy as np

from mrta_opt.distance import legs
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
        ends = kit.ends_xy if kit.ends_xy is not None else inst.robot_pos
        back = legs(ends, inst.task_pos, inst.distance_rounding)
    else:
        back = np.zeros((m, n))
    last = [kit.start(i) for i in range(m)]
    close = [kit.dist[kit.start(i)][kit.end(i)] for i in range(m)]  # d[last][end]
    columns = [np.ascontiguousarray(demand[:, kk]) for kk in range(demand.shape[1])]
    growing = list(range(m))
    dc = kit.dc
    while growing and free.any() and time.perf_counter() < deadline:
        still: list[int] = []
        for x, i in enumerate(growing):
            if x and not x % 32 and time.perf_counter() >= deadline:
                still += growing[x:]
                break
            gain = reward - dc * (np.asarray(kit.dist[last[i]])[:n] + back[i] - close[i])
            ok = free.copy()
            for kk, col in enumerate(columns):
                ok &= col <= room[i, kk]
            gain = np.where(ok, gain, -np.inf)
            j = int(np.argmax(gain))  # ties: the lower task index
            if not gain[j] > EPS:
                continue  # nothing worth adding: this robot is done
            free[j] = False
            routes[i].append(j)
            room[i] -= demand[j]
            last[i] = j
            close[i] = kit.dist[j][kit.end(i)]
            still.append(i)
        growing = still
    out: list[list[int]] = []
    for i, route in enumerate(routes):
        route = kit.prune(i, route) if route else route
        out.append(route if route and kit.value(i, route) > EPS else [])
    return out
