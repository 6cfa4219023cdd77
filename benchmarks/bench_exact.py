"""Wall time of the exact solvers and of the LP bound on ``uniform`` instances (K = 3).

    .venv/bin/python -m pytest benchmarks/bench_exact.py --benchmark-json=exact.json

``extra_info`` records whether each run proved optimality and its objective. For the
time-to-optimality tables over many seeds and the CVRPLIB check see ``exact_timing.py``.
"""

from __future__ import annotations

import warnings

import pytest

from mrta_opt.evaluator import objective
from mrta_opt.generate import generate
from mrta_opt.solvers.bound import upper_bound
from mrta_opt.solvers.brute_force import BruteForceSolver
from mrta_opt.solvers.exact_cpsat import CpSatSolver
from mrta_opt.solvers.milp import MilpSolver


@pytest.mark.parametrize(
    "solver,n,m",
    [
        (BruteForceSolver(), 8, 3),
        (MilpSolver(), 12, 3),
        (MilpSolver(), 20, 5),
        (CpSatSolver(), 8, 3),
        (CpSatSolver(), 12, 3),
    ],
    ids=lambda x: getattr(x, "name", str(x)),
)
def test_exact_solve(benchmark, solver, n, m):
    inst = generate("uniform", n=n, m=m, seed=0)

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return solver.solve(inst, time_limit=120, seed=0)

    res = benchmark.pedantic(run, rounds=3, iterations=1)
    benchmark.extra_info.update(optimal=res.optimal, objective=objective(inst, res.routes), n=n, m=m)
    assert res.optimal


def test_upper_bound_n100_m20(benchmark):
    inst = generate("uniform", n=100, m=20, seed=0)
    value = benchmark.pedantic(upper_bound, args=(inst,), rounds=3, iterations=1)
    benchmark.extra_info.update(bound=value)
