"""Episode bounds of dynamic scenarios: the static relaxation's column-generation bound against
the time-aware one (``colgen-timed``), and a feasible episode that follows a good static plan
(a measurement, not a test).

    python benchmarks/episode_bound.py LIMIT_S PYVRP_ITERATIONS [--timed-only] INSTANCE.json...   (one JSON line each)

Per instance: ``static`` / ``timed`` = (bound, converged, exact pricing rounds, seconds) of
:func:`mrta_opt.solvers.colgen.cg.colgen_bound` on the static relaxation / with ``timed=True``;
``plan`` = eq. 4 of PyVRP's plan of the static relaxation (``PYVRP_ITERATIONS`` iterations, seed
0; 0 skips it; ``--timed-only`` skips ``static``) and ``plan_episode`` = the return of the episode that follows it
(:class:`~mrta_opt.dynamic.policies.StaticPlanPolicy` with ``leave``): a policy's return, so
every valid episode bound is at least that.
"""

from __future__ import annotations

import json
import os
import sys
import time

from mrta_opt.dynamic.bound import static_relaxation
from mrta_opt.dynamic.policies import StaticPlanPolicy
from mrta_opt.dynamic.simulator import simulate
from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.cg import colgen_bound
from mrta_opt.solvers.run import solve


def main(argv: list[str]) -> None:
    limit, iterations, paths = float(argv[0]), int(argv[1]), argv[2:]
    kinds = (("static", False), ("timed", True))
    if paths and paths[0] == "--timed-only":
        kinds, paths = kinds[1:], paths[1:]
    for path in paths:
        inst = Instance.load(path)
        out: dict = {"instance": inst.name, "limit_s": limit}
        for key, timed in kinds:
            t0 = time.perf_counter()
            b = colgen_bound(inst if timed else static_relaxation(inst), time_limit=limit, timed=timed)
            out[key] = [round(b.value, 4), b.converged, b.exact_rounds, round(time.perf_counter() - t0, 1)]
        if iterations > 0:
            static = static_relaxation(inst)
            sol, _ = solve("pyvrp", static, time_limit=600, seed=0, params={"max_iterations": iterations})
            out["plan"] = round(sol.objective, 4)
            out["plan_episode"] = round(simulate(inst, StaticPlanPolicy(sol.routes, leave=True)).return_, 4)
        out["load_1min"] = round(os.getloadavg()[0], 2)
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
