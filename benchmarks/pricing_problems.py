"""Labelling problems for the pricing benchmarks: an instance's root LP duals after a fixed
number of column-generation rounds (iteration budget, not wall clock: same problem every run)."""

from __future__ import annotations

import numpy as np

from mrta_opt.generate import generate
from mrta_opt.solvers.colgen.branching import root
from mrta_opt.solvers.colgen.cg import ColgenParams, Pool, seed_routes, solve_node
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of


class _Enough(Exception):
    pass


def root_problem(n: int, m: int, k: int = 3, seed: int = 0, rounds: int = 8):
    """``(pricer, y, master, node)``: the duals of the root LP after ``rounds`` pricing calls."""
    inst = generate("uniform", n=n, m=m, k=k, seed=seed)
    classes = classes_of(inst)
    p = ColgenParams()
    pricer = Pricer(inst, classes, p.ng_size, backend="numba")  # (the same columns as numpy, sooner)
    pool = Pool()
    pool.add(seed_routes(inst, classes))
    node = root([c.count for c in classes])
    seen: dict = {}
    orig = pricer.price

    def counted(y, master, nd, **kw):
        seen["master"] = master
        seen["calls"] = seen.get("calls", 0) + 1
        if seen["calls"] > rounds:
            raise _Enough
        return orig(y, master, nd, **kw)

    pricer.price = counted  # type: ignore[method-assign]
    try:
        solve_node(inst, classes, pricer, pool, node, p, float("inf"))
    except _Enough:
        pass
    pricer.price = orig  # type: ignore[method-assign]
    master = seen["master"]
    lp = master.solve(float("inf"))
    return pricer, np.asarray(lp.duals), master, node
