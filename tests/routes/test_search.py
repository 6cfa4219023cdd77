"""The shared local search: never worse, always feasible, escapes the activation-cost trap."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.decoder import Decoder
from mrta_opt.routes.kit import RouteKit
from mrta_opt.routes.search.driver import LocalSearch, improve
from mrta_opt.routes.search.state import LocalSearchParams
from tests.solvers.instances import cluster_instance


def test_open_robot_move_escapes_the_activation_trap():
    inst = cluster_instance()
    kit = RouteKit(inst)
    start = [[0, 1], []]
    stalled = LocalSearch(kit, LocalSearchParams(open_robot=False)).run(start)
    assert objective(inst, stalled) == objective(inst, start)  # single-task moves cannot help
    opened = LocalSearch(kit).run(start)
    assert sorted(opened[1]) == [2, 3, 4]
    assert objective(inst, opened) > objective(inst, start) + 0.5
    assert evaluate_indices(inst, opened).feasible


def test_close_route_move_empties_a_route_that_single_moves_cannot():
    # A1 serves two tasks just above A0's two; moving either alone saves A1 no distance, so no
    # single relocation pays, but moving both saves A1's activation and path.
    inst = Instance(
        name="merge",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0", "A1"),
        robot_pos=np.array([[0.0, 0.0], [0.0, 1.0]]),
        capacity=np.array([[5.0], [5.0]]),
        activation_cost=np.array([4.0, 4.0]),
        task_ids=("T0", "T1", "U0", "U1"),
        task_pos=np.array([[3.0, 0.0], [4.0, 0.0], [3.0, 1.0], [4.0, 1.0]]),
        demand=np.ones((4, 1)),
        reward=np.full(4, 10.0),
    )
    kit = RouteKit(inst)
    start = [[0, 1], [2, 3]]
    stalled = LocalSearch(kit, LocalSearchParams(close_route=False)).run(start)
    assert objective(inst, stalled) == objective(inst, start)
    out = improve(kit, start)
    assert sorted(len(r) for r in out) == [0, 4]  # either robot may take all four
    assert objective(inst, out) > objective(inst, start) + 1.0


@st.composite
def instance_and_routes(draw):
    from tests.conftest import random_instance

    n = draw(st.integers(1, 14))
    m = draw(st.integers(1, 4))
    inst = random_instance(
        n, m, k=draw(st.integers(1, 3)), seed=draw(st.integers(0, 10_000)), return_to_start=draw(st.booleans())
    )
    alloc = np.array(draw(st.lists(st.integers(0, m), min_size=n, max_size=n)))
    # an unpolished, feasible start: decoder without 2-opt/or-opt and without pruning
    routes = Decoder(inst, polish=False, prune=False).decode(alloc)
    return inst, routes


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instance_and_routes())
def test_local_search_never_worsens_and_stays_feasible(case):
    inst, routes = case
    out = improve(RouteKit(inst), routes)
    assert evaluate_indices(inst, out).feasible
    assert objective(inst, out) >= objective(inst, routes) - 1e-9


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(2, 12), st.booleans())
def test_polish_route_never_lengthens_and_keeps_the_tasks(seed, n, closed):
    from tests.conftest import random_instance

    inst = random_instance(n, 1, seed=seed, return_to_start=closed)
    kit = RouteKit(inst)
    route = list(np.random.default_rng(seed).permutation(n))
    out = kit.polish(0, route)
    assert sorted(out) == sorted(route)
    assert kit.length(0, out) <= kit.length(0, route) + 1e-9


def test_polish_uncrosses_a_route():
    inst = Instance(
        name="cross",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[9.0]]),
        activation_cost=np.array([0.0]),
        task_ids=("a", "b", "c", "d"),
        task_pos=np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]]),
        demand=np.zeros((4, 1)),
        reward=np.full(4, 10.0),
    )
    kit = RouteKit(inst)
    assert kit.polish(0, [0, 2, 1, 3]) == [0, 1, 2, 3]


def test_local_search_reaches_a_local_optimum_and_respects_a_deadline(make_instance):
    inst = make_instance(40, 6, seed=7)
    kit = RouteKit(inst)
    empty = [[] for _ in range(6)]
    out = improve(kit, empty)
    assert objective(inst, out) > 0
    assert improve(kit, out) == out  # a local optimum is a fixed point
    t0 = time.perf_counter()
    late = improve(kit, empty, deadline=time.perf_counter() - 1.0)
    assert time.perf_counter() - t0 < 1.0
    assert evaluate_indices(inst, late).feasible
    assert objective(inst, late) >= 0.0


def test_reselect_trades_one_big_task_for_two_small_ones():
    # A0 (capacity 2) serves X (demand 2, reward 10); Y and Z (demand 1, reward 8 each) sit
    # next to it unserved. No single add, swap or relocation pays; re-choosing the route does.
    inst = Instance(
        name="knapsack",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[2.0]]),
        activation_cost=np.array([1.0]),
        task_ids=("X", "Y", "Z"),
        task_pos=np.array([[1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]),
        demand=np.array([[2.0], [1.0], [1.0]]),
        reward=np.array([10.0, 8.0, 8.0]),
    )
    kit = RouteKit(inst)
    start = [[0]]
    stalled = LocalSearch(kit, LocalSearchParams(reselect=False)).run(start)
    assert stalled == start
    out = improve(kit, start)
    assert sorted(out[0]) == [1, 2]
    assert evaluate_indices(inst, out).feasible


def test_eject_moves_a_task_into_a_full_route_and_rehomes_the_ejected_one():
    # A0 (capacity 1) serves T1 (value 6); unserved T2 would give A0 only 4 (swap: -2); A1
    # could take T1 for +5 but A0 would lose 6 (relocate: -1). Ejecting T1 for T2 and
    # re-homing T1 on A1 gains 4 - 6 + 5 = 3.
    inst = Instance(
        name="eject",
        resources=("r",),
        width=10.0,
        height=10.0,
        robot_ids=("A0", "A1"),
        robot_pos=np.array([[0.0, 0.0], [5.0, 0.0]]),
        capacity=np.array([[1.0], [2.0]]),
        activation_cost=np.array([1.0, 1.0]),
        task_ids=("T1", "T2", "T3"),
        task_pos=np.array([[2.0, 0.0], [0.0, 1.0], [6.0, 0.0]]),
        demand=np.ones((3, 1)),
        reward=np.array([9.0, 6.0, 5.0]),
    )
    kit = RouteKit(inst)
    start = [[0], [2]]
    stalled = LocalSearch(kit, LocalSearchParams(eject=False)).run(start)
    assert stalled == start
    out = improve(kit, start)
    assert out[0] == [1] and sorted(out[1]) == [0, 2]
    assert objective(inst, out) == pytest.approx(objective(inst, start) + 3.0)


def test_infeasible_start_is_refused():
    kit = RouteKit(cluster_instance())
    with pytest.raises(ValueError):
        improve(kit, [[0, 1], [1]])  # task 1 twice
