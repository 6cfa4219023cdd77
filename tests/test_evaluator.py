"""The evaluator: a hand-checked instance, every violation type, open/closed routes, nint
rounding, and invariants of eq. 4 on random instances."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta_opt.evaluator import evaluate, evaluate_indices, fits, objective, route_length, route_value
from mrta_opt.instance import Instance
from mrta_opt.solution import Solution
from tests.conftest import random_instance

DATA = Path(__file__).parent / "data"


@pytest.fixture
def tiny() -> Instance:
    return Instance.load(DATA / "tiny.json")


def test_hand_checked_objective(tiny):
    # tests/data/README.md: A0 (0,0)->T0 (3,4)->T1 (6,8): 5 + 5 = 10, value 10 + 8 - 2 - 10 = 6;
    # A1 (10,10)->T2 (10,6): 4, value 6 - 1 - 4 = 1. Objective 7.
    ev = evaluate(tiny, {"A0": ["T0", "T1"], "A1": ["T2"]})
    assert ev.feasible
    assert (ev.objective, ev.reward, ev.activation_cost, ev.distance_cost, ev.distance) == (7.0, 24.0, 3.0, 14.0, 14.0)
    assert (ev.tasks_served, ev.robots_used) == (3, 2)
    assert [r.value for r in ev.per_robot] == [6.0, 1.0]
    assert ev.per_robot[0].load == (4.0, 2.0)
    sol = Solution.load(DATA / "tiny_solution.json")
    assert evaluate(tiny, sol.routes).objective == sol.objective == 7.0


def test_closed_routes_add_the_return_leg(tiny):
    # Return legs (6,8)->(0,0) = 10 and (10,6)->(10,10) = 4: 7 - 14 = -7.
    closed = tiny.replace(return_to_start=True)
    ev = evaluate(closed, {"A0": ["T0", "T1"], "A1": ["T2"]})
    assert ev.distance == 28.0 and ev.objective == -7.0
    assert route_length(closed, 0, [0, 1]) == 20.0 and route_length(tiny, 0, [0, 1]) == 10.0


def test_nint_rounds_each_leg_half_up(tiny):
    # T3 is exactly 2.5 from A0: nint = floor(2.5 + 0.5) = 3 (Python's round() would say 2).
    assert route_length(tiny, 0, [3]) == 2.5
    nint = tiny.replace(distance_rounding="nint")
    assert route_length(nint, 0, [3]) == 3.0
    # T3 -> T0: |(1.5, 2) - (3, 4)| = 2.5 -> 3; per leg, not on the sum: 3 + 3 = 6, not nint(5) = 5.
    assert route_length(nint, 0, [3, 0]) == 6.0 and route_length(tiny, 0, [3, 0]) == 5.0
    assert route_length(nint.replace(return_to_start=True), 0, [3]) == 6.0
    ev = evaluate(nint, {"A0": ["T3"]})
    assert ev.objective == 3.0 - 2.0 - 3.0


def test_empty_plan_is_zero(tiny):
    for plan in ({}, {"A0": [], "A1": []}):
        ev = evaluate(tiny, plan)
        assert ev.feasible and ev.objective == 0.0 and ev.robots_used == 0 and ev.tasks_served == 0


def test_empty_robots_cost_nothing(tiny):
    assert evaluate(tiny, {"A0": ["T0"], "A1": []}).objective == 10.0 - 2.0 - 5.0


def test_unknown_robot(tiny):
    ev = evaluate(tiny, {"A9": ["T0"]})
    (v,) = ev.violations
    assert v.kind == "unknown_robot" and v.robot == "A9" and "A9" in v.message
    assert ev.objective == 0.0


def test_unknown_task(tiny):
    ev = evaluate(tiny, {"A0": ["T0", "T42"]})
    (v,) = ev.violations
    assert v.kind == "unknown_task" and v.task == "T42" and v.message.startswith("routes.A0[1]")
    assert not ev.feasible


def test_task_twice_in_one_route_and_across_routes(tiny):
    ev = evaluate(tiny, {"A0": ["T0", "T0"]})
    assert [v.kind for v in ev.violations] == ["duplicate_task"]
    ev = evaluate(tiny, {"A0": ["T2"], "A1": ["T2"]})
    (v,) = ev.violations
    assert v.kind == "duplicate_task" and v.robot == "A1" and "already served by A0" in v.message


def test_capacity_exceeded_names_resource_and_excess(tiny):
    # A1 (capacity [2, 2]) with T0 + T1 (demand [4, 2]): r0 over by 2, r1 exactly full.
    sol = Solution.load(DATA / "tiny_solution_overfull.json")
    ev = evaluate(tiny, sol.routes)
    (v,) = ev.violations
    assert (v.kind, v.robot, v.resource, v.excess) == ("capacity", "A1", "r0", 2.0)
    assert "exceeded by 2" in v.message
    assert not fits(tiny, 1, [0, 1]) and fits(tiny, 1, [0]) and fits(tiny, 0, [0, 1, 2])


def test_capacity_on_several_resources(tiny):
    ev = evaluate(tiny, {"A1": ["T0", "T1", "T2", "T3"]})  # demand [5, 4] vs [2, 2]
    assert sorted((v.resource, v.excess) for v in ev.violations) == [("r0", 3.0), ("r1", 2.0)]


def test_every_violation_listed_at_once(tiny):
    # A1 gets T0 (already A0's), T1, T2: demand [5, 3] > [2, 2] on both resources.
    ev = evaluate(tiny, {"A0": ["T0", "T9"], "A1": ["T0", "T1", "T2"], "B": []})
    assert sorted(v.kind for v in ev.violations) == [
        "capacity",
        "capacity",
        "duplicate_task",
        "unknown_robot",
        "unknown_task",
    ]
    assert len(ev.to_dict()["violations"]) == 5


def test_distance_cost_scales_distance(tiny):
    ev = evaluate(tiny.replace(distance_cost=0.5), {"A0": ["T0", "T1"]})
    assert ev.distance == 10.0 and ev.distance_cost == 5.0 and ev.objective == 18.0 - 2.0 - 5.0


# ---------------------------------------------------------------- invariants
def _random_feasible_plan(inst: Instance, rng: np.random.Generator) -> list[list[int]]:
    routes: list[list[int]] = [[] for _ in range(inst.m)]
    for j in rng.permutation(inst.n):
        i = int(rng.integers(0, inst.m + 1))  # m = leave unserved
        if i < inst.m and fits(inst, i, routes[i] + [int(j)]):
            routes[i].append(int(j))
    return routes


cases = st.tuples(
    st.integers(0, 9),
    st.integers(1, 4),
    st.integers(1, 3),
    st.integers(0, 10_000),
    st.booleans(),
    st.sampled_from(["none", "nint"]),
)


def _case(n, m, k, seed, closed, rounding):
    inst = random_instance(n, m, k, seed, return_to_start=closed).replace(distance_rounding=rounding)
    return inst, np.random.default_rng(seed)


@settings(max_examples=80, deadline=None)
@given(cases)
def test_objective_is_reward_minus_costs(case):
    inst, rng = _case(*case)
    routes = _random_feasible_plan(inst, rng)
    ev = evaluate_indices(inst, routes)
    assert ev.feasible
    assert math.isclose(ev.objective, ev.reward - ev.activation_cost - ev.distance_cost, abs_tol=1e-9)
    assert math.isclose(ev.objective, objective(inst, routes), abs_tol=1e-9)
    served = [j for r in routes for j in r]
    assert math.isclose(ev.reward, inst.reward[served].sum(), abs_tol=1e-9)
    assert math.isclose(
        ev.activation_cost, sum(inst.activation_cost[i] for i, r in enumerate(routes) if r), abs_tol=1e-9
    )
    assert ev.tasks_served == len(served)


@settings(max_examples=60, deadline=None)
@given(cases)
def test_relabelling_robots_keeps_the_objective(case):
    inst, rng = _case(*case)
    routes = _random_feasible_plan(inst, rng)
    perm = rng.permutation(inst.m)  # new robot p is old robot perm[p]
    relabelled = inst.replace(
        robot_ids=tuple(inst.robot_ids[i] for i in perm),
        robot_pos=inst.robot_pos[perm],
        capacity=inst.capacity[perm],
        activation_cost=inst.activation_cost[perm],
        arrival_time=inst.arrival_time[perm],
    )
    new_routes = [routes[i] for i in perm]
    a, b = evaluate_indices(inst, routes), evaluate_indices(relabelled, new_routes)
    assert b.feasible and math.isclose(a.objective, b.objective, abs_tol=1e-9)
    # The id form is label-based: the same id plan scores the same on both instances.
    named = {inst.robot_ids[i]: [inst.task_ids[j] for j in r] for i, r in enumerate(routes)}
    assert math.isclose(evaluate(relabelled, named).objective, a.objective, abs_tol=1e-9)


@settings(max_examples=60, deadline=None)
@given(cases, st.integers(0, 1000))
def test_removing_a_task_keeps_feasibility(case, pick):
    inst, rng = _case(*case)
    routes = _random_feasible_plan(inst, rng)
    served = [(i, p) for i, r in enumerate(routes) for p in range(len(r))]
    if not served:
        return
    i, p = served[pick % len(served)]
    fewer = [list(r) for r in routes]
    removed = fewer[i].pop(p)
    ev = evaluate_indices(inst, fewer)
    assert ev.feasible and ev.tasks_served == len(served) - 1
    assert removed not in [j for r in fewer for j in r]


@settings(max_examples=60, deadline=None)
@given(cases)
def test_adding_a_robots_route_adds_its_value(case):
    inst, rng = _case(*case)
    routes = _random_feasible_plan(inst, rng)
    nonempty = [i for i, r in enumerate(routes) if r]
    if not nonempty:
        return
    i = nonempty[int(rng.integers(len(nonempty)))]
    without = [list(r) if q != i else [] for q, r in enumerate(routes)]
    full, part = evaluate_indices(inst, routes), evaluate_indices(inst, without)
    assert math.isclose(full.objective, part.objective + route_value(inst, i, routes[i]), abs_tol=1e-9)
    assert full.robots_used == part.robots_used + 1


@settings(max_examples=40, deadline=None)
@given(cases)
def test_closed_route_is_never_shorter(case):
    inst, rng = _case(*case)
    closed = inst.replace(return_to_start=True)
    opened = inst.replace(return_to_start=False)
    for i, r in enumerate(_random_feasible_plan(inst, rng)):
        extra = closed.robot_task_dist[i, r[-1]] if r else 0.0
        assert math.isclose(route_length(closed, i, r), route_length(opened, i, r) + extra, abs_tol=1e-9)
