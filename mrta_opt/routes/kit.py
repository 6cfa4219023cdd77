"""RouteKit: one instance's distances, rewards and capacities in the form the heuristics use.

Nodes: tasks are ``0..n-1``, robot ``i``'s start is node ``n + i`` and node ``n + m`` is a
"sink" at distance 0 from everything. A robot's path runs from its start node to its end node,
which is the start again when ``return_to_start`` and the sink otherwise, so open and closed
paths share the same fixed-endpoint code (:mod:`mrta_opt.routes.insertion`, ``two_opt``,
``or_opt``). ``ends`` (closed routes only) puts robot ``i``'s end at another point, node
``n + m + 1 + i``: a deployed robot of a dynamic episode returns to its original start.

Distances (``dist``) are rows that are ``memoryview`` objects of float64 arrays: the inner
loops index single entries, ``dist[a][b]``, which such a row answers about as fast as a nested
Python list (faster on large tables, where a list's float objects are scattered) at a quarter
of the memory. Up to :data:`DENSE_ENTRIES` entries the kit holds the whole table; above, rows
are made on first use (:class:`LazyRows`), so only rows that are read cost anything. The old
nested lists of the whole table took 3 GB and most of a 2 s limit at n = 10 000.
"""

from __future__ import annotations

import math
from typing import Sequence, cast

import numpy as np

from mrta_opt.instance import Instance
from mrta_opt.distance import legs
from mrta_opt.routes.exact_order import path_length
from mrta_opt.routes.insertion import best_position, cheapest_order
from mrta_opt.routes.polish import polish
from mrta_opt.routes.validate import feasible
from mrta_opt.tolerances import CAPACITY_TOL, EPS


def node_distances(instance: Instance, ends: np.ndarray | None = None) -> np.ndarray:
    """Leg lengths between the nodes described above (the sink row and column are 0; task ->
    start entries are the return legs, used by closed paths only), as one dense array: the
    integer engines' models need it; :class:`RouteKit` builds only the rows it reads
    (:class:`LazyRows`, the same values)."""
    n, m = instance.n, instance.m
    extra = 0 if ends is None else m
    d = np.zeros((n + m + 1 + extra, n + m + 1 + extra))
    if "task_task_dist" in vars(instance):  # already computed: copy, do not compute again
        d[:n, :n] = instance.task_task_dist
    else:
        legs(instance.task_pos, instance.task_pos, instance.distance_rounding, out=d[:n, :n])
    d[n : n + m, :n] = instance.robot_task_dist
    d[:n, n : n + m] = instance.robot_task_dist.T
    if ends is not None:
        rounding = instance.distance_rounding
        d[:n, n + m + 1 :] = legs(instance.task_pos, ends, rounding)
        d[np.arange(n, n + m), np.arange(n + m + 1, n + 2 * m + 1)] = [
            legs(instance.robot_pos[i], ends[i], rounding)[0, 0] for i in range(m)
        ]
    return d


#: Up to this many table entries (32 MB) the kit holds the whole table, as a plain list of
#: row memoryviews: a list index is faster than a dict subclass's lookup (the search ran 25 %
#: slower on lazy rows at n = 100). Above it, :class:`LazyRows`.
DENSE_ENTRIES = 4_000_000


class LazyRows(dict):
    """Rows of :func:`node_distances` made on first use: ``rows[a][b]`` is its entry (a, b),
    bit for bit (each entry is the same ``sqrt(dx * dx + dy * dy)``; ``(-x)² == x²``).

    A row is a read-only ``memoryview`` of one float64 array, which indexes like a list (as
    fast as one) at 8 bytes an entry. Memory grows with the rows read: a plan touching a few
    hundred nodes of a 10 000-task instance costs a few hundred rows, not the 800 MB table
    (whose construction alone took seconds); a search reading every row ends at the table's
    size and no more. A dict subclass, so a hit costs one dict lookup."""

    def __init__(self, instance: Instance, ends: np.ndarray | None = None):
        super().__init__()
        n, m = instance.n, instance.m
        self._n, self._m = n, m
        self._size = n + m + 1 + (0 if ends is None else m)
        self._rounding = instance.distance_rounding
        pts = np.vstack([instance.task_pos.reshape(-1, 2), instance.robot_pos.reshape(-1, 2)])
        self._x, self._y = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
        self._ends = None if ends is None else np.asarray(ends, dtype=float).reshape(-1, 2)

    def _legs(self, x: float, y: float, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        d = x - px
        d *= d
        t = y - py
        t *= t
        d += t
        np.sqrt(d, out=d)
        if self._rounding == "nint":
            d += 0.5
            np.floor(d, out=d)
        return d

    def __missing__(self, a: int) -> memoryview:
        n, m = self._n, self._m
        row = np.zeros(self._size)
        if 0 <= a < n + m:
            x, y = float(self._x[a]), float(self._y[a])
            if a < n:  # task: every task, every start (the return legs), the sink stays 0
                row[: n + m] = self._legs(x, y, self._x, self._y)
                if self._ends is not None:
                    row[n + m + 1 :] = self._legs(x, y, self._ends[:, 0], self._ends[:, 1])
            else:  # a start: the tasks only (start -> start and -> sink are 0)
                row[:n] = self._legs(x, y, self._x[:n], self._y[:n])
                if self._ends is not None:
                    i = a - n
                    row[n + m + 1 + i] = self._legs(x, y, self._ends[i : i + 1, 0], self._ends[i : i + 1, 1])[0]
        elif not 0 <= a < self._size:
            raise IndexError(f"node {a} out of range (0..{self._size - 1})")
        row.flags.writeable = False
        out = row.data  # a read-only memoryview: the flag is set above
        self[a] = out
        return out


class RouteKit:
    """Distances, rewards and capacities of one instance in the form the heuristics use."""

    def __init__(self, instance: Instance, ends: np.ndarray | None = None):
        n, m = instance.n, instance.m
        self.instance = instance
        self.n, self.m, self.k = n, m, instance.k
        self.closed = bool(instance.return_to_start)
        self.ends_xy = ends if self.closed else None
        # rows index like lists (see the module docstring); typed as such for the primitives
        nodes = n + m + 1 + (m if self.ends_xy is not None else 0)
        if nodes * nodes <= DENSE_ENTRIES:  # small: the whole table, a plain list of rows
            table = node_distances(instance, self.ends_xy)
            table.flags.writeable = False
            self.dist = cast("list[list[float]]", [row.data for row in table])
        else:
            self.dist = cast("list[list[float]]", LazyRows(instance, self.ends_xy))
        self.sink = n + m
        self._ends = ends is not None and self.closed
        self.dc = float(instance.distance_cost)
        self.reward: list[float] = instance.reward.tolist()
        self.act: list[float] = instance.activation_cost.tolist()
        self.demand_np = instance.demand
        self.cap_np = instance.capacity + CAPACITY_TOL
        self.demand: list[list[float]] = instance.demand.tolist()
        self.cap: list[list[float]] = self.cap_np.tolist()
        self.inv_cap: list[list[float]] = [[1.0 / max(c, EPS) for c in row] for row in self.cap]

    @property
    def dist_np(self) -> np.ndarray:
        """The whole table as one array (built on each call: O((n + m)²) memory)."""
        return node_distances(self.instance, self.ends_xy)

    # ----------------------------------------------------------------- endpoints
    def start(self, robot: int) -> int:
        return self.n + robot

    def end(self, robot: int) -> int:
        if not self.closed:
            return self.sink
        return self.n + self.m + 1 + robot if self._ends else self.n + robot

    def path(self, robot: int) -> tuple[list[list[float]], int, int]:
        """(distances, start node, end node) of ``robot``: the arguments of the path primitives."""
        return self.dist, self.n + robot, self.end(robot)

    # ------------------------------------------------------------------- costs
    def length(self, robot: int, route: Sequence[int]) -> float:
        return path_length(self.dist, self.n + robot, self.end(robot), route)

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
        """Each task at most once and every route within capacity (:mod:`mrta_opt.routes.validate`)."""
        return feasible(self.instance, routes)

    def nets(self, robot: int, route: Sequence[int]) -> list[float]:
        """``reward - distance_cost * removal saving`` of every task of ``route``: what each
        task adds to the route's value where it stands."""
        d, rw, dc = self.dist, self.reward, self.dc
        path = [self.n + robot, *route, self.end(robot)]
        return [rw[b] - dc * (d[a][b] + d[b][c] - d[a][c]) for a, b, c in zip(path, path[1:], path[2:])]

    def prune(self, robot: int, route: Sequence[int]) -> list[int]:
        """``route`` without the tasks whose reward is below the distance they add (the most
        negative :meth:`nets` first, one at a time)."""
        route = list(route)
        while route:
            nets = self.nets(robot, route)
            worst = min(nets)
            if worst >= -EPS:
                break
            route.pop(nets.index(worst))
        return route

    def drop_to_fit(
        self, robot: int, route: list[int], load: Sequence[float] | None = None, keep: int = -1
    ) -> list[int]:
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
        """(added length, position) of the cheapest place for ``task`` in ``route``."""
        return best_position(self.dist, self.n + robot, self.end(robot), route, task)

    def removal_saving(self, robot: int, route: Sequence[int], pos: int) -> float:
        """Length saved by removing ``route[pos]``."""
        d = self.dist
        prev = route[pos - 1] if pos > 0 else self.n + robot
        nxt = route[pos + 1] if pos + 1 < len(route) else self.end(robot)
        j = route[pos]
        return d[prev][j] + d[j][nxt] - d[prev][nxt]

    def polish(self, robot: int, route: Sequence[int], deadline: float = math.inf) -> list[int]:
        """:func:`mrta_opt.routes.polish.polish` on ``robot``'s path (``DeadlineReached`` past
        ``deadline``)."""
        return polish(self.dist, self.n + robot, self.end(robot), route, deadline)

    def cheapest_insertion(self, robot: int, tasks: Sequence[int], deadline: float = math.inf) -> list[int]:
        """Order ``tasks`` for ``robot`` by global cheapest insertion (ties: lower task index);
        :class:`~mrta_opt.routes.insertion.DeadlineReached` past ``deadline``."""
        return cheapest_order(self.dist, self.n + robot, self.end(robot), tasks, deadline)
