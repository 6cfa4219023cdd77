"""The contract every registered solver keeps (built-ins and plugins alike).

For each name in the registry, on tiny (n <= 8) and small (n <= 16) random instances:
the contract's declarations are there (``deterministic``, a frozen ``params_type``,
``supports(instance, params)``) and the params reach the size gate; the plan is feasible by the
evaluator; the same seed gives the same routes (unless the solver declares ``deterministic =
False``); the time limit is honoured (runtime <= limit * 1.1 + 0.5 s);
nothing beats the optimum computed here by plain enumeration, and a claimed optimum or bound is
consistent with it; the anytime trace is non-decreasing and ends at the reported objective.

A solver is skipped only when the registry says it is unavailable here, with its reason.
Runs are shared between the tests through a module-level cache to keep the file fast.
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools
import time

import pytest

from mrta_opt.budget import PROMISE
from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.solvers import registry
from mrta_opt.solvers.base import Unsupported, make_params, refusal
from mrta_opt.solvers.run import solve

LIMIT = 0.5
SLACK = PROMISE.allowed  # the contract's 1.1 x limit + 0.5 s (mrta_opt/budget/overrun.py)
#: Short settings for the repeated (determinism) runs; default params run on the tiny cases.
SHORT = {"ga": {"generations": 30}, "pso": {"iterations": 30}}
#: Budgets under which solvers that are not reproducible under a wall clock must be.
DETERMINISTIC_BUDGET = {
    "ortools": {"solution_limit": 100},
    "cpsat": {"deterministic_time": 0.3},
    "pyvrp": {"max_iterations": 200},
    "three-layer+ls": {},  # its local search ends at a local optimum within 30 s
    "bnp": {},
}  # proves these optima well within 30 s, then stops
TINY = {"tiny-open": dict(n=6, m=2, seed=1), "tiny-closed": dict(n=7, m=2, seed=2, return_to_start=True)}
SMALL = {"small-open": dict(n=12, m=3, seed=3), "small-closed": dict(n=16, m=4, seed=4, return_to_start=True)}
MEDIUM = dict(n=40, m=6, seed=5)
NAMES = registry.names()

_runs: dict[tuple, tuple] = {}


def _solver(name: str):
    try:
        return registry.get(name)
    except InputError as exc:  # the registry's "not available here: ..." (an ImportError)
        if name in registry.BUILTIN:  # their dependencies are required ones: a broken import is a failure
            raise
        pytest.skip(f"{name} unavailable: {exc}")


def _run(name: str, instance, key: str, *, params=None, limit: float = LIMIT, seed: int = 0):
    """(Solution, SolveResult, wall seconds), cached per (solver, case, variant)."""
    cache_key = (name, instance.name, key, seed, limit)
    if cache_key not in _runs:
        s = _solver(name)
        reason = refusal(s, instance, make_params(s.params_type, params))
        if reason is not None:
            pytest.skip(f"{name} does not support {instance.name}: {reason}")
        t0 = time.perf_counter()
        sol, res = solve(s, instance, time_limit=limit, seed=seed, params=params)
        _runs[cache_key] = (sol, res, time.perf_counter() - t0)
    return _runs[cache_key]


def _check_common(instance, sol, res, wall, limit):
    ev = evaluate_indices(instance, res.routes)
    assert ev.feasible, ev.violations
    assert sol.feasible
    assert wall <= SLACK(limit), f"took {wall:.2f}s for a {limit}s limit"
    trace = list(res.trace)
    times = [t for t, _ in trace]
    values = [v for _, v in trace]
    assert times == sorted(times), "trace times go backwards"
    assert all(b >= a - 1e-9 for a, b in zip(values, values[1:])), "trace objective decreases"
    if trace:
        assert values[-1] == pytest.approx(sol.objective, abs=1e-6)


def _optimum(instance) -> float:
    """Eq. 4 optimum by enumeration: best order of every capacity-feasible subset per robot,
    then the best assignment of tasks to robots (or none)."""
    from mrta_opt.evaluator import fits, route_value

    n, m = instance.n, instance.m
    best_sub: list[dict[frozenset, float]] = []
    for i in range(m):
        table = {frozenset(): 0.0}
        for size in range(1, n + 1):
            for sub in itertools.combinations(range(n), size):
                if fits(instance, i, sub):
                    table[frozenset(sub)] = max(
                        0.0, max(route_value(instance, i, p) for p in itertools.permutations(sub))
                    )
        best_sub.append(table)
    best = 0.0
    for assign in itertools.product(range(m + 1), repeat=n):
        total = 0.0
        for i in range(m):
            s = frozenset(j for j in range(n) if assign[j] == i + 1)
            v = best_sub[i].get(s)
            if v is None:
                break
            total += v
        else:
            best = max(best, total)
    return best


_optima: dict[str, float] = {}


@pytest.mark.parametrize("case", [*TINY, *SMALL])
@pytest.mark.parametrize("name", NAMES)
def test_feasible_timely_traced_and_deterministic(make_instance, name, case):
    inst = make_instance(**{**TINY, **SMALL}[case])
    params = SHORT.get(name)
    first = _run(name, inst, "short", params=params)
    _check_common(inst, *first, LIMIT)
    cls = type(_solver(name))
    if not cls.deterministic:
        if name not in DETERMINISTIC_BUDGET:
            pytest.skip(
                f"{name} declares deterministic = False and has no deterministic budget: "
                "feasibility and timing checked only"
            )
        # reproducible only under its deterministic budget (the wall-clock cap must not bind)
        params, limit = DETERMINISTIC_BUDGET[name], 30.0
        first = _run(name, inst, "budget", params=params, limit=limit)
        _check_common(inst, *first, limit)
    else:
        limit = LIMIT
    second = _run(name, inst, "again", params=params, limit=limit)
    _check_common(inst, *second, limit)
    if cls.deterministic and max(first[2], second[2]) >= 0.8 * LIMIT:
        # a run used its budget: the clock, not the seed, may have decided; compare unbound runs
        first, second = (_run(name, inst, key, params=params, limit=30.0) for key in ("unbound", "unbound-again"))
    assert first[1].routes == second[1].routes, "same seed gave different routes"


@pytest.mark.parametrize("name", NAMES)
def test_contract_declarations(name):
    cls = type(_solver(name))
    assert isinstance(cls.deterministic, bool) and isinstance(cls.warm_start, bool)  # declared, not assumed
    assert dataclasses.is_dataclass(cls.params_type) and cls.params_type.__dataclass_params__.frozen
    if name in registry.BUILTIN:  # plugins written for the first contract are still asked without params
        assert list(inspect.signature(cls.supports).parameters)[1:] == ["instance", "params"]


def test_supports_sees_the_params_at_the_gate(make_instance):
    nine = make_instance(n=9, m=2, seed=0)
    with pytest.raises(Unsupported, match="n <= 8"):
        solve("brute-force", nine, time_limit=5)
    sol, res = solve("brute-force", nine, time_limit=30, params={"max_tasks": 9})  # override honoured
    assert res.optimal and sol.feasible
    with pytest.raises(Unsupported, match="n <= 5"):
        solve("milp", make_instance(n=8, m=2, seed=0), time_limit=5, params={"max_tasks": 5})


@pytest.mark.parametrize("case", list(TINY))
@pytest.mark.parametrize("name", NAMES)
def test_default_params_never_beat_the_optimum(make_instance, name, case):
    inst = make_instance(**TINY[case])
    if case not in _optima:
        _optima[case] = _optimum(inst)
    opt = _optima[case]
    sol, res, wall = _run(name, inst, "default", limit=1.0)
    _check_common(inst, sol, res, wall, 1.0)
    assert sol.objective <= opt + 1e-6
    if res.optimal:
        assert sol.objective == pytest.approx(opt, abs=1e-6), "claimed optimal but is not"
    if res.bound is not None:
        assert res.bound >= opt - 1e-6, "bound below the optimum"


@pytest.mark.parametrize("name", NAMES)
def test_time_limit_honoured_at_default_params(make_instance, name):
    inst = make_instance(**MEDIUM)
    sol, res, wall = _run(name, inst, "default", limit=LIMIT)
    _check_common(inst, sol, res, wall, LIMIT)
