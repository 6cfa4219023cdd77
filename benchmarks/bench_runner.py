"""Runner overhead: jobs per second for a trivial solver on 1,000 tiny jobs (parent re-check,
one SQLite transaction per row, and for the pool: pickling + inter-process round trips).

    .venv/bin/python -m pytest benchmarks/bench_runner.py --benchmark-json=runner.json

The solver object is passed directly (not registered); the pool is started before timing, so
the figure is steady-state throughput, not interpreter start-up.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # spawned workers unpickle EmptySolver from here

from mrta_opt.bench.executors import InlineExecutor, LocalExecutor  # noqa: E402
from mrta_opt.bench.jobs import InstanceRef, make_jobs  # noqa: E402
from mrta_opt.bench.runner import run_jobs  # noqa: E402
from mrta_opt.bench.store import Store  # noqa: E402
from mrta_opt.instance import Instance  # noqa: E402
from mrta_opt.solvers.base import SolveResult, empty_routes  # noqa: E402

JOBS = 1000


@dataclass(frozen=True)
class NoParams:
    pass


class EmptySolver:
    """Returns the empty plan at once: all measured time is the runner's."""

    name = "empty"
    description = "serves nothing (runner benchmark)"
    params_type = NoParams
    warm_start = False

    def supports(self, instance):
        return None

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        return SolveResult(routes=empty_routes(instance))


def _tiny(seed: int) -> Instance:
    rng = np.random.default_rng(seed)
    n, m, k = 6, 2, 3
    return Instance(
        name=f"bench-tiny-{seed}",
        resources=tuple(f"r{x}" for x in range(k)),
        width=20.0,
        height=20.0,
        robot_ids=("A0", "A1"),
        robot_pos=rng.uniform(0, 20, (m, 2)),
        capacity=rng.integers(3, 11, (m, k)).astype(float),
        activation_cost=np.full(m, 3.0),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=rng.uniform(0, 20, (n, 2)),
        demand=rng.integers(0, 4, (n, k)).astype(float),
        reward=rng.uniform(3, 15, n),
    )


def _jobs():
    refs = [InstanceRef.from_instance(_tiny(s), set_name="bench") for s in range(10)]
    return make_jobs(refs, [EmptySolver()], range(JOBS // 10), 1.0)


@pytest.mark.parametrize("executor", ["inline", "local-2"])
def test_runner_jobs_per_second(benchmark, tmp_path, executor):
    jobs = _jobs()
    ex = InlineExecutor() if executor == "inline" else LocalExecutor(workers=2)
    counter = iter(range(10**6))
    if executor != "inline":  # start the pool's workers outside the timed region
        with Store(tmp_path / "warm.sqlite") as st:
            run_jobs(jobs[:20], st, ex, progress=False)

    def setup():
        return (Store(tmp_path / f"r{next(counter)}.sqlite"),), {}

    def run(store):
        s = run_jobs(jobs, store, ex, progress=False)
        assert s.ran == JOBS and s.ok == JOBS
        store.close()
        return s

    try:
        summary = benchmark.pedantic(run, setup=setup, rounds=3, iterations=1)
    finally:
        ex.close()
    benchmark.extra_info["jobs"] = JOBS
    benchmark.extra_info["jobs_per_second_last_round"] = summary.jobs_per_second
    benchmark.extra_info["jobs_per_second_median"] = JOBS / benchmark.stats.stats.median
