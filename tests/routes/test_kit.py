"""RouteKit's distances at scale: rows made on first use, equal bit for bit to the dense table
(the old kit held the whole (n + m + 1)² table as nested lists: 3 GB and most of a 2 s limit at
n = 10 000); the leg rule computed in blocks; the evaluator scoring a plan without the
instance's [n, n] table; and the fallback first plan."""

from __future__ import annotations

import time

import numpy as np
import pytest

from mrta_opt.evaluator import objective, route_length
from mrta_opt.generate import generate
from mrta_opt.instance import Instance
from mrta_opt.distance import legs, paired_legs
from mrta_opt.routes.first_plan import first_plan
from mrta_opt.routes.kit import DENSE_ENTRIES, LazyRows, RouteKit, node_distances
from mrta_opt.routes.validate import feasible


def _broadcast_legs(a, b, rounding="none"):
    """The old leg table: one broadcast [p, q, 2] temporary."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    return np.floor(d + 0.5) if rounding == "nint" else d


@pytest.mark.parametrize("rounding", ["none", "nint"])
def test_block_legs_equal_the_broadcast_table_bit_for_bit(rounding):
    rng = np.random.default_rng(0)
    for p, q, scale in ((1, 1, 1.0), (7, 3, 20.0), (1100, 30, 1000.0), (600, 700, 1e-3)):
        a, b = rng.uniform(-scale, scale, (p, 2)), rng.uniform(-scale, scale, (q, 2))
        assert np.array_equal(legs(a, b, rounding), _broadcast_legs(a, b, rounding))
        k = min(p, q)
        assert np.array_equal(paired_legs(a[:k], b[:k], rounding), np.diag(_broadcast_legs(a[:k], b[:k], rounding)))


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("rounding", ["none", "nint"])
@pytest.mark.parametrize("with_ends", [False, True])
def test_lazy_rows_equal_the_dense_table(closed, rounding, with_ends):
    inst = generate("uniform", n=37, m=5, k=3, seed=3).replace(return_to_start=closed, distance_rounding=rounding)
    ends = np.random.default_rng(0).uniform(0, 20, (5, 2)) if with_ends else None
    kit = RouteKit(inst, ends)  # small: the whole table
    lazy = LazyRows(inst, ends if closed else None)  # what a large instance's kit holds
    dense = node_distances(inst, ends if closed else None)
    assert np.array_equal(np.array([list(kit.dist[a]) for a in range(len(dense))]), dense)
    assert np.array_equal(np.array([list(lazy[a]) for a in range(len(dense))]), dense)
    old = np.zeros_like(dense)  # the old construction, from the instance's own tables
    n, m = inst.n, inst.m
    old[:n, :n], old[n : n + m, :n], old[:n, n : n + m] = (
        inst.task_task_dist,
        inst.robot_task_dist,
        inst.robot_task_dist.T,
    )
    assert np.array_equal(dense[: n + m + 1, : n + m + 1], old[: n + m + 1, : n + m + 1])


def test_kit_of_a_large_instance_builds_no_table():
    inst = generate("uniform", n=3000, m=30, k=3, seed=0)
    kit = RouteKit(inst)
    assert 3031**2 > DENSE_ENTRIES and isinstance(kit.dist, LazyRows)
    assert len(kit.dist) == 0  # old: 9 million floats in nested lists before the first step
    assert kit.dist[5][7] == legs(inst.task_pos[5], inst.task_pos[7])[0, 0]
    assert len(kit.dist) == 1
    with pytest.raises(IndexError):
        kit.dist[inst.n + inst.m + 1]


def test_scoring_a_plan_builds_no_task_table():
    inst = generate("uniform", n=300, m=5, k=3, seed=0)
    fresh = Instance.from_dict(inst.to_dict())
    rng = np.random.default_rng(2)
    routes = [rng.permutation(300)[:40].tolist()] + [[] for _ in range(4)]
    v = objective(fresh, routes)
    assert "task_task_dist" not in vars(fresh)  # old: an [n, n] table (800 MB at n = 10 000)
    assert inst.task_task_dist.shape == (300, 300)  # the table path: the same lengths bit for bit
    assert route_length(inst, 0, routes[0]) == route_length(fresh, 0, routes[0]) and objective(inst, routes) == v


def test_first_plan_is_feasible_positive_and_deterministic():
    inst = generate("uniform", n=400, m=10, k=3, seed=4)
    kit = RouteKit(inst)
    a, b = first_plan(kit), first_plan(RouteKit(inst))
    assert a == b and feasible(inst, a) and objective(inst, a) > 0
    assert all(kit.value(i, r) > 0 for i, r in enumerate(a) if r)


def test_first_plan_stops_at_the_deadline_with_a_feasible_plan():
    inst = generate("uniform", n=2000, m=40, k=3, seed=0)
    kit = RouteKit(inst)
    assert first_plan(kit, deadline=time.perf_counter()) == [[] for _ in range(40)]
    partial = first_plan(kit, deadline=time.perf_counter() + 0.05)
    assert feasible(inst, partial)


def test_first_plan_with_shared_depots_serves_many_robots():
    # every robot at one depot: each round still gives each robot a task (its next best)
    inst = generate("uniform", n=200, m=8, k=3, seed=1)
    inst = inst.replace(robot_pos=np.repeat(inst.robot_pos[:1], 8, axis=0))
    plan = first_plan(RouteKit(inst))
    assert feasible(inst, plan) and sum(1 for r in plan if r) >= 2


def test_polish_and_ordering_past_the_deadline_raise_and_leave_nothing_behind():
    from mrta_opt.routes.insertion import DeadlineReached, cheapest_order
    from mrta_opt.routes.polish import polish
    from mrta_opt.solvers.decoder import Decoder

    inst = generate("uniform", n=60, m=2, k=3, seed=0)
    kit = RouteKit(inst)
    d, s, e = kit.path(0)
    tasks = list(range(30))
    past = time.perf_counter() - 1.0
    with pytest.raises(DeadlineReached):
        cheapest_order(d, s, e, tasks, deadline=past)
    order = cheapest_order(d, s, e, tasks)
    with pytest.raises(DeadlineReached):
        polish(d, s, e, order, deadline=past)
    assert polish(d, s, e, order, deadline=time.perf_counter() + 3600) == polish(d, s, e, order)
    dec = Decoder(inst)
    with pytest.raises(DeadlineReached):
        dec.robot_route(0, tasks, deadline=past)
    assert dec._routes == {}  # a build cut short is not cached
    assert dec.robot_route(0, tasks) == Decoder(inst).robot_route(0, tasks)


def test_local_search_cut_by_the_deadline_returns_a_feasible_plan():
    from mrta_opt.routes.search.driver import LocalSearch

    inst = generate("uniform", n=2000, m=40, k=3, seed=0)
    kit = RouteKit(inst)
    start = first_plan(kit, deadline=time.perf_counter() + 0.2)
    t0 = time.perf_counter()
    out = LocalSearch(kit).run(start, deadline=t0 + 0.3)
    assert feasible(inst, out) and objective(inst, out) >= objective(inst, start) - 1e-9
