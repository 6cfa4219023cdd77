"""Exact solvers: milp (both formulations) = cpsat = brute-force on tiny instances, CVRPLIB optima,
time limits, bounds, refusals, edge cases."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mrta_opt.budget import PROMISE
from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.solvers import registry
from mrta_opt.solvers.brute_force import BruteForceSolver
from mrta_opt.solvers.exact_cpsat import CpSatSolver
from mrta_opt.solvers.milp import MilpSolver
from mrta_opt.solvers.run import solve
from mrta_opt.solvers.scaling import ScalingWarning
from mrta_opt.tolerances import proven
from tests.conftest import random_instance
from tests.solvers.cvrp_helper import cvrp_instance

REL = 1e-6


def _value(inst, res) -> float:
    ev = evaluate_indices(inst, res.routes)
    assert ev.feasible, ev.violations
    return ev.objective


def _certified(name: str, res, value: float) -> None:
    """``res`` proves ``value`` optimal, or (CP-SAT on float data) proves the scaled model with
    only its rounding slack left: near an objective of 0 that slack is above the 1e-6 proof
    tolerance (tolerances.proven), so it must not claim a proof."""
    if name == "cpsat" and not res.optimal and not res.info["exact_scaling"]:
        assert res.info["status"].startswith("OPTIMAL for the scaled model"), res.info
        assert res.bound - value <= 2 * res.info["rounding_error_bound"] + 1e-12, res.info
        assert res.bound - value > 1e-6 * max(1.0, abs(value)), res.info
    else:
        assert res.optimal, (name, res.info)


def _all_exact(inst, time_limit=30.0) -> dict[str, float]:
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        runs = {
            "brute-force": (BruteForceSolver(), None),
            "cpsat": (CpSatSolver(), None),
            "milp-routes": (MilpSolver(), {"formulation": "routes"}),
            "milp-arcs": (MilpSolver(), {"formulation": "arcs"}),
        }
        for name, (solver, params) in runs.items():
            res = solver.solve(inst, time_limit=time_limit, seed=0, params=params)
            value = _value(inst, res)
            _certified(name, res, value)
            assert res.bound is not None and res.bound >= value - 1e-6 * max(1, abs(value)), name
            out[name] = value
    return out


CASES = [  # n, m, k, seed, return_to_start, identical_robots
    (5, 1, 1, 0, False, False),
    (6, 2, 2, 1, True, False),
    (7, 3, 3, 2, False, True),
    (8, 3, 3, 3, True, True),
    (8, 2, 1, 4, False, False),
    (7, 4, 2, 5, False, True),
    (8, 3, 3, 6, False, False),
    (6, 3, 3, 7, True, False),
]


@pytest.mark.parametrize("n,m,k,seed,rts,ident", CASES)
def test_exact_solvers_agree(n, m, k, seed, rts, ident):
    inst = random_instance(n, m, k=k, seed=seed, return_to_start=rts, identical_robots=ident)
    values = _all_exact(inst)
    ref = values["brute-force"]
    for name, v in values.items():
        assert v == pytest.approx(ref, rel=REL, abs=1e-6), (name, values)


def test_agree_with_nint_rounding_and_zero_rewards():
    inst = random_instance(7, 3, seed=11, identical_robots=True)
    reward = inst.reward.copy()
    reward[[0, 3]] = 0.0
    inst = inst.replace(distance_rounding="nint", reward=np.round(reward))
    values = _all_exact(inst)
    assert len({round(v, 6) for v in values.values()}) == 1, values


@settings(max_examples=15, deadline=None)
@given(
    n=st.integers(0, 7),
    m=st.integers(1, 3),
    k=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    rts=st.booleans(),
    ident=st.booleans(),
)
def test_property_exact_equals_brute_force(n, m, k, seed, rts, ident):
    inst = random_instance(n, m, k=k, seed=seed, return_to_start=rts, identical_robots=ident)
    ref = _value(inst, BruteForceSolver().solve(inst, time_limit=10, seed=0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for solver in (MilpSolver(), CpSatSolver()):
            res = solver.solve(inst, time_limit=20, seed=seed)
            _certified(solver.name, res, _value(inst, res))
            assert _value(inst, res) == pytest.approx(ref, rel=REL, abs=1e-6)


def test_brute_force_matches_naive_enumeration():
    import itertools

    inst = random_instance(5, 2, k=2, seed=3, return_to_start=True)
    best = 0.0
    for assign in itertools.product(range(3), repeat=5):
        groups = [[j for j in range(5) if assign[j] == i] for i in range(2)]
        if any(
            inst.demand[g].sum(0).max(initial=0) > 0 and not np.all(inst.demand[g].sum(0) <= inst.capacity[i])
            for i, g in enumerate(groups)
        ):
            continue
        total = sum(
            max(objective(inst, [[]] * i + [list(p)]) for p in itertools.permutations(g))
            for i, g in enumerate(groups)
            if g
        )
        best = max(best, total)
    res = BruteForceSolver().solve(inst, time_limit=5, seed=0)
    assert _value(inst, res) == pytest.approx(best, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("solver", [MilpSolver(), CpSatSolver(), BruteForceSolver()], ids=lambda s: s.name)
def test_empty_and_trivial(solver):
    inst = random_instance(0, 3, seed=0)
    res = solver.solve(inst, time_limit=5, seed=0)
    assert res.optimal and res.routes == ((), (), ()) and res.bound == 0.0
    # every task too big for every robot: nothing can be served
    inst = random_instance(4, 2, k=1, seed=0)
    inst = inst.replace(demand=np.full((4, 1), 100.0))
    res = solver.solve(inst, time_limit=5, seed=0)
    assert res.optimal and all(len(r) == 0 for r in res.routes)


def test_supports_refuses_large_instances():
    big = random_instance(61, 2, seed=0)
    assert "n <= 60" in MilpSolver().supports(big)
    assert "n <= 60" in CpSatSolver().supports(big)
    assert "n <= 8" in BruteForceSolver().supports(random_instance(9, 2, seed=0))
    assert BruteForceSolver().supports(random_instance(8, 2, seed=0)) is None
    wide = random_instance(40, 30, seed=0)
    assert "max_arcs" in MilpSolver().supports(wide)
    with pytest.raises(Exception, match="does not support"):
        solve("brute-force", random_instance(9, 2, seed=0), time_limit=1)


@pytest.mark.parametrize("name,params", [("cpsat", None), ("milp", {"formulation": "arcs"})])
def test_time_limit_honoured_with_valid_bound(name, params):
    inst = random_instance(20, 5, seed=0)
    limit = 1.0
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sol, res = solve(name, inst, time_limit=limit, seed=0, params=params)
    assert time.perf_counter() - t0 <= PROMISE.allowed(limit) + 1.0  # + model building in Python
    assert sol.feasible
    assert res.bound is not None and res.bound >= sol.objective - 1e-6
    # the bound is an upper bound on the optimum that milp proves
    ref, _ = solve("milp", inst, time_limit=30, seed=0)
    assert ref.optimal
    assert res.bound >= ref.objective - 1e-6 * abs(ref.objective)


def test_registry_and_runner():
    inst = random_instance(8, 3, seed=2)
    values = []
    for name in ("milp", "cpsat", "brute-force"):
        sol, _ = solve(registry.get(name), inst, time_limit=20, seed=1)
        assert sol.optimal and sol.feasible
        values.append(sol.objective)
    assert max(values) - min(values) <= 1e-6 * max(1, abs(values[0]))


def test_warm_start_accepted_and_never_worse():
    inst = random_instance(12, 3, seed=8)
    opt, _ = solve("milp", inst, time_limit=30, seed=0)
    idx = [[inst.task_index(t) for t in opt.routes[r]] for r in inst.robot_ids]
    for name, params in (("cpsat", None), ("milp", {"formulation": "arcs"}), ("milp", None)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sol, _ = solve(name, inst, time_limit=2, seed=0, params=params, initial=idx)
        assert sol.objective >= opt.objective - 1e-6


def test_deterministic_for_a_seed():
    inst = random_instance(10, 3, seed=4)
    a = MilpSolver().solve(inst, time_limit=10, seed=3).routes
    b = MilpSolver().solve(inst, time_limit=10, seed=3).routes
    assert a == b


def test_cpsat_scaling_warns_and_bound_stays_valid():
    inst = random_instance(7, 2, seed=9)
    ref = _value(inst, BruteForceSolver().solve(inst, time_limit=5, seed=0))
    with pytest.warns(ScalingWarning, match="scaling"):
        res = CpSatSolver().solve(inst, time_limit=10, seed=0, params={"scale": 1.0})
    assert res.bound >= ref  # conservative despite rounding every cost to an integer
    assert _value(inst, res) <= ref + 1e-9


def test_cpsat_exact_on_integer_data_without_warning():
    inst, _ = cvrp_instance(CVRP_DIR / "P-n16-k8.vrp")
    small = inst.replace(
        task_ids=inst.task_ids[:7],
        task_pos=inst.task_pos[:7],
        demand=inst.demand[:7],
        reward=inst.reward[:7],
        release_time=inst.release_time[:7],
        service_time=inst.service_time[:7],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScalingWarning)
        res = CpSatSolver().solve(small, time_limit=20, seed=0)
    assert res.info["exact_scaling"] and res.optimal
    assert res.bound == pytest.approx(_value(small, res), abs=1e-9)


from tests.conftest import CVRPLIB as CVRP_DIR  # noqa: E402


def test_cvrplib_p_n16_k8_reproduced_by_milp():
    inst, cost = cvrp_instance(CVRP_DIR / "P-n16-k8.vrp")
    sol, res = solve("milp", inst, time_limit=20, seed=0)
    assert res.optimal and sol.feasible
    ev = evaluate_indices(inst, res.routes)
    assert ev.tasks_served == inst.n
    assert ev.distance == cost == 450
    assert sol.objective == pytest.approx(inst.n * inst.reward[0] - cost, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize(
    "solver,name",
    [
        ("milp", "P-n19-k2"),
        ("milp", "P-n20-k2"),
        ("milp", "P-n22-k8"),
        ("milp", "E-n22-k4"),
        ("cpsat", "P-n16-k8"),
        ("cpsat", "P-n20-k2"),
    ],
)
def test_cvrplib_optimum_reproduced_slow(solver, name):
    inst, cost = cvrp_instance(CVRP_DIR / f"{name}.vrp")
    sol, res = solve(solver, inst, time_limit=300, seed=0)
    assert res.optimal, res.info
    ev = evaluate_indices(inst, res.routes)
    assert ev.tasks_served == inst.n and ev.distance == cost


def test_route_enumeration_budget_falls_back_to_arcs():
    from mrta_opt.solvers.base import Unsupported

    inst = random_instance(8, 2, seed=12)
    ref = _value(inst, BruteForceSolver().solve(inst, time_limit=5, seed=0))
    res = MilpSolver().solve(inst, time_limit=20, seed=0, params={"max_states": 10})
    assert res.info["formulation"] == "arcs" and res.optimal
    assert _value(inst, res) == pytest.approx(ref, rel=REL, abs=1e-6)
    with pytest.raises(Unsupported, match="enumeration"):
        MilpSolver().solve(inst, time_limit=5, seed=0, params={"formulation": "routes", "max_states": 10})


def test_infeasible_initial_plan_is_ignored():
    inst = random_instance(8, 2, k=1, seed=13)
    ref = _value(inst, BruteForceSolver().solve(inst, time_limit=5, seed=0))
    bad = [list(range(8)), []]  # over capacity: the runner does not hand it on
    for params in (None, {"formulation": "arcs"}):
        _, res = solve("milp", inst, time_limit=10, seed=0, params=params, initial=bad)
        assert _value(inst, res) == pytest.approx(ref, rel=REL, abs=1e-6)


# --- budgets (issue 15 item 7, issue 12 item 4) -----------------------------------------------


def _greedy_value(inst) -> float:
    from mrta_opt.solvers.greedy import GreedySolver

    return _value(inst, GreedySolver().solve(inst, time_limit=60, seed=0))


@pytest.mark.parametrize(
    "name,params,limit",
    [
        ("milp", {"max_states": 10}, 0.5),  # arc fallback, far from proving in 0.5 s
        ("milp", None, 0.2),
        ("cpsat", {"deterministic_time": 1e-3}, 30),  # a deterministic budget: CP-SAT stops at once
    ],
)
def test_exact_run_out_of_budget_is_never_worse_than_greedy(name, params, limit):
    inst = random_instance(40, 8, seed=21)
    greedy = _greedy_value(inst)
    assert greedy > 0
    res = registry.get(name).solve(inst, time_limit=limit, seed=0, params=params)
    if params:
        assert not res.optimal, res.info  # the budget is far too small for a proof
    assert _value(inst, res) >= greedy - 1e-9
    assert res.bound >= _value(inst, res)


class _StuckHighs:
    """A real HiGHS object whose run() blocks (as HiGHS presolve did, far past its limit)."""

    def __init__(self, real, release):
        self._real, self._release = real, release
        self.options: dict = {}
        self.interrupt = None

    def __getattr__(self, attr):
        return getattr(self._real, attr)

    def setOptionValue(self, key, value):
        self.options[key] = value
        return self._real.setOptionValue(key, value)

    def setCallback(self, fn, data):
        self.interrupt = fn
        return self._real.setCallback(fn, data)

    def run(self):
        self._release.wait(timeout=30)
        return self._real.run()


def test_milp_abandons_highs_stuck_past_its_limit(monkeypatch):
    import threading

    from mrta_opt.solvers.milp import highs as milp_highs

    release = threading.Event()
    made = []
    real_highs = milp_highs.highs

    def stuck(p, seed):
        made.append(_StuckHighs(real_highs(p, seed), release))
        return made[-1]

    monkeypatch.setattr(milp_highs, "highs", stuck)
    inst = random_instance(12, 3, seed=8)
    try:
        res = MilpSolver().solve(inst, time_limit=0.3, seed=0, params={"formulation": "arcs"})
        assert res.info["status"] == milp_highs.ABANDONED and not res.optimal
        assert _value(inst, res) >= _greedy_value(inst) - 1e-9  # the incumbent comes back
        assert res.bound >= float(inst.reward.sum()) - 1e-9  # only the trivial bound is known
        h = made[-1]
        assert h.options["presolve"] == "off"  # 0.3 s left: no presolve at all
        # the callback asks HiGHS to stop at its next check
        data_in = type("In", (), {"user_interrupt": False})()
        h.interrupt(None, "", None, data_in, None)
        assert data_in.user_interrupt is True
    finally:
        release.set()


def test_milp_switches_probing_off_when_the_budget_is_short():
    from mrta_opt.budget import MaxRuntime
    from mrta_opt.solvers.milp import MilpParams
    from mrta_opt.solvers.milp import highs as milp_highs

    inst = random_instance(8, 2, seed=3)
    p = MilpParams(probing_min_time=100.0, presolve_min_time=0.0)
    h = milp_highs.highs(p, 0)
    assert milp_highs.execute(h, MaxRuntime(50.0), p)  # 50 s left < 100 s
    assert h.getOptionValue("presolve_rule_off")[1] == milp_highs.PROBING_RULES
    assert h.getOptionValue("presolve")[1] == "choose"
    with pytest.raises(Exception, match="presolve_min_time"):
        MilpSolver().solve(inst, time_limit=1, seed=0, params={"presolve_min_time": 100.0, "probing_min_time": 10.0})


def test_route_enumeration_domination_pass_is_timed(monkeypatch):
    from mrta_opt.solvers import route_enum

    inst = random_instance(12, 2, seed=5)
    clock = [0.0]
    monkeypatch.setattr(route_enum.time, "perf_counter", lambda: clock[0])
    real_np = route_enum.np

    class Np:  # numpy, except that the domination pass's searchsorted takes an hour
        def __getattr__(self, attr):
            return getattr(real_np, attr)

        @staticmethod
        def searchsorted(*a, **kw):
            clock[0] += 3600.0
            return real_np.searchsorted(*a, **kw)

    monkeypatch.setattr(route_enum, "np", Np())
    with pytest.raises(route_enum.TooManyStates, match="domination"):
        route_enum.enumerate_columns(inst, 0, 10**6, deadline=10.0)


# --- the one optimality rule (tolerances.proven): a gap tolerance stops a search, never proves it

#: Greedy's plan (1.39) is far below the optimum (4.29): a loose gap closes the search on it.
GAP_CASE = dict(n=8, m=3, k=3, seed=1, return_to_start=True)
#: One where the route LP is not integral (milp's routes formulation stopped at 27.39 < 29.46).
GAP_CASES = {"n8": GAP_CASE, "n10": dict(n=10, m=3, k=2, seed=12, identical_robots=True)}


def _gap_params() -> list:
    """(solver, params) for every registered solver with a gap parameter, each set loose
    (relative ones to 0.5, absolute ones to 1e300), and each MILP formulation."""
    import dataclasses

    out = []
    for name in registry.names():
        try:
            s = registry.get(name)
        except Exception:  # a plugin whose dependencies are missing here has no gap to test
            continue
        fields = {f.name for f in dataclasses.fields(s.params_type)}
        loose = {f: (0.5 if "rel" in f else 1e300) for f in fields if "gap" in f}
        if not loose:
            continue
        if "pyvrp" in fields:
            loose["pyvrp"] = False
        variants = [{"formulation": f} for f in ("routes", "arcs")] if "formulation" in fields else [{}]
        out += [
            pytest.param(name, {**loose, **v}, id=f"{name}-{'-'.join(map(str, v.values())) or 'default'}")
            for v in variants
        ]
    return out


def test_every_exact_solver_with_a_gap_parameter_is_tested():
    names = {p.values[0] for p in _gap_params()}
    assert {"milp", "bnp"} <= names


@pytest.mark.parametrize("case", GAP_CASES)
@pytest.mark.parametrize("name,params", _gap_params())
def test_a_loose_gap_never_certifies(name, params, case):
    inst = random_instance(**GAP_CASES[case])
    opt = _value(inst, BruteForceSolver().solve(inst, time_limit=10, seed=0, params={"max_tasks": 10}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sol, res = solve(name, inst, time_limit=60, seed=0, params=params)
    assert sol.feasible and res.bound is not None
    assert res.bound >= opt - 1e-6 * max(1.0, abs(opt)), "the reported bound must stay a proven bound"
    if res.optimal or sol.optimal:
        assert res.optimal and sol.optimal
        assert proven(res.bound, sol.objective) and sol.objective == pytest.approx(opt, abs=1e-6)
    else:
        assert res.bound > sol.objective + 1e-6


def test_proven_is_the_rule():
    assert proven(10.0, 10.0) and proven(10.0 + 5e-6, 10.0) and proven(1e-6, 0.0)
    assert not proven(10.0 + 2e-5, 10.0) and not proven(2e-6, 0.0)
    assert not proven(None, 1.0) and not proven(float("inf"), 1.0) and not proven(float("nan"), 1.0)
    assert proven(9.0, 10.0)  # a bound below the plan is a broken proof (the bench reports it), not a gap


class _Boaster:
    """Claims its greedy plan optimal with a bound far above it."""

    name = "test-boaster"
    description = "claims optimality it did not prove"
    params_type = BruteForceSolver.params_type
    warm_start = False
    deterministic = True

    def supports(self, instance, params=None):
        return None

    def solve(self, instance, *, time_limit, seed, params=None, initial=None):
        from mrta_opt.solvers.base import SolveResult
        from mrta_opt.solvers.greedy import greedy_plan

        routes = tuple(tuple(r) for r in greedy_plan(instance, time.perf_counter() + time_limit))
        return SolveResult(routes=routes, optimal=True, bound=objective(instance, routes) + 1.0)


def test_runner_and_trace_withdraw_an_unproven_claim():
    from mrta_opt.solvers.base import Trace

    inst = random_instance(**GAP_CASE)
    sol, res = solve(_Boaster(), inst, time_limit=5, seed=0)
    assert not sol.optimal and not res.optimal and "not proven" in res.info["uncertified"]
    trace = Trace(inst)
    trace.offer(tuple(() for _ in range(inst.m)), 0.0)
    assert not trace.result(optimal=True, bound=1.0).optimal
    assert not trace.result(optimal=True, bound=None).optimal
    assert trace.result(optimal=True, bound=0.0).optimal
