"""Checks shared by the tests of the solvers built on an outside routing library (OR-Tools,
PyVRP): same calls, same instances, each test file states its own thresholds."""

from __future__ import annotations

import time

import numpy as np
import pytest

from mrta_opt.budget import PROMISE
from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.brute_force import BruteForceSolver


def check_time_limit(solver, make_instance) -> None:
    inst = make_instance(60, 10, seed=9)
    t0 = time.perf_counter()
    res = solver.solve(inst, time_limit=1.0, seed=0)
    assert time.perf_counter() - t0 <= PROMISE.allowed(1.0)
    assert evaluate_indices(inst, res.routes).feasible


def brute_force_hits(solver, make_instance, params: dict, time_limit: float = 60.0) -> int:
    """On how many of 10 tiny instances ``solver`` finds the optimum (never beating it).

    Quality is asserted under a solution or iteration budget (``params``), never under a
    wall-clock limit: ``time_limit`` is only a generous cap, so a loaded machine cannot fail it."""
    hits = 0
    for seed in range(10):
        inst = make_instance(5 + seed % 3, 2 + seed % 2, seed=100 + seed, return_to_start=seed % 2 == 1)
        opt = objective(inst, BruteForceSolver().solve(inst, time_limit=10, seed=0).routes)
        got = objective(inst, solver.solve(inst, time_limit=time_limit, seed=0, params=params).routes)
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


def line_instance(return_to_start: bool) -> Instance:
    """One robot at the origin, tasks on a line: open optimum serves both, closed serves none.

    Open: 0 -> 4 -> 10 costs 10 for reward 13 (value 3; the other order costs 16, the task at 4
    alone is worth 2). Closed: every tour through the task at 10 costs 20 > 13 and the task at
    4 alone costs 8 > 6, so the empty plan (value 0) is optimal.
    """
    return Instance(
        name="line",
        resources=("r",),
        width=20,
        height=20,
        robot_ids=("A",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[5.0]]),
        activation_cost=np.array([0.0]),
        task_ids=("T0", "T1"),
        task_pos=np.array([[10.0, 0.0], [4.0, 0.0]]),
        demand=np.array([[1.0], [1.0]]),
        reward=np.array([7.0, 6.0]),
        return_to_start=return_to_start,
    )


def check_open_and_closed_routes(solver, time_limit: float) -> None:
    open_res = solver.solve(line_instance(False), time_limit=time_limit, seed=0)
    assert open_res.routes == ((1, 0),)
    assert objective(line_instance(False), open_res.routes) == pytest.approx(3.0)
    assert solver.solve(line_instance(True), time_limit=time_limit, seed=0).routes == ((),)


def check_every_capacity_dimension(solver, time_limit: float) -> None:
    # Plenty of resource 0 but room for one task in resource 1; rewards make all worth serving.
    inst = Instance(
        name="k2",
        resources=("a", "b"),
        width=10,
        height=10,
        robot_ids=("A",),
        robot_pos=np.array([[5.0, 5.0]]),
        capacity=np.array([[10.0, 1.0]]),
        activation_cost=np.array([1.0]),
        task_ids=("T0", "T1", "T2"),
        task_pos=np.array([[5.0, 6.0], [6.0, 5.0], [4.0, 5.0]]),
        demand=np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]),
        reward=np.array([20.0, 30.0, 25.0]),
    )
    assert solver.solve(inst, time_limit=time_limit, seed=0).routes == ((1,),)
