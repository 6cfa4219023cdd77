"""Generic families: ``uniform`` and ``clustered`` (homogeneous-ish fleets, K resources).

Calibration (20 x 20 map, distance_cost 1, open routes): with n = 20, m = 5 a leg between
neighbouring tasks is 3–6 units and the leg from a robot to its first task 5–10; a task's
reward ``U(reward_low, reward_high) + reward_per_unit * sum(demand)`` averages about 10, an
activation cost about 5. So most tasks pay for their detour, but remote low-reward ones do not,
and fleet capacity (``supply`` = 0.9 of total demand per resource) leaves some tasks unserved
anyway. Measured (PyVRP, 2 s; instances/README.md): a good plan serves 0.79 of the tasks at
n = 12–20 and 0.85 at n = 30–100; at n = 6–8 the optimum serves 0.62 (tasks are sparse).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mrta_opt.generate.common import MAP_SIZE, build, positions, scaled_capacity, uniform_demand
from mrta_opt.generate.options import nonneg, ordered, positive


@dataclass(frozen=True)
class UniformOptions:
    #: Fleet capacity per resource as a fraction of total task demand.
    supply: float = 0.9
    reward_low: float = 3.0
    reward_high: float = 9.0
    #: Extra reward per unit of summed demand (bigger tasks are worth more).
    reward_per_unit: float = 0.8
    activation_low: float = 2.0
    activation_high: float = 8.0
    #: Highest per-resource demand of one task (integers 0..demand_max).
    demand_max: int = 4

    def __post_init__(self) -> None:
        positive(self, "supply", "demand_max")
        nonneg(self, "reward_low", "reward_high", "reward_per_unit", "activation_low", "activation_high")
        ordered(self, ("reward_low", "reward_high"), ("activation_low", "activation_high"))


@dataclass(frozen=True)
class ClusteredOptions(UniformOptions):
    #: Number of task clusters (0: about sqrt(n) / 1.5, at least 2).
    clusters: int = 0
    #: Standard deviation of a cluster (map units).
    spread: float = 1.5

    def __post_init__(self) -> None:
        super().__post_init__()
        nonneg(self, "clusters")
        positive(self, "spread")


def _common(rng: np.random.Generator, name: str, n: int, m: int, k: int, o: UniformOptions, task_pos: np.ndarray):
    demand = uniform_demand(rng, n, k, 0, o.demand_max)
    reward = rng.uniform(o.reward_low, o.reward_high, size=n) + o.reward_per_unit * demand.sum(1)
    weights = rng.uniform(0.6, 1.4, size=(m, k))
    return build(
        name,
        robot_pos=positions(rng, m),
        capacity=scaled_capacity(weights, demand, o.supply),
        activation_cost=rng.uniform(o.activation_low, o.activation_high, size=m),
        task_pos=task_pos,
        demand=demand,
        reward=reward,
    )


def uniform(rng: np.random.Generator, name: str, n: int, m: int, k: int, o: UniformOptions):
    """Robots and tasks uniform on the map; integer demands 0..4 per resource."""
    return _common(rng, name, n, m, k, o, positions(rng, n))


def clustered(rng: np.random.Generator, name: str, n: int, m: int, k: int, o: ClusteredOptions):
    """Tasks in Gaussian clusters (clipped to the map), robots uniform."""
    c = o.clusters or max(2, int(round(np.sqrt(max(n, 1)) / 1.5)))
    centres = rng.uniform(2.0, MAP_SIZE - 2.0, size=(c, 2))
    which = rng.integers(0, c, size=n)
    pos = np.clip(centres[which] + rng.normal(0.0, o.spread, size=(n, 2)), 0.0, MAP_SIZE)
    return _common(rng, name, n, m, k, o, pos)
