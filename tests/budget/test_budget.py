"""The budget objects (mrta_opt/budget): validation once, with the field named; iteration
budgets counted exactly; the clock budget's shares and rules as arithmetic on its start and
limit (no wall-clock durations are asserted: only a deadline in the past is expired)."""

from __future__ import annotations

import math
import time

import pytest

from mrta_opt.budget import (
    HARD_STOP,
    KILL,
    LEASE,
    ORTOOLS_HEADROOM,
    PROMISE,
    PYVRP_HEADROOM,
    Headroom,
    MaxIterations,
    MaxRuntime,
    MultipleCriteria,
    NoImprovement,
    Overrun,
)
from mrta_opt.errors import InputError
from tests.conftest import random_instance


@pytest.mark.parametrize("bad", [0, -1.0, math.inf, math.nan, 1e308, True, "3", None])
def test_runtime_refuses_a_bad_limit_naming_the_field(bad):
    with pytest.raises(InputError, match="time_limit"):
        MaxRuntime(bad)
    with pytest.raises(InputError, match="params.budget"):
        MaxRuntime(bad, where="params.budget")


def test_an_empty_budget_only_when_asked():
    empty = MaxRuntime(0, empty_ok=True)
    assert empty.time_limit == 0.0 and empty.expired() and empty.remaining() == 0.0
    with pytest.raises(InputError, match="colgen_budget_s"):
        MaxRuntime(-1, where="colgen_budget_s", empty_ok=True)


def test_deadline_and_shares_are_counted_from_the_start():
    b = MaxRuntime(10.0, start=100.0)
    assert b.deadline == 110.0
    assert b.at(0.5) == 105.0 and b.at(0.0) == 100.0
    assert b.share(0.25) == 2.5
    hard = b.hard_stop(HARD_STOP)
    assert hard.start == 100.0 and hard.deadline == 100.0 + (1.05 * 10.0 + 0.25)
    kept = b.kept_back(Headroom(0.1, 0.5))
    assert kept.start == 100.0 and kept.time_limit == pytest.approx(8.5) and kept.deadline == pytest.approx(108.5)


def test_a_deadline_in_the_past_is_expired():
    past = MaxRuntime(1.0, start=time.perf_counter() - 10.0)
    assert past.expired() and past() is True
    assert past.remaining() == 0.0
    assert past.elapsed() >= 10.0
    # a share of a spent budget is spent too, never past the parent's deadline
    assert past.child(0.5).deadline <= past.deadline and past.child(0.5).expired()
    assert past.rest(0.25).expired() and past.rest(0.25).deadline <= past.deadline


def test_a_far_deadline_is_not_expired_and_its_child_is_a_share():
    far = MaxRuntime(86_400.0)
    assert not far.expired() and far() is False and far.remaining() > 0
    child = far.child(0.5)
    assert child.time_limit == 43_200.0 and child.deadline <= far.deadline
    assert child.start >= far.start
    rest = far.rest(0.25)
    assert rest.start == far.start and far.start < rest.deadline < far.deadline


def test_max_iterations_lets_exactly_that_many_calls_go_on():
    stop = MaxIterations(3)
    assert [stop() for _ in range(5)] == [False, False, False, True, True]
    assert stop.done == 3
    assert MaxIterations(0)() is True
    with pytest.raises(InputError, match="params.generations"):
        MaxIterations(-1, where="params.generations")
    with pytest.raises(InputError, match="max_iterations"):
        MaxIterations(2.5)


def test_no_improvement_counts_calls_since_the_last_better_value():
    stop = NoImprovement(2)
    assert [stop(v) for v in (10, 9, 9, 8, 8, 8)] == [False, False, False, False, False, True]
    with pytest.raises(InputError, match="no_improvement"):
        NoImprovement(0)


def test_multiple_criteria_stops_at_the_first_and_counts_in_every_one():
    iters = MaxIterations(2)
    never = MaxRuntime(86_400.0)
    stop = MultipleCriteria([never, iters])
    assert [stop() for _ in range(3)] == [False, False, True]
    # every criterion sees every call, even after an earlier one said stop
    spent = MaxRuntime(1.0, start=time.perf_counter() - 5.0)
    counted = MaxIterations(10)
    both = MultipleCriteria([spent, counted])
    assert both() and both() and counted.calls == 2
    with pytest.raises(InputError, match="criteria"):
        MultipleCriteria([])


def test_the_overrun_rules_are_named_once():
    assert PROMISE == Overrun(1.1, 0.5) and PROMISE.allowed(10.0) == pytest.approx(11.5)
    assert PROMISE.exceeded(11.6, 10.0) and not PROMISE.exceeded(11.4, 10.0)
    assert PROMISE.text() == "1.1 × limit + 0.5 s"
    # the hard stop lies inside the promise; the executors' kill and the claim lease beyond it
    for limit in (0.1, 1.0, 10.0, 3600.0):
        assert HARD_STOP.allowed(limit) < PROMISE.allowed(limit) < KILL.allowed(limit) < LEASE.allowed(limit)
        assert ORTOOLS_HEADROOM.usable(limit) < limit and PYVRP_HEADROOM.usable(limit) < limit


@pytest.mark.parametrize("name", ["greedy", "auction", "ga", "pso", "cbba", "ortools", "pyvrp", "milp", "cpsat"])
def test_a_solver_called_directly_refuses_a_bad_limit(name):
    from mrta_opt.solvers import registry

    inst = random_instance(4, 2, seed=0)
    with pytest.raises(InputError, match="time_limit"):
        registry.get(name).solve(inst, time_limit=0.0, seed=0)


def test_the_pyvrp_iteration_budget_is_what_pyvrp_runs():
    from mrta_opt.solvers import registry

    inst = random_instance(8, 2, seed=1)
    res = registry.get("pyvrp").solve(inst, time_limit=600.0, seed=0, params={"max_iterations": 37})
    assert res.info["iterations"] == 37 and "stopped" not in res.info


def test_fallback_plan_takes_the_budget_or_the_first_form():
    from mrta_opt.routes.kit import RouteKit
    from mrta_opt.solvers.base import Trace
    from mrta_opt.solvers.deadline import fallback_plan

    inst = random_instance(10, 3, seed=2)
    kit = RouteKit(inst)
    new = fallback_plan(kit, MaxRuntime(600.0))
    old = fallback_plan(kit, Trace(inst), 600.0)  # a plugin written before the budget
    assert new == old and any(new)
    # a spent budget gives the plan first_plan makes by its deadline: still a list per robot
    assert len(fallback_plan(kit, MaxRuntime(1.0, start=time.perf_counter() - 5.0))) == inst.m
