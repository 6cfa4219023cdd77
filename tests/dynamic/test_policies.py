"""Policies: residual instance, rolling re-solve (with a stand-in solver and real ones), auction, registry."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from mrta_opt.budget import PROMISE
from mrta_opt.dynamic.policies import (
    AuctionPolicy,
    NearestPolicy,
    RollingResolve,
    cheapest_insertion_order,
    nearest_neighbour_order,
)
from mrta_opt.dynamic.replay import replay
from mrta_opt.dynamic.registry import make_policy
from mrta_opt.dynamic.residual import residual_instance
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import Simulator, simulate
from mrta_opt.errors import InputError
from mrta_opt.evaluator import fits
from mrta_opt.solvers import registry
from mrta_opt.solvers.base import SolveResult

from .conftest import scenario


@dataclass(frozen=True)
class _NoParams:
    pass


class NearestFirstSolver:
    """A stand-in static solver: each robot in turn takes fitting tasks nearest-first; records warm starts."""

    name: ClassVar[str] = "stand-in"
    description: ClassVar[str] = "test solver"
    params_type: ClassVar[type] = _NoParams
    warm_start: ClassVar[bool] = True

    def __init__(self):
        self.calls = []

    def supports(self, instance):
        return None

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        self.calls.append((instance, initial))
        left = set(range(instance.n))
        routes = []
        for i in range(instance.m):
            r = []
            for j in sorted(left, key=lambda j: (instance.robot_task_dist[i, j], j)):
                if fits(instance, i, r + [j]) and instance.reward[j] > instance.robot_task_dist[i, j]:
                    r.append(j)
            left -= set(r)
            routes.append(tuple(r))
        return SolveResult(routes=tuple(routes))


def test_residual_instance_from_a_snapshot():
    inst = scenario(
        [(0, 0, [5, 5], 3.0, 0.0), (9, 9, [4, 4], 2.0, 0.0)],
        [(1, 0, [2, 1], 8.0, 0.0), (5, 5, [1, 1], 6.0, 0.0), (7, 0, [1, 1], 6.0, 0.0)],
        k=2,
    )
    sim = Simulator(inst)
    sim.reset()
    snap = sim.step({"A0": ["T0"]})  # A0 finishes at (1, 0) with [3, 4] left
    res = residual_instance(snap)
    assert res.robot_ids == ("A0", "A1") and res.task_ids == ("T1", "T2")
    np.testing.assert_allclose(res.robot_pos, [[1, 0], [9, 9]])
    np.testing.assert_allclose(res.capacity, [[3, 4], [4, 4]])
    np.testing.assert_allclose(res.activation_cost, [0.0, 2.0])  # A0 has paid already
    assert res.is_static


def test_rolling_resolve_with_a_stand_in_solver_and_warm_start(make_instance):
    inst = staggered_arrivals(make_instance(20, 6, seed=3), interval=4.0, batch=(1, 2))
    solver = NearestFirstSolver()
    pol = RollingResolve(solver, time_limit=0.2)
    rec = simulate(inst, pol, seed=0)
    assert rec.policy == "rolling:stand-in" and rec.rounds == len(solver.calls) >= 2
    assert rec.tasks_completed > 0
    assert replay(inst, rec.events).return_ == pytest.approx(rec.return_)
    for res, initial in solver.calls:  # a warm start names only robots and tasks of that round
        if initial is not None:
            assert len(initial) == res.m and all(0 <= j < res.n for r in initial for j in r)


@pytest.mark.parametrize("name", ["greedy", "ortools", "pyvrp", "ga", "auction"])
def test_rolling_resolve_with_registered_solvers(make_instance, name):
    registry.get(name)  # built-ins with required dependencies: unavailable is a failure, not a skip
    inst = staggered_arrivals(make_instance(12, 4, seed=1), interval=3.0, batch=(2, 2))
    rec = simulate(inst, make_policy(f"rolling:{name}", time_limit=0.3), seed=0)
    assert rec.tasks_completed > 0 and rec.return_ > 0
    assert max(rec.latencies) <= PROMISE.allowed(0.3) + 0.5  # solver budget + residual/evaluation overhead
    assert replay(inst, rec.events).return_ == pytest.approx(rec.return_)


def test_auction_prefers_the_more_profitable_robot_and_pays_activation():
    # T0 near A1; A1 is standby with a big activation cost; A0 is farther but cheap
    inst = scenario([(0, 0, [5], 1.0, 0.0), (10, 0, [5], 50.0, 0.0)], [(9, 0, [1], 20.0, 0.0)])
    snap = Simulator(inst).reset()
    assert AuctionPolicy().allocate(snap) == {"A0": ["T0"]}  # 20 - 9 - 1 beats 20 - 1 - 50
    cheap = inst.replace(activation_cost=np.array([1.0, 0.5]))
    assert AuctionPolicy().allocate(Simulator(cheap).reset()) == {"A1": ["T0"]}
    # nobody profits: the auction leaves the task
    poor = inst.replace(reward=np.array([0.5]))
    assert AuctionPolicy().allocate(Simulator(poor).reset()) == {}


def test_auction_respects_remaining_capacity_and_beats_nearest(make_instance):
    inst = staggered_arrivals(make_instance(30, 8, seed=6), interval=6.0)
    snap = Simulator(inst).reset()
    alloc = AuctionPolicy().allocate(snap)
    for rid, tids in alloc.items():
        assert fits(inst, inst.robot_index(rid), [inst.task_index(t) for t in tids])
    a = simulate(inst, AuctionPolicy())
    n = simulate(inst, NearestPolicy())
    assert a.return_ > n.return_


def test_sequencers_order_every_task_once():
    inst = scenario([(0, 0, [9], 0.0, 0.0)], [(5, 0, [1], 1.0, 0.0), (1, 0, [1], 9.0, 0.0), (3, 0, [1], 5.0, 0.0)])
    snap = Simulator(inst).reset()
    r = snap.robots[0]
    assert nearest_neighbour_order(snap, r, snap.tasks) == ["T1", "T2", "T0"]
    assert cheapest_insertion_order(snap, r, snap.tasks) == ["T1", "T2", "T0"]


def test_policy_registry():
    assert isinstance(make_policy("auction"), AuctionPolicy)
    assert isinstance(make_policy("nearest"), NearestPolicy)
    for bad, msg in [
        ("rolling:", "needs a solver"),
        ("rolling:nope", "unknown solver"),
        ("nope", "unknown policy"),
        ("", "policy"),
    ]:
        with pytest.raises(InputError, match=msg):
            make_policy(bad)
    with pytest.raises(InputError, match="time_limit"):
        make_policy("auction", time_limit=0)


def test_built_in_policies_satisfy_the_protocol():
    from mrta_opt.dynamic.policies import Policy, StaticPlanPolicy

    for p in (AuctionPolicy(), NearestPolicy(), StaticPlanPolicy({}), RollingResolve(NearestFirstSolver())):
        assert isinstance(p, Policy)


def test_rolling_horizon_commit_replans_the_tail_with_a_warm_start(make_instance):
    inst = make_instance(12, 3, seed=2)
    solver = NearestFirstSolver()
    whole = simulate(inst, RollingResolve(NearestFirstSolver(), time_limit=0.2), seed=0)
    pol = RollingResolve(solver, time_limit=0.2, commit=1)
    rec = simulate(inst, pol, seed=0)
    assert pol.name == "rolling:stand-in:1"
    assert all(len(e["tasks"]) == 1 for e in rec.events if e["type"] == "assign")
    assert rec.rounds > whole.rounds and pol.warm_starts > 0
    assert any(initial is not None for _, initial in solver.calls)
    assert replay(inst, rec.events).return_ == pytest.approx(rec.return_)
    assert make_policy("rolling:greedy:2").commit == 2
    for bad in ("rolling:greedy:x", "rolling:greedy:0"):
        with pytest.raises(InputError):
            make_policy(bad)
