"""Checks shared by the tests of the solvers built on an outside routing library (OR-Tools,
PyVRP): same calls, same instances, each test file states its own thresholds."""

from __future__ import annotations

import time

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.solvers.brute_force import BruteForceSolver


def check_time_limit(solver, make_instance) -> None:
    inst = make_instance(60, 10, seed=9)
    t0 = time.perf_counter()
    res = solver.solve(inst, time_limit=1.0, seed=0)
    assert time.perf_counter() - t0 <= 1.0 * 1.1 + 0.5
    assert evaluate_indices(inst, res.routes).feasible


def brute_force_hits(solver, make_instance, time_limit: float) -> int:
    """On how many of 10 tiny instances ``solver`` finds the optimum (never beating it)."""
    hits = 0
    for seed in range(10):
        inst = make_instance(5 + seed % 3, 2 + seed % 2, seed=100 + seed, return_to_start=seed % 2 == 1)
        opt = objective(inst, BruteForceSolver().solve(inst, time_limit=10, seed=0).routes)
        got = objective(inst, solver.solve(inst, time_limit=time_limit, seed=0).routes)
        assert got <= opt + 1e-6
        hits += got >= opt - 1e-6
    return hits


def check_warm_start_kept(solver, make_instance, time_limit: float) -> None:
    inst = make_instance(30, 5, seed=11)
    start = solver.solve(inst, time_limit=0.5, seed=0).routes
    res = solver.solve(inst, time_limit=time_limit, seed=3, initial=start)
    assert objective(inst, res.routes) >= objective(inst, start) - 1e-9


def check_degenerate(solver, make_instance) -> None:
    inst = make_instance(5, 2, k=0)
    assert evaluate_indices(inst, solver.solve(inst, time_limit=0.2, seed=0).routes).feasible
    assert solver.solve(make_instance(0, 2), time_limit=0.2, seed=0).routes == ((), ())
