"""Wall time of the heuristic baselines at the paper's settings (§5.3) on n = 50 tasks, m = 10
robots, K = 3: one round per seed (0, 1, 2), so the reported median is the median over 3 seeds.

    .venv/bin/python -m pytest benchmarks/bench_metaheuristics.py --benchmark-json=meta.json

GA and PSO run their full 1000 generations / iterations (the time limit is far away);
``extra_info`` holds each seed's objective. The decoder benchmark measures uncached decodes
of random allocation vectors (the GA/PSO inner loop).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrta_opt.instance import Instance
from mrta_opt.solvers import registry
from mrta_opt.solvers.decoder import Decoder

N, M, K = 50, 10, 3
SEEDS = (0, 1, 2)


def random_instance(n: int, m: int, k: int, seed: int, size: float = 20.0) -> Instance:
    """Same recipe as the test fixture (tests/conftest.py): most tasks worth serving."""
    rng = np.random.default_rng(seed)
    cap = rng.integers(3, 11, size=(m, k)).astype(float)
    pos = rng.uniform(0, size, size=(m, 2))
    act = rng.uniform(2, 8, size=m).round(2)
    return Instance(
        name=f"bench-n{n}-m{m}-k{k}-s{seed}",
        resources=tuple(f"r{x}" for x in range(k)),
        width=size,
        height=size,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=pos,
        capacity=cap,
        activation_cost=act,
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=rng.uniform(0, size, size=(n, 2)),
        demand=rng.integers(0, 4, size=(n, k)).astype(float),
        reward=rng.uniform(3, 15, size=n).round(2),
    )


@pytest.mark.parametrize("name", ["ga", "pso", "greedy", "auction", "cbba"])
def test_solver_paper_settings(benchmark, name):
    solver = registry.get(name)
    seeds = itertools.cycle(SEEDS)
    objectives: dict[int, float] = {}

    def setup():
        seed = next(seeds)
        return (random_instance(N, M, K, seed), seed), {}

    def run(instance, seed):
        res = solver.solve(instance, time_limit=600.0, seed=seed)
        from mrta_opt.evaluator import evaluate_indices

        ev = evaluate_indices(instance, res.routes)
        assert ev.feasible
        objectives[seed] = ev.objective
        return res

    benchmark.pedantic(run, setup=setup, rounds=len(SEEDS), iterations=1)
    benchmark.extra_info["objective_by_seed"] = objectives
    benchmark.extra_info["instance"] = f"n={N} m={M} K={K}"


def test_decoder_uncached(benchmark):
    inst = random_instance(N, M, K, 0)
    pop = np.random.default_rng(0).integers(0, M + 1, size=(500, N))

    def run():
        return Decoder(inst).fitness_many(pop)  # a fresh decoder: every robot route is built

    benchmark.pedantic(run, rounds=3, iterations=1)
    benchmark.extra_info["decodes_per_round"] = len(pop)
