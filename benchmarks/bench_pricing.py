"""One exact pricing round (every robot class), numpy vs numba labelling, at the root LP duals
after a fixed number of column-generation rounds (``pricing_problems.root_problem``).

    .venv/bin/python -m pytest benchmarks/bench_pricing.py --benchmark-json=pricing.json

``extra_info`` records the labels created and whether the round finished (a round that meets
``DEADLINE_S`` or the label limit proves nothing; its time is then the time to give up). The
numba kernels are compiled (or loaded from the cache) before timing.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from pricing_problems import root_problem  # noqa: E402

DEADLINE_S = 120.0
_PROBLEMS: dict = {}


def _problem(n, m):
    if (n, m) not in _PROBLEMS:
        _PROBLEMS[n, m] = root_problem(n, m, k=3, seed=0)
    return _PROBLEMS[n, m]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("n,m", [(20, 8), (40, 8), (100, 20)])
def test_exact_pricing_round(benchmark, n, m, backend):
    if backend == "numba":  # compile / load the kernels outside the timing
        wp, wy, wm, wn = _problem(20, 8)
        wp.backend = "numba"
        wp.price(wy, wm, wn, exact=True, beam=None, max_columns=20, deadline=float("inf"), max_labels=3_000_000)
    pricer, y, master, node = _problem(n, m)
    pricer.backend = backend
    out = {}

    def run():
        pricer.cost[:] = 0  # the same class order every round
        out["r"] = pricer.price(
            y,
            master,
            node,
            exact=True,
            beam=None,
            max_columns=20,
            deadline=time.perf_counter() + DEADLINE_S,
            max_labels=3_000_000,
        )

    benchmark.pedantic(run, rounds=1, iterations=1)
    r = out["r"]
    benchmark.extra_info.update(
        finished=r is not None,
        labels=None if r is None else r.labels,
        upper=None if r is None else [float(v) for v in r.upper],
    )
