"""The time-aware episode bound (``colgen-timed``): above every policy's return, below the
static relaxation's bound, and it cuts where time provably binds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrta_opt.dynamic.bound import static_bound, static_relaxation, time_aware_bound, upper_bound
from mrta_opt.dynamic.policies import AuctionPolicy, NearestPolicy, RollingResolve, StaticPlanPolicy
from mrta_opt.dynamic.scenario import staggered_arrivals
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.cg import ColgenParams, colgen_bound
from mrta_opt.solvers.colgen.timing import Timing, active_time
from tests.conftest import random_instance

TOL = 1e-6


def _scenario(seed: int, n: int = 10, m: int = 4, horizon: float = 30.0, limit: int | None = 2) -> Instance:
    return staggered_arrivals(
        random_instance(n, m, seed=seed),
        interval=12.0,
        batch=(1, 2),
        seed=seed,
        max_active_robots=limit,
        horizon=horizon,
    )


def _plans(n: int, m: int):
    """Every plan: each task to one robot or none, each robot's tasks in every order."""
    for owner in itertools.product(range(-1, m), repeat=n):
        groups = [[j for j in range(n) if owner[j] == i] for i in range(m)]
        yield from itertools.product(*(itertools.permutations(g) for g in groups))


def _best_plan_episode(inst: Instance) -> float:
    best = 0.0
    for plan in _plans(inst.n, inst.m):
        routes = {inst.robot_ids[i]: [inst.task_ids[j] for j in r] for i, r in enumerate(plan) if r}
        best = max(best, simulate(inst, StaticPlanPolicy(routes, leave=True)).return_)
    return best


@pytest.mark.parametrize("seed", range(4))
def test_timed_bound_is_above_every_policy_and_below_the_static_bound(seed):
    inst = _scenario(seed)
    timed = colgen_bound(inst, time_limit=60, timed=True)
    static = colgen_bound(static_relaxation(inst), time_limit=60)
    assert timed.converged and static.converged
    assert timed.value <= static.value + TOL
    policies = [
        AuctionPolicy(),
        NearestPolicy(),
        RollingResolve("greedy"),
        RollingResolve("pyvrp", params={"max_iterations": 200}),
        RollingResolve("milp", time_limit=30),
    ]
    for pol in policies:
        assert simulate(inst, pol).return_ <= timed.value + TOL, pol.name
    b = upper_bound(inst, time_limit=30)
    assert b.value <= static_bound(inst, time_limit=30).value + TOL
    assert b.value <= timed.value + TOL  # the smallest valid one


@pytest.mark.parametrize("seed", range(3))
def test_timed_bound_is_above_the_best_plan_following_episode(seed):
    # tiny and tight (one robot active at a time, short horizon): every plan is tried as a policy
    inst = _scenario(seed, n=4, m=3, horizon=18.0, limit=1)
    best = _best_plan_episode(inst)
    timed = colgen_bound(inst, time_limit=60, timed=True)
    assert timed.converged
    assert best <= timed.value + TOL
    assert timed.value <= colgen_bound(static_relaxation(inst), time_limit=60).value + TOL


def _line(robot_x, arrival, task_x, reward, *, horizon, limit=None, activation=1.0):
    m, n = len(robot_x), len(task_x)
    return Instance(
        name="line",
        resources=("r",),
        width=100.0,
        height=1.0,
        robot_ids=tuple(f"A{i}" for i in range(m)),
        robot_pos=np.array([[x, 0.0] for x in robot_x]),
        capacity=np.full((m, 1), 10.0),
        activation_cost=np.full(m, activation),
        task_ids=tuple(f"T{j}" for j in range(n)),
        task_pos=np.array([[x, 0.0] for x in task_x]),
        demand=np.ones((n, 1)),
        reward=np.asarray(reward, float),
        arrival_time=np.asarray(arrival, float),
        horizon=horizon,
        max_active_robots=limit,
    )


def test_a_late_robot_cannot_reach_a_far_task():
    # one robot at x = 0 arriving at t = 95, horizon 100: the task at x = 3 is reachable, the one
    # at x = 40 (worth 60 - 40 = 20 net) is not; the static relaxation serves both
    inst = _line([0.0], [95.0], [3.0, 40.0], [10.0, 60.0], horizon=100.0)
    reachable = 10.0 - 3.0 - 1.0
    static = static_bound(inst, time_limit=30)
    assert static.value >= 70.0 - 40.0 - 1.0 - 1e-6  # 0 -> 3 -> 40: both tasks
    b = upper_bound(inst, time_limit=30)
    assert b.kind == "colgen-timed"
    assert b.value == pytest.approx(reachable, abs=1e-6)
    assert simulate(inst, StaticPlanPolicy({"A0": ["T0"]})).return_ == pytest.approx(reachable)  # reached
    assert simulate(inst, NearestPolicy()).return_ < reachable  # the far task is paid for, never served


def test_the_active_time_row_cuts_when_one_robot_at_a_time_is_allowed():
    # two robots at x = 50, both at t = 0, one active at a time, horizon 10: each task (x = 42,
    # x = 58) takes 8 time units, so only one can be served; the LP can afford 10 / 16 of both
    inst = _line([50.0, 50.0], [0.0, 0.0], [42.0, 58.0], [20.0, 20.0], horizon=10.0, limit=1)
    v = 20.0 - 8.0 - 1.0
    assert Timing.of(inst).active_cap == pytest.approx(10.0)
    timed = colgen_bound(inst, time_limit=30, timed=True)
    assert timed.value <= 10.0 / 8.0 * v + 1e-6 < 2 * v
    assert simulate(inst, AuctionPolicy()).return_ <= timed.value + TOL
    assert colgen_bound(static_relaxation(inst), time_limit=30).value == pytest.approx(2 * v)


def test_release_times_delay_the_route():
    # a task released at t = 8 at distance 4, horizon 10: reachable (8 + 4 = 12 > 10? no: the
    # robot departs at the release, completing at 12): not reachable
    inst = _line([0.0], [0.0], [4.0], [10.0], horizon=10.0)
    inst = inst.replace(release_time=np.array([8.0]))
    assert colgen_bound(inst, time_limit=30, timed=True).value == pytest.approx(0.0)
    assert colgen_bound(inst.replace(release_time=np.array([6.0])), time_limit=30, timed=True).value == pytest.approx(
        10.0 - 4.0 - 1.0
    )


def test_active_time_integral():
    assert active_time(np.array([0.0, 0.0, 5.0]), 2, 10.0) == pytest.approx(20.0)
    assert active_time(np.array([0.0, 4.0, 6.0]), 5, 10.0) == pytest.approx(10 + 6 + 4)
    assert active_time(np.array([12.0]), 1, 10.0) == 0.0


def test_no_horizon_means_no_time_aware_bound():
    inst = _scenario(0, horizon=None)
    assert Timing.of(inst) is None and time_aware_bound(inst) is None
    assert colgen_bound(inst, time_limit=30, timed=True).value == pytest.approx(colgen_bound(inst, time_limit=30).value)


@pytest.mark.parametrize("seed", range(3))
def test_timed_pricing_is_the_same_with_numba(seed):
    inst = _scenario(seed, n=12)
    vals = [colgen_bound(inst, time_limit=120, timed=True, params=ColgenParams(pricing=b)) for b in ("numpy", "numba")]
    assert (vals[0].value, vals[0].columns, vals[0].rounds) == (vals[1].value, vals[1].columns, vals[1].rounds)


def test_a_plan_policy_that_leaves_frees_the_active_slot():
    # one robot active at a time: without leaving, the first robot (a task still fits it) holds
    # the slot and the second never deploys; T2 fits nobody (it is what a robot leaves by)
    inst = _line([50.0, 50.0], [0.0, 0.0], [42.0, 58.0, 50.0], [20.0, 20.0, 5.0], horizon=40.0, limit=1)
    inst = inst.replace(demand=np.array([[1.0], [1.0], [20.0]]))
    routes = {"A0": ["T0"], "A1": ["T1"]}
    stay = simulate(inst, StaticPlanPolicy(routes))
    assert stay.tasks_completed == 1 and stay.robots_deployed == 1
    leave = simulate(inst, StaticPlanPolicy(routes, leave=True))
    assert leave.tasks_completed == 2 and leave.robots_deployed == 2
    assert leave.return_ == pytest.approx(2 * (20.0 - 8.0 - 1.0))
    assert leave.return_ <= colgen_bound(inst, time_limit=30, timed=True).value + TOL
