"""Exhaustive exact solver for tiny instances: the third opinion next to ``milp`` and ``cpsat``.

Two dynamic programmes, both exact:

1. per robot start, Held–Karp over task subsets (:mod:`mrta_opt.routes.held_karp`) gives the
   shortest path from the start through every subset S (closed when ``return_to_start``), so
   each robot's best value
   ``v_i(S) = r(S) − c_i − distance_cost · len_i(S)`` is known for every capacity-feasible S;
2. a DP over robots combines disjoint subsets: ``best_i(M) = max_{T ⊆ M} best_{i−1}(M \\ T) + v_i(T)``.
   Subsets with ``v_i(T) <= 0`` are skipped: giving robot i nothing instead is never worse.

Cost is O(2^n · n² + m · 4^n) array work, so it is limited to small n (default 8).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.routes import held_karp
from mrta_opt.solvers.base import SolveResult, Trace, make_params
from mrta_opt.tolerances import CAPACITY_TOL


@dataclass(frozen=True)
class BruteForceParams:
    #: Largest number of tasks accepted (the work grows as 4^n).
    max_tasks: int = 8

    def __post_init__(self) -> None:
        if not (isinstance(self.max_tasks, int) and 0 <= self.max_tasks <= 14):
            raise ValueError("max_tasks must be an integer in [0, 14]")


class BruteForceSolver:
    name: ClassVar[str] = "brute-force"
    description: ClassVar[str] = "exhaustive exact enumeration (subset DP + Held-Karp), n <= 8"
    params_type: ClassVar[type[BruteForceParams]] = BruteForceParams
    warm_start: ClassVar[bool] = False
    #: Deterministic: exhaustive, ties broken by index.
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: BruteForceParams | None = None) -> str | None:
        p = params or BruteForceParams()
        if instance.n > p.max_tasks:
            return (
                f"brute-force enumerates every plan and is limited to n <= {p.max_tasks} tasks "
                f"(this instance has n = {instance.n}); use milp or cpsat"
            )
        return None

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: BruteForceParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        p = make_params(BruteForceParams, params)
        reason = self.supports(instance, p)
        if reason is not None:
            raise ValueError(reason)
        trace = Trace(instance)
        n, m = instance.n, instance.m
        if n == 0 or m == 0:
            trace.offer(tuple(() for _ in range(m)), 0.0)
            return trace.result(optimal=True, bound=0.0, info={"method": "enumeration"})
        size = 1 << n
        masks = np.arange(size, dtype=np.int64)
        member = ((masks[:, None] >> np.arange(n)) & 1).astype(float)  # [2^n, n]
        reward = member @ instance.reward
        load = member @ instance.demand  # [2^n, K]
        tables: dict[tuple, np.ndarray] = {}
        values = []
        for i in range(m):
            key = tuple(instance.robot_pos[i])
            if key not in tables:
                tables[key] = held_karp.table(instance.robot_task_dist[i], instance.task_task_dist)
            length = held_karp.lengths(tables[key], instance.robot_task_dist[i], instance.return_to_start)
            ok = np.all(load <= instance.capacity[i] + CAPACITY_TOL, axis=1)
            v = reward - instance.activation_cost[i] - instance.distance_cost * length
            v = np.where(ok, v, -np.inf)
            v[0] = 0.0
            values.append(v)
        # DP over robots; choice[i][M] = subset robot i takes when tasks M are used by robots <= i
        best = np.full(size, -np.inf)
        best[0] = 0.0
        choices = []
        for i in range(m):
            new = best.copy()
            choice = np.zeros(size, dtype=np.int64)
            v = values[i]
            for t in np.flatnonzero(v > 0):
                sup = masks[(masks & t) == t]
                cand = best[sup ^ t] + v[t]
                better = cand > new[sup]
                new[sup[better]] = cand[better]
                choice[sup[better]] = t
            best = new
            choices.append(choice)
        mask = int(np.argmax(best))
        value = float(best[mask])
        routes: list[list[int]] = [[] for _ in range(m)]
        for i in range(m - 1, -1, -1):
            subset = int(choices[i][mask])
            if subset:
                routes[i] = held_karp.order(
                    tables[tuple(instance.robot_pos[i])],
                    instance.task_task_dist,
                    instance.robot_task_dist[i],
                    subset,
                    instance.return_to_start,
                )
            mask ^= subset
        trace.offer(routes)
        return trace.result(optimal=True, bound=value, info={"method": "enumeration", "dp_value": value})
