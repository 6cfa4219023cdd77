"""Root bound and time of the column generation, numpy vs numba pricing (a measurement, not a test).

python benchmarks/pricing_root.py LIMIT_S BACKEND INSTANCE.json...   (one JSON line per instance)
"""

from __future__ import annotations

import json
import sys
import time

from mrta_opt.instance import Instance
from mrta_opt.solvers.colgen.cg import ColgenParams, colgen_bound


def main(argv: list[str]) -> None:
    limit, backend, paths = float(argv[0]), argv[1], argv[2:]
    for path in paths:
        inst = Instance.load(path)
        t0 = time.perf_counter()
        res = colgen_bound(inst, time_limit=limit, params=ColgenParams(pricing=backend))
        print(
            json.dumps(
                {
                    "instance": path,
                    "backend": backend,
                    "limit_s": limit,
                    "bound": res.value,
                    "converged": res.converged,
                    "lp": res.lp_value,
                    "seconds": round(time.perf_counter() - t0, 2),
                    "rounds": res.rounds,
                    "exact_rounds": res.exact_rounds,
                    "columns": res.columns,
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
