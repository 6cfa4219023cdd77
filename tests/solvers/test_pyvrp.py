"""PyVRP adapter: feasible, deterministic for a seed, timely, exact on tiny cases, near the
CVRPLIB optima, and faithful to open/closed routes and K-dimensional capacity."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.pyvrp_solver import PyVrpSolver
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution
from tests.solvers.routing_checks import brute_force_hits, check_degenerate, check_time_limit, check_warm_start_kept

SOLVER = PyVrpSolver()


def line_instance(return_to_start: bool) -> Instance:
    """One robot at the origin, tasks on a line: open optimum serves both, closed serves none.

    Open: 0 -> 4 -> 10 costs 10 for reward 13 (value 3; the other order costs 16, the task at 4
    alone is worth 2). Closed: every tour through the task at 10 costs 20 > 13 and the task at
    4 alone costs 8 > 6, so the empty plan (value 0) is optimal.
    """
    return Instance(name="line", resources=("r",), width=20, height=20, robot_ids=("A",),
                    robot_pos=np.array([[0.0, 0.0]]), capacity=np.array([[5.0]]),
                    activation_cost=np.array([0.0]), task_ids=("T0", "T1"),
                    task_pos=np.array([[10.0, 0.0], [4.0, 0.0]]), demand=np.array([[1.0], [1.0]]),
                    reward=np.array([7.0, 6.0]), return_to_start=return_to_start)


def test_open_and_closed_routes():
    open_res = SOLVER.solve(line_instance(False), time_limit=0.5, seed=0)
    assert open_res.routes == ((1, 0),)
    assert objective(line_instance(False), open_res.routes) == pytest.approx(3.0)
    closed_res = SOLVER.solve(line_instance(True), time_limit=0.5, seed=0)
    assert closed_res.routes == ((),)


def test_every_capacity_dimension_is_respected():
    # Plenty of resource 0 but room for one task in resource 1; rewards make all worth serving.
    inst = Instance(name="k2", resources=("a", "b"), width=10, height=10, robot_ids=("A",),
                    robot_pos=np.array([[5.0, 5.0]]), capacity=np.array([[10.0, 1.0]]),
                    activation_cost=np.array([1.0]), task_ids=("T0", "T1", "T2"),
                    task_pos=np.array([[5.0, 6.0], [6.0, 5.0], [4.0, 5.0]]),
                    demand=np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]), reward=np.array([20.0, 30.0, 25.0]))
    res = SOLVER.solve(inst, time_limit=0.5, seed=0)
    assert res.routes == ((1,),)


@pytest.mark.parametrize("seed,closed", [(0, False), (1, True), (2, False), (3, True)])
def test_random_instances_feasible_nonnegative_and_traced(make_instance, seed, closed):
    inst = make_instance(14, 4, seed=seed, return_to_start=closed)
    res = SOLVER.solve(inst, time_limit=0.4, seed=seed)
    ev = evaluate_indices(inst, res.routes)
    assert ev.feasible, ev.violations
    assert ev.objective >= 0.0
    assert res.trace and res.trace[-1][1] == pytest.approx(ev.objective)
    assert [v for _, v in res.trace] == sorted(v for _, v in res.trace)
    assert not res.optimal and res.bound is None


def test_same_seed_same_routes(make_instance):
    inst = make_instance(20, 4, seed=7)
    budget = {"max_iterations": 300}
    a = SOLVER.solve(inst, time_limit=30, seed=5, params=budget)
    b = SOLVER.solve(inst, time_limit=30, seed=5, params=budget)
    assert a.routes == b.routes and a.info["iterations"] == 300
    # Under a time limit alone the trajectory is the same; a small case converges well inside it.
    small = make_instance(8, 3, seed=8)
    assert (SOLVER.solve(small, time_limit=0.3, seed=1).routes
            == SOLVER.solve(small, time_limit=0.3, seed=1).routes)


def test_time_limit_honoured(make_instance):
    check_time_limit(SOLVER, make_instance)


def test_matches_brute_force_on_tiny_instances(make_instance):
    hits = brute_force_hits(SOLVER, make_instance, time_limit=0.2)
    assert hits >= 9, f"optimum found on {hits}/10 tiny instances"


def test_warm_start_is_never_lost(make_instance):
    check_warm_start_kept(SOLVER, make_instance, time_limit=0.2)


def test_degenerate_instances(make_instance):
    check_degenerate(SOLVER, make_instance)


@pytest.mark.parametrize("name,limit", [("P-n16-k8", 1.0), ("A-n32-k5", 3.0)])
def test_cvrplib_near_optimum(cvrplib_dir, name, limit):
    inst = import_vrplib(cvrplib_dir / f"{name}.vrp")
    _, best = read_vrplib_solution(cvrplib_dir / f"{name}.sol")
    ev = evaluate_indices(inst, SOLVER.solve(inst, time_limit=limit, seed=0).routes)
    assert ev.feasible and ev.tasks_served == inst.n
    assert ev.distance <= best * 1.005
