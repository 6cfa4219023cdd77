"""Root bound of ``bnp`` without and with subset-row cuts (a measurement, not a test).

    python benchmarks/root_cuts.py LIMIT_S CUT_ROUNDS INSTANCE.json...   (one JSON line per instance)

The root column generation (numba pricing, the single-task seed columns), then up to
``CUT_ROUNDS`` rounds of :func:`mrta_opt.solvers.colgen.cuts.separate` and column generation
again (:meth:`mrta_opt.solvers.colgen.bnp.BnpSolver.root_cuts`), all within ``LIMIT_S``.
"""

from __future__ import annotations

import json
import os
import sys
import time

from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.bnp import BnpParams, BnpSolver
from mrta_opt.solvers.colgen.branching import root
from mrta_opt.solvers.colgen.cg import Pool, seed_routes, solve_node, trivial_bound
from mrta_opt.solvers.colgen.pricing import Pricer
from mrta_opt.solvers.colgen.problem import classes_of


def main(argv: list[str]) -> None:
    limit, rounds, paths = float(argv[0]), int(argv[1]), argv[2:]
    p = BnpParams(cut_rounds=rounds)
    for path in paths:
        inst = Instance.load(path)
        t0 = time.perf_counter()
        deadline = t0 + limit
        classes = classes_of(inst)
        pricer = Pricer(inst, classes, p.ng_size, deadline, p.pricing)
        pool = Pool()
        pool.add(seed_routes(inst, classes, None, deadline))
        node = root([c.count for c in classes])
        res = solve_node(inst, classes, pricer, pool, node, p, deadline)
        before, t1 = min(res.bound, trivial_bound(inst, classes)), time.perf_counter() - t0
        cuts: list = []
        info = {"cuts": 0, "cut_rounds": 0}
        res = BnpSolver.root_cuts(
            inst, classes, pricer, pool, node, p, deadline, lambda: -float("inf"), 0, res, cuts, info
        )
        print(
            json.dumps(
                {
                    "instance": inst.name,
                    "limit_s": limit,
                    "bound": before,
                    "seconds": round(t1, 1),
                    "bound_cuts": min(res.bound, before),
                    "seconds_cuts": round(time.perf_counter() - t0, 1),
                    "converged": res.converged,
                    **info,
                    "load_1min": round(os.getloadavg()[0], 2),
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
