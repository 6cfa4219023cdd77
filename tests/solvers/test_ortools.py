"""OR-Tools routing adapter: feasible, deterministic under a solution budget, timely, mostly
exact on tiny cases, near the CVRPLIB optima, faithful to open/closed routes and K-dimensional
capacity; and its constructive start opens robots with whole bundles of tasks."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.ortools_routing import OrToolsSolver, insertion_routes
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution
from tests.solvers.routing_checks import (
    brute_force_hits,
    check_degenerate,
    check_every_capacity_dimension,
    check_open_and_closed_routes,
    check_time_limit,
    check_warm_start_kept,
)

SOLVER = OrToolsSolver()


def test_open_and_closed_routes():
    check_open_and_closed_routes(SOLVER, 0.3)


def test_every_capacity_dimension_is_respected():
    check_every_capacity_dimension(SOLVER, 0.3)


def test_insertion_start_opens_a_robot_for_a_bundle():
    # Activation 10: no single task (reward 6, 1 away) pays for the robot; three together do.
    inst = Instance(
        name="bundle",
        resources=("r",),
        width=10,
        height=10,
        robot_ids=("A",),
        robot_pos=np.array([[5.0, 5.0]]),
        capacity=np.array([[3.0]]),
        activation_cost=np.array([10.0]),
        task_ids=("T0", "T1", "T2"),
        task_pos=np.array([[5.0, 6.0], [5.0, 7.0], [5.0, 8.0]]),
        demand=np.ones((3, 1)),
        reward=np.full(3, 6.0),
    )
    plan = insertion_routes(inst)
    assert plan == [[0, 1, 2]]
    assert objective(inst, plan) == pytest.approx(18 - 10 - 3)


@pytest.mark.parametrize("seed,closed", [(0, False), (1, True), (2, False), (3, True)])
def test_random_instances_feasible_nonnegative_and_traced(make_instance, seed, closed):
    inst = make_instance(14, 4, seed=seed, return_to_start=closed)
    plan = insertion_routes(inst)
    assert evaluate_indices(inst, plan).feasible
    # The search starts from this plan: its construction takes milliseconds of a 10 % share of
    # the limit, so the limit leaves room for it even on a loaded machine.
    res = SOLVER.solve(inst, time_limit=1.5, seed=seed)
    ev = evaluate_indices(inst, res.routes)
    assert ev.feasible, ev.violations
    assert ev.objective >= max(0.0, objective(inst, plan)) - 1e-9
    assert res.trace and res.trace[-1][1] == pytest.approx(ev.objective)
    assert [v for _, v in res.trace] == sorted(v for _, v in res.trace)
    assert not res.optimal and res.bound is None


def test_same_budget_same_routes(make_instance):
    # OR-Tools has no seed and its search is deterministic; a solution budget makes the stopping
    # point deterministic too (a time limit alone does not, see the report).
    inst = make_instance(20, 4, seed=7)
    budget = {"solution_limit": 60}
    a = SOLVER.solve(inst, time_limit=30, seed=5, params=budget)
    b = SOLVER.solve(inst, time_limit=30, seed=5, params=budget)
    assert a.routes == b.routes


def test_time_limit_honoured(make_instance):
    check_time_limit(SOLVER, make_instance)


def test_mostly_matches_brute_force_on_tiny_instances(make_instance):
    hits = brute_force_hits(SOLVER, make_instance, params={"solution_limit": 100})
    assert hits >= 8, f"optimum found on {hits}/10 tiny instances"


def test_warm_start_is_never_lost(make_instance):
    check_warm_start_kept(SOLVER, make_instance, time_limit=0.3)


def test_degenerate_instances(make_instance):
    check_degenerate(SOLVER, make_instance)


@pytest.mark.parametrize("name,solutions", [("P-n16-k8", 300), pytest.param("A-n32-k5", 1500, marks=pytest.mark.slow)])
def test_cvrplib_within_five_percent(cvrplib_dir, name, solutions):
    # a solution budget, not a wall-clock limit: the same search on a loaded machine (120 s is a cap)
    inst = import_vrplib(cvrplib_dir / f"{name}.vrp")
    _, best = read_vrplib_solution(cvrplib_dir / f"{name}.sol")
    ev = evaluate_indices(inst, SOLVER.solve(inst, time_limit=120, seed=0, params={"solution_limit": solutions}).routes)
    assert ev.feasible and ev.tasks_served == inst.n
    assert ev.distance <= best * 1.05
