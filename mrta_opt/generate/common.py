"""Shared pieces of the generator families: seeding, capacity scaling, rounding, assembly.

Every family draws from one ``np.random.Generator`` made by :func:`family_rng` from
``(family, n, m, k, seed)`` only, so the same arguments give the same instance (and, since
numbers are rounded before they reach the JSON, byte-identical files) on any machine.
"""

from __future__ import annotations

import zlib

import numpy as np

from mrta_opt import limits
from mrta_opt.fields import integer
from mrta_opt.instance import Instance

#: Paper Table 1: the scenario map is 20 x 20.
MAP_SIZE = 20.0
#: Largest n, m, K the generator accepts: what an instance load accepts (mrta_opt/limits.py),
#: so every generated file loads (and a typo like n=10000000 is caught).
MAX_TASKS, MAX_ROBOTS, MAX_RESOURCES = limits.MAX_TASKS, limits.MAX_ROBOTS, limits.MAX_RESOURCES
#: Decimals kept for generated reals (positions, rewards, costs): keeps the JSON short and stable.
DECIMALS = 2


def family_rng(family: str, n: int, m: int, k: int, seed: int) -> np.random.Generator:
    """A generator seeded from the family name (crc32: stable across runs, unlike hash())."""
    return np.random.default_rng(np.random.SeedSequence([zlib.crc32(family.encode()), n, m, k, seed]))


def check_sizes(n: int, m: int, k: int, seed: int) -> None:
    for name, value, lo, hi in (
        ("n", n, 0, MAX_TASKS),
        ("m", m, 1, MAX_ROBOTS),
        ("k", k, 1, MAX_RESOURCES),
        ("seed", seed, 0, 2**63 - 1),
    ):
        integer(value, name, low=lo, high=hi)


def scaled_capacity(weights: np.ndarray, demand: np.ndarray, supply: float) -> np.ndarray:
    """Integer capacities ``[m, K]``: column k shares ``supply * total demand of k`` in
    proportion to ``weights[:, k]``; every robot can hold at least the largest single demand
    of each resource, so no robot is useless by construction."""
    total = demand.sum(0) * supply  # [K]
    share = weights / weights.sum(0, keepdims=True)
    cap = np.floor(share * total[None, :] + 0.5)
    floor = demand.max(0, initial=1.0) if len(demand) else np.ones(weights.shape[1])
    return np.maximum(cap, floor[None, :])


def uniform_demand(rng: np.random.Generator, n: int, k: int, low: int = 0, high: int = 4) -> np.ndarray:
    """Integer demands in ``[low, high]`` with at least one unit per task."""
    d = rng.integers(low, high + 1, size=(n, k)).astype(float)
    empty = d.sum(1) == 0
    d[empty, rng.integers(0, k, size=int(empty.sum()))] = 1.0
    return d


def dominant_demand(
    rng: np.random.Generator, n: int, k: int, *, high: tuple[int, int] = (3, 6), low: tuple[int, int] = (0, 2)
) -> tuple[np.ndarray, np.ndarray]:
    """Demands where each task needs mostly one resource type; returns (demand, type [n])."""
    kind = rng.integers(0, k, size=n)
    d = rng.integers(low[0], low[1] + 1, size=(n, k)).astype(float)
    d[np.arange(n), kind] = rng.integers(high[0], high[1] + 1, size=n)
    return d, kind


def specialist_weights(rng: np.random.Generator, m: int, k: int, *, rich: float = 2.5) -> np.ndarray:
    """Capacity weights ``[m, K]``: robot i is rich in resource ``i mod K``, modest elsewhere."""
    w = rng.uniform(0.5, 1.0, size=(m, k))
    w[np.arange(m), np.arange(m) % k] *= rich
    return w


def positions(rng: np.random.Generator, count: int, size: float = MAP_SIZE) -> np.ndarray:
    return rng.uniform(0.0, size, size=(count, 2))


def build(
    name: str,
    *,
    robot_pos,
    capacity,
    activation_cost,
    task_pos,
    demand,
    reward,
    arrival_time=None,
    release_time=None,
    service_time=None,
    horizon=None,
    max_active_robots=None,
    size: float = MAP_SIZE,
    return_to_start: bool = False,
    distance_cost: float = 1.0,
) -> Instance:
    """Round every generated number (JSON stability) and assemble a validated Instance."""
    r = lambda a: None if a is None else np.round(np.asarray(a, dtype=float), DECIMALS)  # noqa: E731
    m, n, k = len(robot_pos), len(task_pos), capacity.shape[1]
    return Instance(
        name=name,
        resources=tuple(f"r{x}" for x in range(k)),
        width=size,
        height=size,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=np.clip(r(robot_pos), 0.0, size).reshape(m, 2),
        capacity=np.round(capacity).reshape(m, k),
        activation_cost=r(activation_cost),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=np.clip(r(task_pos), 0.0, size).reshape(n, 2),
        demand=np.round(demand).reshape(n, k),
        reward=r(reward),
        arrival_time=r(arrival_time),
        release_time=r(release_time),
        service_time=r(service_time),
        horizon=None if horizon is None else float(horizon),
        max_active_robots=max_active_robots,
        return_to_start=return_to_start,
        distance_cost=float(distance_cost),
    )


def instance_name(family: str, n: int, m: int, k: int, seed: int) -> str:
    return f"{family}-n{n}-m{m}-k{k}-s{seed}"
