"""The LP relaxation bound is valid (>= the exact optimum) and usable at benchmark sizes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta_opt.evaluator import objective
from mrta_opt.solvers.bound import lp_relaxation, upper_bound
from mrta_opt.solvers.brute_force import BruteForceSolver
from tests.conftest import random_instance


def _optimum(inst) -> float:
    res = BruteForceSolver().solve(inst, time_limit=10, seed=0)
    return objective(inst, res.routes)


def _variant(seed: int, n: int, m: int, k: int, rts: bool, ident: bool, nint: bool):
    inst = random_instance(n, m, k=k, seed=seed, return_to_start=rts, identical_robots=ident)
    if nint:
        inst = inst.replace(distance_rounding="nint")
    return inst


def test_bound_at_least_optimum_seeded_loop():
    gaps = []
    for seed in range(48):
        inst = _variant(
            seed,
            n=3 + seed % 6,
            m=1 + seed % 4,
            k=1 + seed % 3,
            rts=seed % 2 == 1,
            ident=seed % 3 == 0,
            nint=seed % 4 >= 2,
        )
        opt = _optimum(inst)
        ub = upper_bound(inst)
        assert ub >= opt - 1e-9, (seed, ub, opt)
        gaps.append(ub - opt)
    # not a trivial bound: on some instances it is tight or close
    assert min(gaps) < 1.0


@settings(max_examples=15, deadline=None)
@given(
    n=st.integers(0, 7),
    m=st.integers(1, 3),
    k=st.integers(1, 3),
    seed=st.integers(0, 10**6),
    rts=st.booleans(),
    ident=st.booleans(),
    nint=st.booleans(),
    distance_cost=st.sampled_from([0.0, 0.5, 1.0, 3.0]),
)
def test_bound_valid_property(n, m, k, seed, rts, ident, nint, distance_cost):
    inst = _variant(seed, n, m, k, rts, ident, nint).replace(distance_cost=distance_cost)
    assert upper_bound(inst) >= _optimum(inst) - 1e-9


def test_bound_tight_without_distance_or_capacity_limits():
    # no travel cost, no activation cost and ample capacity: serve everything, LP is exact
    inst = random_instance(6, 2, seed=1)
    inst = inst.replace(distance_cost=0.0, activation_cost=np.zeros(2), capacity=np.full((2, 3), 100.0))
    assert upper_bound(inst) == pytest.approx(inst.reward.sum(), rel=1e-6)


def test_bound_empty_and_details():
    assert upper_bound(random_instance(0, 2, seed=0)) == 0.0
    inst = random_instance(20, 4, seed=3)
    rel = lp_relaxation(inst)
    assert rel.y.shape == (4, 20) and rel.u.shape == (4,)
    assert np.all(rel.y.sum(0) <= 1 + 1e-6)
    assert rel.value >= 0


def test_bound_large_instance_is_finite_and_above_a_feasible_plan():
    inst = random_instance(100, 20, seed=7)
    ub = upper_bound(inst)
    # a simple feasible plan: every robot takes the single best task it can carry, distinct tasks
    taken, routes = set(), []
    for i in range(inst.m):
        vals = inst.reward - inst.activation_cost[i] - inst.distance_cost * inst.robot_task_dist[i]
        fits = np.all(inst.demand <= inst.capacity[i], axis=1)
        order = [j for j in np.argsort(-vals) if fits[j] and j not in taken and vals[j] > 0]
        routes.append(order[:1])
        taken.update(order[:1])
    assert np.isfinite(ub) and ub >= objective(inst, routes)
