"""PyVRP adapter: feasible, deterministic for a seed, timely, exact on tiny cases, near the
CVRPLIB optima, and faithful to open/closed routes and K-dimensional capacity."""

from __future__ import annotations

import pytest

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.solvers.pyvrp_solver import PyVrpSolver
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution
from tests.solvers.routing_checks import (
    brute_force_hits,
    check_degenerate,
    check_every_capacity_dimension,
    check_open_and_closed_routes,
    check_time_limit,
    check_warm_start_kept,
)

SOLVER = PyVrpSolver()


def test_open_and_closed_routes():
    check_open_and_closed_routes(SOLVER, 0.5)


def test_every_capacity_dimension_is_respected():
    check_every_capacity_dimension(SOLVER, 0.5)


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
    assert SOLVER.solve(small, time_limit=0.3, seed=1).routes == SOLVER.solve(small, time_limit=0.3, seed=1).routes


def test_time_limit_honoured(make_instance):
    check_time_limit(SOLVER, make_instance)


def test_matches_brute_force_on_tiny_instances(make_instance):
    hits = brute_force_hits(SOLVER, make_instance, params={"max_iterations": 500})
    assert hits >= 9, f"optimum found on {hits}/10 tiny instances"


def test_warm_start_is_never_lost(make_instance):
    check_warm_start_kept(SOLVER, make_instance, time_limit=0.2)


def test_degenerate_instances(make_instance):
    check_degenerate(SOLVER, make_instance)


@pytest.mark.parametrize("name,iterations", [("P-n16-k8", 2000), ("A-n32-k5", 5000)])
def test_cvrplib_near_optimum(cvrplib_dir, name, iterations):
    # an iteration budget, not a wall-clock limit: the same search on a loaded machine (120 s is a cap)
    inst = import_vrplib(cvrplib_dir / f"{name}.vrp")
    _, best = read_vrplib_solution(cvrplib_dir / f"{name}.sol")
    ev = evaluate_indices(
        inst, SOLVER.solve(inst, time_limit=120, seed=0, params={"max_iterations": iterations}).routes
    )
    assert ev.feasible and ev.tasks_served == inst.n
    assert ev.distance <= best * 1.005


@pytest.mark.parametrize("factor", [1e6, 1e10])
def test_money_scaled_up_finds_the_same_plan_not_the_empty_one(make_instance, factor):
    # every money term ×factor: the same best plan, worth ×factor (it used to come back empty,
    # silently, once the terms outgrew PyVRP's default load penalties)
    inst = make_instance(12, 3, seed=4)
    big = inst.replace(
        reward=inst.reward * factor,
        activation_cost=inst.activation_cost * factor,
        distance_cost=inst.distance_cost * factor,
    )
    budget = {"max_iterations": 300}
    small = SOLVER.solve(inst, time_limit=30, seed=0, params=budget)
    res = SOLVER.solve(big, time_limit=30, seed=0, params=budget)
    ev_small, ev = evaluate_indices(inst, small.routes), evaluate_indices(big, res.routes)
    assert ev_small.objective > 0 and any(res.routes)
    assert ev.feasible and ev.objective == pytest.approx(factor * ev_small.objective, rel=1e-6)
    assert res.info["pyvrp_feasible"] and res.info["penalty_factor"] > 1.0
