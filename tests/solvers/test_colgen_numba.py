"""The compiled labelling (``pricing = "numba"``, :mod:`mrta_opt.solvers.colgen.labels_jit`)
against the numpy reference: the same labels, the same priced columns and reduced costs, the
same bnp optima."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen import labels_jit
from mrta_opt.solvers.colgen.branching import root
from mrta_opt.solvers.colgen.cg import ColgenParams
from mrta_opt.solvers.colgen.completion import Completion
from mrta_opt.solvers.colgen.labels import _jit_bound, search
from mrta_opt.solvers.colgen.master import Master
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of
from mrta_opt.solvers.run import solve
from tests.conftest import ROOT, random_instance

#: (n, K, seed, return_to_start, fractional demands)
PROBLEMS = [
    (8, 1, 0, False, False),
    (10, 2, 1, True, False),
    (12, 3, 2, False, False),
    (14, 3, 3, True, False),
    (16, 2, 4, False, True),
    (18, 1, 5, True, False),
    (20, 3, 6, False, False),
    (20, 3, 7, True, True),
]


def _problems(n, k, seed, rts, frac):
    """Each class's labelling data at random duals (three draws), for every class."""
    inst = random_instance(n, 3, k=k, seed=seed, return_to_start=rts, size=10.0)
    if frac:
        rng = np.random.default_rng(seed)
        inst = replace(inst, demand=(inst.demand * rng.uniform(0.5, 1.0, inst.demand.shape)).round(3))
    classes = classes_of(inst)
    pricer = Pricer(inst, classes, ng_size=min(8, n // 2))
    master = Master(inst.n, [c.count for c in classes], [0] * len(classes), None, [], 1e6)
    rng = np.random.default_rng(100 + seed)
    for _ in range(3):
        y = np.zeros(master.nrow)
        y[: inst.n] = rng.uniform(0, 0.8, inst.n) * inst.reward
        y[inst.n : inst.n + len(classes)] = rng.uniform(-2, 2, len(classes))
        yield inst, pricer, master, y, classes


@pytest.mark.parametrize("n,k,seed,rts,frac", PROBLEMS)
def test_numba_labelling_gives_the_numpy_labels(n, k, seed, rts, frac):
    for inst, pricer, master, y, classes in _problems(n, k, seed, rts, frac):
        for cls in classes:
            d = pricer.data(cls, y, master, root([c.count for c in classes]))
            comp = Completion(d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks)
            comp_nb = Completion(d.arc, d.end, d.allowed, inst.demand, cls.capacity, cls.max_tasks, backend="numba")
            assert np.array_equal(comp.g, comp_nb.g)  # the walk DP table
            rng = np.random.default_rng(seed)
            load = rng.integers(0, 4, (50, inst.k)).astype(float)
            nodes = rng.integers(0, inst.n, 50)
            for level in (1, 3):
                assert np.array_equal(comp.bound(nodes, load, level), _jit_bound(labels_jit, comp, nodes, load, level))
            for beam in (None, 3):
                for use_comp in (comp, None):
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
                            use_comp,
                            floor=-1.0,
                            collect_above=-1.0,
                            max_columns=15,
                            beam=beam,
                            backend=b,
                        )
                        for b in ("numpy", "numba")
                    ]
                    assert out[0] == out[1]  # best, upper, routes with their profits, labels, stopped
                    assert out[0].labels > len(classes)


@pytest.mark.parametrize("n,k,seed,rts,frac", PROBLEMS[::2])
def test_numba_pricing_prices_the_numpy_columns(n, k, seed, rts, frac):
    for _, pricer, master, y, classes in _problems(n, k, seed, rts, frac):
        outs = []
        for b in ("numpy", "numba"):
            pricer.backend = b
            pricer.cost[:] = 0
            outs.append(
                pricer.price(
                    y,
                    master,
                    root([c.count for c in classes]),
                    exact=True,
                    beam=None,
                    max_columns=10,
                    deadline=np.inf,
                    max_labels=10**6,
                )
            )
        a, z = outs
        assert np.array_equal(a.upper, z.upper) and np.array_equal(a.best, z.best) and a.labels == z.labels
        assert [(r.klass, r.tasks) for r in a.routes] == [(r.klass, r.tasks) for r in z.routes]
        assert [master.reduced_cost(r, y) for r in a.routes] == [master.reduced_cost(r, y) for r in z.routes]


@pytest.mark.parametrize(
    "path",
    [
        "tiny/uniform-n8-m3-k3-s0.json",
        "tiny/uniform-n6-m2-k3-s1.json",
        "small/uniform-n12-m3-k3-s0.json",
        "small/clustered-n15-m4-k3-s0.json",
        "small/uniform-n20-m5-k3-s0.json",
    ],
)
def test_bnp_optimum_is_the_same_with_either_pricing(path):
    inst = Instance.load(ROOT / "instances" / path)
    res = {}
    for b in ("numpy", "numba"):
        sol, r = solve("bnp", inst, time_limit=600, params={"pyvrp": False, "pricing": b})
        assert r.optimal
        res[b] = (sol.objective, r.bound, r.info["nodes"])
    assert res["numpy"] == res["numba"]


def test_pricing_param_is_checked():
    with pytest.raises(ValueError, match="pricing"):
        ColgenParams(pricing="cuda")
    with pytest.raises(ValueError, match="backend"):
        Pricer(random_instance(4, 1), classes_of(random_instance(4, 1)), 4, backend="cuda")


def test_numba_is_not_loaded_for_a_short_time_limit(monkeypatch):
    """A cold compile must not eat a short time limit (the 1.1 x limit + 0.5 s contract): not
    loaded and under JIT_MIN_S left, "numba" prices on numpy (the same columns)."""
    import time

    from mrta_opt.solvers.colgen import labels
    from mrta_opt.solvers.colgen.labels import JIT_MIN_S, usable_backend

    monkeypatch.setattr(labels_jit, "WARM", False)
    monkeypatch.setattr(labels, "warm_jit", lambda: pytest.fail("loaded under a short limit"))
    assert usable_backend("numba", time.perf_counter() + JIT_MIN_S / 2) == "numpy"
    assert usable_backend("numpy", float("inf")) == "numpy"
    monkeypatch.setattr(labels_jit, "WARM", True)
    assert usable_backend("numba", time.perf_counter() + 1.0) == "numba"


@pytest.mark.parametrize("n,k,seed,rts,frac", PROBLEMS[1::2])
def test_numba_labelling_with_the_time_resource_gives_the_numpy_labels(n, k, seed, rts, frac):
    # the time-aware episode bound's pricing: classes by arrival, a horizon that binds, release
    # and service times, and a dual on the active-time row
    from mrta_opt.dynamic.scenario import staggered_arrivals
    from mrta_opt.solvers.colgen.timing import Timing

    base = random_instance(n, 4, k=k, seed=seed, return_to_start=rts, size=10.0)
    rng = np.random.default_rng(seed)
    inst = staggered_arrivals(base, interval=6.0, batch=(1, 2), seed=seed, max_active_robots=2, horizon=25.0)
    inst = inst.replace(release_time=rng.choice([0.0, 4.0, 9.0], n), service_time=rng.choice([0.0, 0.5, 1.0], n))
    timing = Timing.of(inst)
    classes = classes_of(inst, by_arrival=True)
    robot = {c.index: c.robots[0] for c in classes}
    master = Master(
        inst.n,
        [c.count for c in classes],
        [0] * len(classes),
        None,
        [],
        1e6,
        time_row=(timing.active_cap, lambda r: timing.duration(robot[r.klass], r.tasks)),
    )
    pricer = Pricer(inst, classes, ng_size=min(8, n // 2), timing=timing)
    node = root([c.count for c in classes])
    for _ in range(3):
        y = np.zeros(master.nrow)
        y[: inst.n] = rng.uniform(0, 0.8, inst.n) * inst.reward
        y[inst.n : inst.n + len(classes)] = rng.uniform(-2, 2, len(classes))
        y[master.time_row] = rng.uniform(0, 0.3)
        cut = 0
        for cls in classes:
            d = pricer.data(cls, y, master, node)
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
                        timing=d.timing,
                    )
                    for b in ("numpy", "numba")
                ]
                assert out[0] == out[1]
                free = search(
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
                )
                assert out[0].best <= free.best + 1e-9  # time only removes routes
                cut += out[0].labels < free.labels
                for tasks, _ in out[0].routes:
                    assert timing.feasible(cls.robots[0], tasks)
        assert cut  # the horizon binds somewhere
