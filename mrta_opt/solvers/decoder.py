"""The shared allocation decoder of GA and PSO (and anyone else with an allocation vector).

Encoding (paper §5.3): ``alloc[j]`` is the robot of task ``j`` with ``0`` = unallocated and
``1..m`` = robot ``alloc[j] - 1``. Decoding turns any such vector into a feasible plan, robot by
robot:

1. capacity repair, if some resource is over capacity: order the tasks by nearest neighbour
   from the robot's start and drop tasks until they fit, worst value per unit of overloaded
   resource first — tasks whose reward is below the distance they add go first (most
   negative first), then the smallest ``(reward - distance_cost * saving) / share`` where
   ``share`` sums the task's demand over the overloaded resources as fractions of capacity
   (ties: lower task index; deterministic). The ranking is made once per set of overloaded
   resources, on the order before any drop;
2. order the remaining tasks: exactly (every permutation) when there are at most 4, else by
   global cheapest insertion;
3. 2-opt and or-opt on the route (more than 4 tasks);
4. prune: drop tasks whose reward is below the distance they add (most negative first), then
   polish again;
5. drop the whole route if its value (eq. 4) is not positive — an empty robot is worth 0.

A robot's decoded route depends only on (robot, its task set), so it is cached under that key,
and whole-vector fitness is cached by the vector's bytes: GA/PSO populations revisit both a lot.
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

from mrta_opt.instance import Instance
from mrta_opt.routes.exact_order import exact_order
from mrta_opt.routes.insertion import DeadlineReached
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.polish import EXACT_ORDER
from mrta_opt.tolerances import EPS

#: Decoded (robot, task set) routes and vector fitnesses kept before the caches are cleared.
CACHE_LIMIT = 200_000
#: fitness_many works on chunks of rows whose one-hot masks (rows × m × n bools) fit this.
ONEHOT_BYTES = 64 * 2**20


class Decoder:
    """Decode allocation vectors of one instance into feasible index routes."""

    def __init__(self, instance: Instance, *, polish: bool = True, prune: bool = True, kit: RouteKit | None = None):
        self.instance = instance
        self.kit = kit if kit is not None else RouteKit(instance)
        self.polish = polish
        self.prune = prune
        self._routes: dict[tuple[int, tuple[int, ...]], tuple[tuple[int, ...], float]] = {}
        self._fitness: dict[bytes, float] = {}
        self._packed: dict[tuple[int, bytes], tuple[tuple[int, ...], float]] = {}
        self.route_builds = 0  # cache misses, for diagnostics

    # ------------------------------------------------------------------ robots
    def robot_route(
        self, robot: int, tasks: Sequence[int], deadline: float = math.inf
    ) -> tuple[tuple[int, ...], float]:
        """(route, value) decoded for ``robot`` given its allocated ``tasks`` (any order);
        :class:`~mrta_opt.routes.insertion.DeadlineReached` (and nothing cached) when
        ``deadline`` passes during the build (one build of a 100-task set took over a second)."""
        key = (robot, tuple(sorted(tasks)))
        hit = self._routes.get(key)
        if hit is not None:
            return hit
        if len(self._routes) > CACHE_LIMIT:
            self._routes.clear()
        self.route_builds += 1
        out = self._build(robot, key[1], deadline)
        self._routes[key] = out
        return out

    def remember(self, routes: Sequence[Sequence[int]]) -> None:
        """Use these (feasible) routes for their task sets where they beat the decoder's own, so
        a warm-start individual scores at least what its plan is worth."""
        for i, r in enumerate(routes):
            if not r:
                continue
            own = self.robot_route(i, r)
            value = self.kit.value(i, r)
            if value > own[1] + EPS:
                self._routes[(i, tuple(sorted(r)))] = (tuple(r), value)
                self._packed.clear()
                self._fitness.clear()

    def _build(self, robot: int, tasks: tuple[int, ...], deadline: float = math.inf) -> tuple[tuple[int, ...], float]:
        if not tasks:
            return (), 0.0
        kit = self.kit
        route = list(tasks)
        load = kit.load(route)
        if any(x > c for x, c in zip(load, kit.cap[robot])):
            # rank on a cheap nearest-neighbour order: the set is about to shrink anyway
            route = kit.drop_to_fit(robot, self._nearest_neighbour(robot, route), load)
        if self.polish and len(route) <= EXACT_ORDER:
            route = exact_order(*kit.path(robot), route)  # at least as short as insertion + polish
        else:
            route = kit.cheapest_insertion(robot, route, deadline)
            if self.polish:
                route = kit.polish(robot, route, deadline)
        if self.prune and route:
            pruned = kit.prune(robot, route)
            if len(pruned) < len(route):
                route = kit.polish(robot, pruned, deadline) if self.polish else pruned
        value = kit.value(robot, route)
        if value <= 0.0:
            return (), 0.0
        return tuple(route), value

    def _nearest_neighbour(self, robot: int, tasks: list[int]) -> list[int]:
        d = self.kit.dist
        todo, route, here = sorted(tasks), [], self.kit.start(robot)
        while todo:
            row = d[here]
            here = min(todo, key=row.__getitem__)
            todo.remove(here)
            route.append(here)
        return route

    # ----------------------------------------------------------------- vectors
    def _groups(self, alloc: np.ndarray) -> list[list[int]]:
        groups: list[list[int]] = [[] for _ in range(self.kit.m + 1)]
        for j, g in enumerate(alloc.tolist()):
            groups[g].append(j)
        return groups

    def decode(self, alloc: np.ndarray) -> list[list[int]]:
        """Feasible index routes (one list per robot) for allocation vector ``alloc``."""
        alloc = self._check(alloc)
        groups = self._groups(alloc)
        return [list(self.robot_route(i, groups[i + 1])[0]) for i in range(self.kit.m)]

    def fitness(self, alloc: np.ndarray) -> float:
        """Objective of the decoded plan (cached; builds no route lists on a hit)."""
        alloc = self._check(alloc)
        key = alloc.tobytes()
        hit = self._fitness.get(key)
        if hit is not None:
            return hit
        if len(self._fitness) > CACHE_LIMIT:
            self._fitness.clear()
        groups = self._groups(alloc)
        v = 0.0
        for i in range(self.kit.m):
            if groups[i + 1]:
                v += self.robot_route(i, groups[i + 1])[1]
        self._fitness[key] = v
        return v

    def fitness_within(self, population: np.ndarray, deadline: float) -> tuple[np.ndarray, int]:
        """(:meth:`fitness_many` of ``population`` stopped at ``deadline``, the rows done):
        the evaluation step of the GA and PSO."""
        fit = self.fitness_many(population, deadline=deadline)
        return fit, int(np.isfinite(fit).sum())

    def fitness_many(self, population: np.ndarray, deadline: float | None = None) -> np.ndarray:
        """Fitness of each row of ``population [P, n]``; rows left when ``deadline`` (a
        ``time.perf_counter()`` value) passes are ``-inf`` (real fitness is never below 0); it
        is checked before each route built, as one row of a large instance may take seconds.

        Vectorised grouping: one-hot masks of all rows are bit-packed at once and each
        robot's packed mask is its cache key, so a cache hit costs a bytes slice and a dict
        lookup."""
        pop = np.asarray(population)
        if pop.ndim != 2 or pop.shape[1] != self.kit.n:
            raise ValueError(f"population must have shape (P, {self.kit.n}), got {pop.shape}")
        pop = pop.astype(np.int16, copy=False)
        size, m = len(pop), self.kit.m
        out = np.full(size, -np.inf)
        if m == 0 or self.kit.n == 0:
            out[:] = 0.0
            return out
        if deadline is not None and time.perf_counter() > deadline:
            return out  # not even the masks below (half a second at n = 10 000, m = 100)
        rows = max(1, ONEHOT_BYTES // (m * self.kit.n))  # the one-hot masks below are [rows, m, n]
        if size > rows:
            for lo in range(0, size, rows):
                if deadline is not None and time.perf_counter() > deadline:
                    break
                out[lo : lo + rows] = self.fitness_many(pop[lo : lo + rows], deadline)
            return out
        onehot = pop[:, None, :] == np.arange(1, m + 1, dtype=np.int16)[None, :, None]
        width = (self.kit.n + 7) // 8
        packed = np.packbits(onehot, axis=2).tobytes()
        used = onehot.any(axis=2).tolist()
        routes, fitness = self._packed, self._fitness
        if len(routes) > CACHE_LIMIT:
            routes.clear()
        if len(fitness) > CACHE_LIMIT:
            fitness.clear()
        for p in range(size):
            if deadline is not None and time.perf_counter() > deadline:
                break
            key = pop[p].tobytes()
            v = fitness.get(key)
            if v is None:
                v = 0.0
                base = p * m * width
                for i in range(m):
                    if not used[p][i]:
                        continue
                    rkey = (i, packed[base + i * width : base + (i + 1) * width])
                    hit = routes.get(rkey)
                    if hit is None:
                        try:
                            hit = self.robot_route(
                                i, np.flatnonzero(onehot[p, i]).tolist(), math.inf if deadline is None else deadline
                            )
                        except DeadlineReached:
                            return out  # this row unfinished: it stays -inf with the rest
                        routes[rkey] = hit
                    v += hit[1]
                fitness[key] = v
            out[p] = v
        return out

    def _check(self, alloc: np.ndarray) -> np.ndarray:
        a = np.asarray(alloc)
        if a.shape != (self.kit.n,):
            raise ValueError(f"allocation must have shape ({self.kit.n},), got {a.shape}")
        if a.dtype != np.int16:
            a = a.astype(np.int16)
        return a

    def encode(self, routes: Sequence[Sequence[int]]) -> np.ndarray:
        """Allocation vector (0 = unallocated, i + 1 = robot i) of index routes."""
        a = np.zeros(self.kit.n, dtype=np.int16)
        for i, r in enumerate(routes):
            for j in r:
                a[j] = i + 1
        return a


def decode(instance: Instance, alloc: np.ndarray) -> list[list[int]]:
    """One-off decode (builds a fresh :class:`Decoder`; reuse one in loops)."""
    return Decoder(instance).decode(alloc)
