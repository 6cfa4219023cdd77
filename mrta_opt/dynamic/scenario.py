"""Turn a static instance into a dynamic scenario: robots join a standby queue in batches.

The paper's "limited number of tasks" setting (§5.1): every ``interval`` time units 2–3
robots are added to the standby queue. Used by tests and benchmarks that must not depend on
the generator's families.
"""

from __future__ import annotations

import numpy as np

from mrta_opt.instance import Instance


def staggered_arrivals(
    instance: Instance,
    *,
    interval: float = 30.0,
    batch: tuple[int, int] = (2, 3),
    seed: int = 0,
    max_active_robots: int | None = None,
    horizon: float | None = None,
) -> Instance:
    """A copy whose robots arrive in batches of ``batch[0]..batch[1]`` every ``interval`` (first at t = 0)."""
    rng = np.random.default_rng(seed)
    times = np.zeros(instance.m)
    i, t = 0, 0.0
    while i < instance.m:
        k = int(rng.integers(batch[0], batch[1] + 1))
        times[i : i + k] = t
        i += k
        t += interval
    return instance.replace(
        arrival_time=times,
        max_active_robots=max_active_robots,
        horizon=horizon,
        name=f"{instance.name}-dyn{int(interval)}",
    )


def random_scenario(
    rng: np.random.Generator,
    *,
    n: int = 20,
    m: int = 6,
    k: int = 3,
    size: float = 20.0,
    interval: float = 30.0,
    max_active_robots: int | None = None,
) -> Instance:
    """A random dynamic scenario on a ``size`` x ``size`` map (paper Table 1: 20 x 20).

    Robots join in batches of 2–3 every ``interval``; demands 0–3, capacities 3–10,
    rewards 3–15, activation costs 2–8 (same ranges as the tests' static instances).
    """
    cap = rng.integers(3, 11, size=(m, k)).astype(float)
    times = np.zeros(m)
    i, t = 0, 0.0
    while i < m:
        b = int(rng.integers(2, 4))
        times[i : i + b] = t
        i += b
        t += interval
    return Instance(
        name=f"random-n{n}-m{m}",
        resources=tuple(f"r{x}" for x in range(k)),
        width=size,
        height=size,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=rng.uniform(0, size, size=(m, 2)),
        capacity=cap,
        activation_cost=rng.uniform(2, 8, size=m).round(2),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=rng.uniform(0, size, size=(n, 2)),
        demand=rng.integers(0, 4, size=(n, k)).astype(float),
        reward=rng.uniform(3, 15, size=n).round(2),
        arrival_time=times,
        max_active_robots=max_active_robots,
    )
