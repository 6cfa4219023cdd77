"""Column generation: ng tables, the labelling pricing, completion bounds, the master's
Lagrangian bound and the column-generation bound against exact optima."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mrta_opt.dynamic.bound import static_relaxation
from mrta_opt.evaluator import fits, route_value
from mrta_opt.solvers.colgen.branching import root
from mrta_opt.solvers.colgen.cg import ColgenParams, colgen_bound
from mrta_opt.solvers.colgen.completion import Completion
from mrta_opt.solvers.colgen.master import Master
from mrta_opt.solvers.colgen.ng import ng_tables
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of
from mrta_opt.solvers.run import solve
from tests.conftest import random_instance


def _best_route(inst, robot, prize_shift=None) -> float:
    """Best single route of ``robot`` by enumeration (prizes reduced by ``prize_shift``)."""
    shift = np.zeros(inst.n) if prize_shift is None else prize_shift
    best = 0.0
    for size in range(1, inst.n + 1):
        for sub in itertools.combinations(range(inst.n), size):
            if not fits(inst, robot, sub):
                continue
            for perm in itertools.permutations(sub):
                best = max(best, route_value(inst, robot, perm) - shift[list(perm)].sum())
    return best


def test_ng_memory_transitions():
    # tasks on a line at 0, 1, 2, 10, 11: N(j) = j and its nearest other task (size 2)
    pos = np.array([0.0, 1.0, 2.0, 10.0, 11.0])
    dist = np.abs(pos[:, None] - pos[None, :])
    ng = ng_tables(dist, 2)
    assert ng.neighbours[0].tolist() == [0, 1] and ng.neighbours[3].tolist() == [3, 4]
    # at task 0 with memory {0}; moving to 1 keeps 0 (0 is in N(1) = {1, 0})
    m1 = ng.trans[0, 1, 0b01]
    assert ng.neighbours[1].tolist() == [1, 0] and m1 == 0b11
    # from 1 with memory {1, 0}, going back to 0 is forbidden: 0 is at position 1 of N(1)
    assert ng.pos[1, 0] == 1 and (m1 >> ng.pos[1, 0]) & 1
    # moving on to 3 forgets 0 and 1 (not in N(3)): only {3} is remembered
    assert ng.trans[1, 3, m1] == 0b01


def test_exact_pricing_with_full_neighbourhoods_is_elementary_optimum():
    inst = random_instance(7, 1, k=2, seed=3)
    classes = classes_of(inst)
    pricer = Pricer(inst, classes, ng_size=7)  # N(j) = every task: ng-routes are elementary
    node = root([1])
    master = Master(inst.n, [1], [0], None, [], 1e6)
    rng = np.random.default_rng(0)
    for _ in range(3):
        y = np.zeros(master.nrow)
        y[: inst.n] = rng.uniform(0, 6, inst.n)
        out = pricer.price(y, master, node, exact=True, beam=None, max_columns=5, deadline=np.inf, max_labels=10**6)
        expect = _best_route(inst, 0, y[: inst.n])
        assert out.upper[0] == pytest.approx(max(expect, 0.0), abs=1e-9)
        if expect > 1e-9:
            assert out.best[0] == pytest.approx(expect, abs=1e-9)
            assert out.routes and out.routes[0].elementary


def test_completion_bound_never_cuts_an_elementary_completion():
    inst = random_instance(6, 1, k=3, seed=5, return_to_start=True)
    cls = classes_of(inst)[0]
    pricer = Pricer(inst, [cls], ng_size=8)
    master = Master(inst.n, [1], [0], None, [], 1e6)
    y = np.zeros(master.nrow)
    y[: inst.n] = np.random.default_rng(1).uniform(0, 4, inst.n)
    d = pricer.data(cls, y, master, root([1]))
    comp = Completion(d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks)
    for size in range(1, inst.n + 1):
        for route in itertools.permutations(range(inst.n), size):
            if not fits(inst, 0, route):
                continue
            value = d.start[route[0]] + sum(d.arc[a, b] for a, b in zip(route, route[1:])) + d.end[route[-1]]
            for cut in range(1, size + 1):
                pre = route[:cut]
                prof = d.start[pre[0]] + sum(d.arc[a, b] for a, b in zip(pre, pre[1:]))
                load = inst.demand[list(pre)].sum(0)[None, :]
                assert prof + comp.bound(np.array([pre[-1]]), load, cut)[0] >= value - 1e-9


def test_lagrangian_bound_holds_at_any_multipliers():
    inst = random_instance(8, 3, k=2, seed=2)
    opt = solve("brute-force", inst, time_limit=60)[0].objective
    classes = classes_of(inst)
    pricer = Pricer(inst, classes, ng_size=8)
    node = root([c.count for c in classes])
    master = Master(inst.n, [c.count for c in classes], [0] * len(classes), None, [], 1e6)
    rng = np.random.default_rng(7)
    for scale in (0.0, 2.0, 8.0, 30.0):
        y = np.zeros(master.nrow)
        y[: inst.n] = rng.uniform(0, scale, inst.n)
        out = pricer.price(y, master, node, exact=True, beam=None, max_columns=5, deadline=np.inf, max_labels=10**6)
        assert master.lagrangian(y, out.upper) >= opt - 1e-9


@pytest.mark.parametrize(
    "n,m,k,seed,rts,ident",
    [
        (8, 3, 3, 0, False, False),
        (10, 3, 2, 4, False, False),
        (10, 4, 3, 6, True, True),
        (11, 3, 1, 9, True, False),
        (12, 3, 2, 12, False, True),
    ],
)
def test_colgen_bound_is_at_least_the_optimum(n, m, k, seed, rts, ident):
    inst = random_instance(n, m, k=k, seed=seed, return_to_start=rts, identical_robots=ident)
    sol, res = solve("milp", inst, time_limit=120)
    assert res.optimal
    b = colgen_bound(inst, time_limit=300)
    assert b.converged
    assert b.value >= sol.objective - 1e-6 * max(1.0, abs(sol.objective))
    assert b.lp_value == pytest.approx(b.value, rel=1e-6, abs=1e-6)


def test_stopped_bound_stays_valid():
    inst = random_instance(12, 3, k=2, seed=12, identical_robots=True)
    opt = solve("milp", inst, time_limit=120)[0].objective
    full = colgen_bound(inst, time_limit=300)
    for limit in (1e-4, 0.05, 0.2):
        b = colgen_bound(inst, time_limit=limit)
        # a Lagrangian bound is never below the LP optimum, which is never below the optimum
        assert b.value >= full.value - 1e-6 * max(1.0, abs(full.value)) and full.value >= opt - 1e-6


def test_fleet_row_limits_the_routes():
    inst = random_instance(8, 3, k=2, seed=1)
    one_robot = max(_best_route(inst, i) for i in range(inst.m))
    b1 = colgen_bound(inst, time_limit=300, fleet=1)
    free = colgen_bound(inst, time_limit=300)
    assert b1.converged and b1.value >= one_robot - 1e-9
    assert b1.value <= free.value + 1e-9
    assert free.value > one_robot + 1e-6  # the instance is worth more than one robot


def test_dynamic_scenario_is_bounded_as_its_static_relaxation():
    inst = random_instance(9, 3, k=2, seed=4)
    dyn = inst.replace(
        arrival_time=np.array([0.0, 30.0, 60.0]), release_time=np.linspace(0, 50, 9), horizon=200.0, max_active_robots=2
    )
    assert colgen_bound(dyn, time_limit=300).value == pytest.approx(
        colgen_bound(static_relaxation(dyn), time_limit=300).value, abs=1e-9
    )


def test_params_are_checked():
    with pytest.raises(ValueError):
        ColgenParams(ng_size=9)
    with pytest.raises(ValueError):
        ColgenParams(smoothing=1.0)


def test_converges_after_another_highs_user_fixed_the_thread_count():
    # HiGHS fixes its thread scheduler at the first solve of a process (here the cvxpy
    # relaxation's); an object asking for another thread count then fails every run
    from mrta_opt.solvers.bound import upper_bound

    inst = random_instance(5, 2, seed=1)
    upper_bound(inst)
    solve("milp", inst, time_limit=30)
    b = colgen_bound(inst, time_limit=300)
    assert b.converged and b.value == pytest.approx(solve("brute-force", inst, time_limit=30)[0].objective)


# --- deadlines: every long step of a pricing round stops, and an interrupted round proves nothing


def test_long_steps_stop_at_the_deadline():
    from mrta_opt.budget.interrupt import Interrupted

    inst = random_instance(10, 2, k=2, seed=3)
    cls = classes_of(inst)[0]
    pricer = Pricer(inst, [cls], ng_size=8)
    master = Master(inst.n, [1], [0], None, [], 1e6)
    d = pricer.data(cls, np.zeros(master.nrow), master, root([1]))
    past = -1.0  # a perf_counter reading long gone
    with pytest.raises(Interrupted):
        Completion(d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks, past)
    with pytest.raises(Interrupted):
        ng_tables(inst.task_task_dist, 8, past)
    with pytest.raises(Interrupted):
        Pricer(inst, [cls], ng_size=8, deadline=past)
    # a bound computation that cannot even set up in time returns the trivial bound
    b = colgen_bound(inst, time_limit=1e-9)
    assert not b.converged and b.value >= float(inst.reward[classes_of(inst)[0].fits].sum()) - 1e-9


def test_an_interrupted_pricing_round_keeps_the_last_completed_bound(monkeypatch):
    from mrta_opt.solvers.colgen import pricing
    from mrta_opt.solvers.colgen.cg import Pool, seed_routes, solve_node
    from mrta_opt.budget.interrupt import Interrupted

    inst = random_instance(12, 3, k=2, seed=12, identical_robots=True)
    opt = solve("milp", inst, time_limit=120)[0].objective
    classes = classes_of(inst)
    node = root([c.count for c in classes])
    p = ColgenParams(beam=1, columns_per_class=1)  # weak heuristic pricing: several exact rounds

    def run(pricer):
        pool = Pool()
        pool.add(seed_routes(inst, classes))
        log: list = []
        return solve_node(inst, classes, pricer, pool, node, p, np.inf, log=log), log

    full, log = run(Pricer(inst, classes, p.ng_size))
    assert len(log) >= 3
    calls = {"exact": 0}
    real = pricing.Completion

    class Stops(real):  # the completion DP of the third exact round hits the deadline
        def __init__(self, *a, **kw):
            super().__init__(*a, **kw)
            if calls["exact"] == 3:
                raise Interrupted

    class Counting(Pricer):
        def price(self, y, master, node, *, exact, **kw):
            calls["exact"] += exact
            return super().price(y, master, node, exact=exact, **kw)

    monkeypatch.setattr(pricing, "Completion", Stops)
    cut, cut_log = run(Counting(inst, classes, p.ng_size))
    assert len(cut_log) == 2 and cut.stopped == "labels" and not cut.converged
    # the best bound of the two rounds that finished, not a later (lower) one
    assert cut.bound == pytest.approx(min(x[3] for x in log[:2])) and cut.bound > full.bound + 1e-6
    assert cut.bound >= full.bound - 1e-9 and cut.bound >= opt - 1e-6
    # a heuristic round cut short returns what it found instead of nothing
    master = full.master
    y = full.lp.duals
    out = Counting(inst, classes, p.ng_size).price(
        y, master, node, exact=False, beam=3, max_columns=5, deadline=np.inf, max_labels=10**6
    )
    assert out is not None and out.upper is None
