"""Subset-row cuts (:mod:`mrta_opt.solvers.colgen.cuts`): separation, limited-memory
coefficients, validity against the milp optimum, and the same labels with either pricing."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.solvers.colgen.branching import root
from mrta_opt.solvers.colgen.cg import ColgenParams, Pool, seed_routes, solve_node
from mrta_opt.solvers.colgen.completion import Completion
from mrta_opt.solvers.colgen.cuts import CutTables, SubsetRow, penalty, separate
from mrta_opt.solvers.colgen.labels import search
from mrta_opt.solvers.colgen.master import Master
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of, make_route
from mrta_opt.solvers.run import solve
from tests.conftest import random_instance


def test_separation_finds_the_odd_cycle_and_the_memory_keeps_its_coefficients():
    # routes {0, 1}, {1, 2}, {0, 2} at 1/2 each: 3/2 on S = {0, 1, 2}; task 5 sits between 0 and 2
    routes = [(0, 1), (1, 2), (0, 5, 2), (3, 4)]
    cuts = separate(routes, np.array([0.5, 0.5, 0.5, 1.0]), 6)
    assert [c.tasks for c in cuts] == [(0, 1, 2)]
    cut = cuts[0]
    assert cut.memory == frozenset({0, 1, 2, 5})
    assert [cut.coefficient(r) for r in routes] == [1, 1, 1, 0]
    # outside the memory the state is forgotten (a weaker, still valid, coefficient)
    assert cut.coefficient((0, 3, 2)) == 0 and cut.coefficient((0, 5, 2, 1)) == 1
    assert SubsetRow((0, 1, 2), frozenset({0, 1, 2, 3})).coefficient((0, 3, 2)) == 1
    assert SubsetRow((0, 1, 2), frozenset({0, 1, 2})).coefficient((0, 1, 2, 0)) == 2  # an ng-route's revisit
    assert separate(routes, np.array([0.5, 0.25, 0.2, 1.0]), 6) == []  # 0.95: not violated
    assert separate([(0, 1), (1, 2)], np.array([0.5, 0.5]), 3) == []


def test_penalty_sums_the_set_bits():
    bits = np.array([0, 1, 5, 7], dtype=np.uint64)
    assert penalty(bits, np.array([1.0, 2.0, 4.0])).tolist() == [0.0, 1.0, 5.0, 7.0]


@pytest.mark.parametrize("seed", range(6))
def test_no_cut_removes_the_milp_optimum(seed):
    inst = random_instance(11 + seed % 3, 3, seed=seed, size=10.0)
    sol, res = solve("milp", inst, time_limit=120)
    assert res.optimal
    opt_routes = [tuple(inst.task_index(t) for t in ts) for ts in sol.routes.values() if ts]
    # the root LP, cut round after round: every cut separated is satisfied by the optimum
    classes = classes_of(inst)
    pricer = Pricer(inst, classes, 6)
    pool = Pool()
    pool.add(seed_routes(inst, classes))
    node = root([c.count for c in classes])
    cuts: list[SubsetRow] = []
    p = ColgenParams(pricing="numpy")
    res_node = solve_node(inst, classes, pricer, pool, node, p, np.inf, cuts=cuts)
    before = res_node.bound
    for _ in range(4):
        new = separate([r.tasks for r in res_node.master.routes], res_node.lp.x, inst.n, known=cuts)
        if not new:
            break
        for c in new:
            assert sum(c.coefficient(r) for r in opt_routes) <= 1
            # the LP point it was separated from violates it
            assert sum(v * c.coefficient(r.tasks) for r, v in zip(res_node.master.routes, res_node.lp.x)) > 1 + 1e-6
        cuts.extend(new)
        res_node = solve_node(inst, classes, pricer, pool, node, p, np.inf, cuts=cuts)
        assert res_node.converged
        assert sol.objective - 1e-6 <= res_node.bound <= before + 1e-6
    assert cuts or seed not in (4, 5)  # (those two have violated cuts at the root)
    # and bnp with cuts proves the milp optimum
    b_sol, b_res = solve("bnp", inst, time_limit=300, params={"pyvrp": False, "cut_rounds": 3, "pricing": "numpy"})
    assert b_res.optimal and b_sol.objective == pytest.approx(sol.objective, rel=1e-6, abs=1e-6)
    assert sol.objective - 1e-6 <= b_res.info["root_bound"] <= b_res.info["root_bound_before_cuts"] + 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_numba_labelling_with_cuts_gives_the_numpy_labels(seed):
    inst = random_instance(14, 3, k=2, seed=seed, size=10.0)
    classes = classes_of(inst)
    rng = np.random.default_rng(seed)
    cuts = []
    for _ in range(10):
        s = tuple(sorted(rng.choice(inst.n, 3, replace=False).tolist()))
        extra = rng.choice(inst.n, 3, replace=False).tolist()
        cuts.append(SubsetRow(s, frozenset(s) | frozenset(extra)))
    master = Master(inst.n, [c.count for c in classes], [0] * len(classes), None, [], 1e6, cuts=cuts)
    pricer = Pricer(inst, classes, ng_size=6)
    node = root([c.count for c in classes])
    for _ in range(3):
        y = np.zeros(master.nrow)
        y[: inst.n] = rng.uniform(0, 0.6, inst.n) * inst.reward
        y[master.cut0 :] = rng.uniform(0, 3, len(cuts))
        for cls in classes:
            d = pricer.data(cls, y, master, node)
            assert isinstance(d.cuts, CutTables)
            comp = Completion(d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks)
            for beam in (None, 3):
                out = [
                    search(
                        d.start,
                        d.arc,
                        d.end,
                        d.allowed,
                        inst.demand,
                        cls.capacity,
                        cls.max_tasks,
                        pricer.ng,
                        comp,
                        floor=-1.0,
                        collect_above=-1.0,
                        max_columns=15,
                        beam=beam,
                        backend=b,
                        cuts=d.cuts,
                    )
                    for b in ("numpy", "numba")
                ]
                assert out[0] == out[1]
                # each route's profit is its reduced cost in the master (cut duals included)
                for tasks, prof in out[0].routes:
                    rc = master.reduced_cost(make_route(inst, cls, tasks), y) + float(y[inst.n + cls.index])
                    assert prof == pytest.approx(rc, abs=1e-9)
