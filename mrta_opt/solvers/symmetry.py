"""Shared model pieces of the exact solvers: identical-robot classes, pruning, scaling.

Robots with the same start, capacity and activation cost are interchangeable in a static plan
(arrival times do not enter eq. 4), so any optimum can be permuted so that, within a class,
used robots come first and are ordered by the smallest task index they serve. The exact
solvers impose exactly that order; it removes the k! copies of every CVRP solution.
"""

from __future__ import annotations

import numpy as np

from mrta_opt.evaluator import CAPACITY_TOL
from mrta_opt.instance import Instance


def robot_classes(instance: Instance) -> list[list[int]]:
    """Robots grouped by identical (start, capacity, activation cost), in index order."""
    groups: dict[tuple, list[int]] = {}
    for i in range(instance.m):
        key = (tuple(instance.robot_pos[i]), tuple(instance.capacity[i]), float(instance.activation_cost[i]))
        groups.setdefault(key, []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def can_serve(instance: Instance) -> np.ndarray:
    """``[m, n]`` bool: task j alone fits robot i's capacity."""
    return np.all(instance.demand[None, :, :] <= instance.capacity[:, None, :] + CAPACITY_TOL, axis=2)


def pair_fits(instance: Instance) -> np.ndarray:
    """``[m, n, n]`` bool: tasks a and b together fit robot i (so an arc a→b is possible)."""
    pair = instance.demand[:, None, :] + instance.demand[None, :, :]
    return np.all(pair[None] <= instance.capacity[:, None, None, :] + CAPACITY_TOL, axis=3)


def max_tasks_per_robot(instance: Instance) -> np.ndarray:
    """``[m]`` an upper bound on how many tasks robot i can carry (per-resource knapsack count)."""
    n = instance.n
    out = np.full(instance.m, n, dtype=int)
    for i in range(instance.m):
        for kk in range(instance.k):
            d = np.sort(instance.demand[:, kk])
            cum = np.cumsum(d)
            out[i] = min(out[i], int(np.searchsorted(cum, instance.capacity[i, kk] + CAPACITY_TOL, side="right")))
    return out


def is_integral(values: np.ndarray, tol: float = 1e-9) -> bool:
    v = np.asarray(values, dtype=float)
    return bool(np.all(np.abs(v - np.round(v)) <= tol * np.maximum(1.0, np.abs(v))))


def canonical_order(instance: Instance, routes) -> list[list[int]]:
    """Permute routes within identical-robot classes into the order the solvers impose
    (used robots first, by smallest task served), so a warm start satisfies it."""
    out = [list(r) for r in routes]
    for cls in robot_classes(instance):
        group = sorted((out[i] for i in cls), key=lambda r: (not r, min(r) if r else 0))
        for i, r in zip(cls, group):
            out[i] = r
    return out
