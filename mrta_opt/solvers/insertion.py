"""Route arithmetic shared by every heuristic: a node-distance table, route costs and
cheapest-insertion primitives.

Nodes: tasks are ``0..n-1``, robot ``i``'s start is node ``n + i`` and node ``n + m`` is a
"sink" at distance 0 from everything. A robot's route is a task list; its path runs from its
start node to its end node, which is the start again when ``return_to_start`` and the sink
otherwise, so open and closed paths share the same fixed-endpoint code (2-opt, or-opt,
insertion).

Distances are held as nested Python lists: the inner loops index single entries, where lists
beat numpy scalars by a wide margin.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.instance import Instance

#: Smallest change a search counts as an improvement (guards against float noise cycles).
EPS = 1e-9
#: Up to this many tasks the plain O(L^3) cheapest insertion beats the incremental one.
SMALL_INSERTION = 20


def node_distances(instance: Instance) -> np.ndarray:
    """``[n + m + 1, n + m + 1]`` leg lengths between the nodes described above (the sink row
    and column are 0; task -> start entries are the return legs, used by closed paths only)."""
    n, m = instance.n, instance.m
    d = np.zeros((n + m + 1, n + m + 1))
    d[:n, :n] = instance.task_task_dist
    d[n:n + m, :n] = instance.robot_task_dist
    d[:n, n:n + m] = instance.robot_task_dist.T
    return d


class RouteKit:
    """Distances, rewards and capacities of one instance in the form the heuristics use."""

    def __init__(self, instance: Instance):
        n, m = instance.n, instance.m
        self.instance = instance
        self.n, self.m, self.k = n, m, instance.k
        d = node_distances(instance)
        self.dist_np = d
        self.dist: list[list[float]] = d.tolist()
        self.sink = n + m
        self.closed = bool(instance.return_to_start)
        self.dc = float(instance.distance_cost)
        self.reward: list[float] = instance.reward.tolist()
        self.act: list[float] = instance.activation_cost.tolist()
        self.demand_np = instance.demand
        self.cap_np = instance.capacity + CAPACITY_TOL
        self.demand: list[list[float]] = instance.demand.tolist()
        self.cap: list[list[float]] = self.cap_np.tolist()
        self.inv_cap: list[list[float]] = [[1.0 / max(c, EPS) for c in row] for row in self.cap]

    # ----------------------------------------------------------------- endpoints
    def start(self, robot: int) -> int:
        return self.n + robot

    def end(self, robot: int) -> int:
        return self.n + robot if self.closed else self.sink

    # ------------------------------------------------------------------- costs
    def length(self, robot: int, route: Sequence[int]) -> float:
        if not route:
            return 0.0
        d = self.dist
        prev = self.n + robot
        total = 0.0
        for j in route:
            total += d[prev][j]
            prev = j
        return total + d[prev][self.end(robot)]

    def value(self, robot: int, route: Sequence[int]) -> float:
        """Eq. 4 contribution of one robot; 0 for an empty route."""
        if not route:
            return 0.0
        rw = self.reward
        return sum(rw[j] for j in route) - self.act[robot] - self.dc * self.length(robot, route)

    def load(self, route: Sequence[int]) -> list[float]:
        out = [0.0] * self.k
        dem = self.demand
        for j in route:
            for kk, x in enumerate(dem[j]):
                out[kk] += x
        return out

    def fits_with(self, robot: int, load: Sequence[float], task: int) -> bool:
        """Whether ``task`` fits on top of ``load`` within robot ``robot``'s capacity."""
        cap = self.cap[robot]
        dem = self.demand[task]
        for kk in range(self.k):
            if load[kk] + dem[kk] > cap[kk]:
                return False
        return True

    def fits(self, robot: int, route: Sequence[int]) -> bool:
        cap = self.cap[robot]
        return all(x <= c for x, c in zip(self.load(route), cap))

    def feasible(self, routes: Sequence[Sequence[int]]) -> bool:
        """Each task at most once and every route within capacity (``initial`` plans handed to
        a solver may be neither)."""
        if len(routes) > self.m:
            return False
        seen: set[int] = set()
        for i, r in enumerate(routes):
            for j in r:
                if j in seen or not 0 <= j < self.n:
                    return False
                seen.add(j)
            if not self.fits(i, r):
                return False
        return True

    def nets(self, robot: int, route: Sequence[int]) -> list[float]:
        """``reward - distance_cost * removal saving`` of every task of ``route``: what each
        task adds to the route's value where it stands."""
        d, rw, dc = self.dist, self.reward, self.dc
        path = [self.n + robot, *route, self.end(robot)]
        return [rw[b] - dc * (d[a][b] + d[b][c] - d[a][c]) for a, b, c in zip(path, path[1:], path[2:])]

    def drop_to_fit(self, robot: int, route: list[int], load: Sequence[float] | None = None,
                    keep: int = -1) -> list[int]:
        """``route`` without the tasks that must go for it to fit the robot's capacity.

        Worst value per unit of overloaded resource goes first: tasks whose net (see
        :meth:`nets`) is negative, most negative first, then the smallest ``net / share`` where
        ``share`` sums the task's demand over the overloaded resources as fractions of
        capacity (ties: lower task index). ``keep`` is never dropped. The ranking is made once
        per set of overloaded resources (dropping never overloads another one), on the order
        as it was then, which keeps this O(L log L).
        """
        cap, inv, demand = self.cap[robot], self.inv_cap[robot], self.demand
        load = list(load) if load is not None else self.load(route)
        over = [k for k in range(self.k) if load[k] > cap[k]]
        while over:
            keys = []  # one float orders both groups: negative nets, then ratios
            for j, net in zip(route, self.nets(robot, route)):
                dj = demand[j]
                share = 0.0
                for k in over:
                    share += dj[k] * inv[k]
                if share > 0.0 and j != keep:  # else dropping it frees nothing that is short
                    keys.append((net if net < 0.0 else net / share, j))
            keys.sort()
            excess = [load[k] - cap[k] for k in over]
            dropped = set()
            for _, j in keys:
                dropped.add(j)
                dj = demand[j]
                short = False
                for x, k in enumerate(over):
                    excess[x] -= dj[k]
                    short |= excess[x] > 0.0
                if not short:
                    break
            if not dropped:
                raise ValueError(f"task {keep} alone exceeds robot {robot}'s capacity")
            route = [j for j in route if j not in dropped]
            load = self.load(route)
            over = [k for k in range(self.k) if load[k] > cap[k]]
        return route

    # --------------------------------------------------------------- insertion
    def best_insertion(self, robot: int, route: Sequence[int], task: int) -> tuple[float, int]:
        """(added length, position) of the cheapest place for ``task`` in ``route``
        (ties: the earliest position)."""
        d = self.dist
        dt = d[task]
        prev = self.n + robot
        best, best_pos = float("inf"), 0
        for pos, nxt in enumerate(route):
            c = dt[prev] + dt[nxt] - d[prev][nxt]
            if c < best - 1e-12:
                best, best_pos = c, pos
            prev = nxt
        end = self.end(robot)
        c = dt[prev] + dt[end] - d[prev][end]
        if c < best - 1e-12:
            best, best_pos = c, len(route)
        return best, best_pos

    def removal_saving(self, robot: int, route: Sequence[int], pos: int) -> float:
        """Length saved by removing ``route[pos]``."""
        d = self.dist
        prev = route[pos - 1] if pos > 0 else self.n + robot
        nxt = route[pos + 1] if pos + 1 < len(route) else self.end(robot)
        j = route[pos]
        return d[prev][j] + d[j][nxt] - d[prev][nxt]

    def cheapest_insertion(self, robot: int, tasks: Sequence[int]) -> list[int]:
        """Order ``tasks`` by global cheapest insertion: repeatedly insert the task whose best
        insertion adds the least length (ties: lower task index). O(|tasks|^2) updates."""
        todo = sorted(set(int(j) for j in tasks))
        if len(todo) <= 1:
            return todo
        d = self.dist
        start, end = self.n + robot, self.end(robot)
        if len(todo) <= SMALL_INSERTION:
            return self._cheapest_insertion_small(d, start, end, todo)
        # best[j] = (cost, prev node): insert j right after `prev` on the current path.
        nxt_of = {start: end}
        best = {j: (d[start][j] + d[j][end] - d[start][end], start) for j in todo}
        while best:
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

    @staticmethod
    def _cheapest_insertion_small(d: list[list[float]], start: int, end: int,
                                  todo: list[int]) -> list[int]:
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
