"""The shared allocation decoder: always feasible, scores what the evaluator scores."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.instance import Instance
from mrta_opt.solvers.decoder import Decoder
from mrta_opt.routes.insertion import _cheapest_order_small
from mrta_opt.routes.kit import RouteKit


def line_instance(task_x, reward, demand, capacity, act=0.0, return_to_start=False) -> Instance:
    """One robot at x = 0 and tasks on the x axis (hand-checkable distances)."""
    n = len(task_x)
    return Instance(
        name="line",
        resources=("r",),
        width=100.0,
        height=10.0,
        robot_ids=("A0",),
        robot_pos=np.array([[0.0, 0.0]]),
        capacity=np.array([[capacity]], dtype=float),
        activation_cost=np.array([act]),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=np.array([[x, 0.0] for x in task_x]),
        demand=np.array(demand, dtype=float).reshape(n, 1),
        reward=np.array(reward, dtype=float),
        return_to_start=return_to_start,
    )


@st.composite
def instance_and_allocation(draw):
    from tests.conftest import random_instance

    n = draw(st.integers(1, 14))
    m = draw(st.integers(1, 4))
    inst = random_instance(
        n, m, k=draw(st.integers(1, 3)), seed=draw(st.integers(0, 10_000)), return_to_start=draw(st.booleans())
    )
    alloc = np.array(draw(st.lists(st.integers(0, m), min_size=n, max_size=n)))
    return inst, alloc


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instance_and_allocation())
def test_decoded_plan_is_feasible_and_scored_like_the_evaluator(case):
    inst, alloc = case
    dec = Decoder(inst)
    routes = dec.decode(alloc)
    ev = evaluate_indices(inst, routes)
    assert ev.feasible, ev.violations
    assert dec.fitness(alloc) == pytest.approx(ev.objective, abs=1e-6)
    for i, r in enumerate(routes):
        # a robot only keeps tasks it was given, and only routes worth more than nothing
        assert all(alloc[j] == i + 1 for j in r)
        if r:
            assert objective(inst, [() if x != i else r for x in range(inst.m)]) > 0


def test_capacity_repair_drops_the_worst_value_per_resource_first():
    # capacity 2, three unit-demand tasks at the same spot: the cheapest reward goes.
    inst = line_instance([5, 5, 5], reward=[10, 6, 8], demand=[1, 1, 1], capacity=2)
    routes = Decoder(inst).decode(np.array([1, 1, 1]))
    assert sorted(routes[0]) == [0, 2]


def test_capacity_repair_prefers_dropping_a_hungry_task():
    # task 0 uses all capacity for reward 12; tasks 1 and 2 use half each for 8 each.
    inst = line_instance([5, 5, 5], reward=[12, 8, 8], demand=[2, 1, 1], capacity=2)
    routes = Decoder(inst).decode(np.array([1, 1, 1]))
    assert sorted(routes[0]) == [1, 2]


def test_prune_and_route_drop():
    # task 1 is far: its reward is below its detour, so it is pruned; an activation cost
    # above the whole route's value empties the robot.
    inst = line_instance([1, 40], reward=[10, 5], demand=[0, 0], capacity=1)
    assert Decoder(inst).decode(np.array([1, 1])) == [[0]]
    inst = inst.replace(activation_cost=np.array([20.0]))
    assert Decoder(inst).decode(np.array([1, 1])) == [[]]
    assert Decoder(inst).fitness(np.array([1, 1])) == 0.0


def test_route_is_ordered_along_the_line():
    inst = line_instance([3, 1, 4, 2], reward=[10] * 4, demand=[0] * 4, capacity=1)
    assert Decoder(inst).decode(np.array([1, 1, 1, 1])) == [[1, 3, 0, 2]]


def test_unallocated_genes_and_encode_roundtrip(make_instance):
    inst = make_instance(12, 3, seed=4)
    dec = Decoder(inst)
    assert dec.decode(np.zeros(12, dtype=int)) == [[], [], []]
    routes = dec.decode(np.random.default_rng(0).integers(0, 4, size=12))
    again = dec.decode(dec.encode(routes))
    assert objective(inst, again) >= objective(inst, routes) - 1e-9


def test_fitness_cache_is_consistent(make_instance):
    inst = make_instance(20, 4, seed=2)
    dec = Decoder(inst)
    pop = np.random.default_rng(1).integers(0, 5, size=(30, 20))
    first = dec.fitness_many(pop)
    builds = dec.route_builds
    assert np.array_equal(first, dec.fitness_many(pop))
    assert dec.route_builds == builds  # all hits the second time
    fresh = Decoder(inst)
    assert np.allclose(first, [objective(inst, fresh.decode(a)) for a in pop])


def test_bad_allocation_shape_is_refused(make_instance):
    with pytest.raises(ValueError):
        Decoder(make_instance(5, 2)).decode(np.zeros(4, dtype=int))


@pytest.mark.parametrize("closed", [False, True])
def test_incremental_and_plain_cheapest_insertion_agree(make_instance, closed):
    inst = make_instance(40, 2, seed=3, return_to_start=closed)
    kit = RouteKit(inst)
    tasks = list(range(0, 40, 1))
    plain = _cheapest_order_small(kit.dist, kit.start(1), kit.end(1), sorted(tasks))
    assert kit.cheapest_insertion(1, tasks) == plain  # 40 > SMALL_INSERTION: incremental path
