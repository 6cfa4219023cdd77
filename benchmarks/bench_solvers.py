"""Per-solve latency of every available registered solver at fixed sizes (committed instances).

    .venv/bin/python -m pytest benchmarks/bench_solvers.py --benchmark-json=solvers.json

Anytime solvers (ortools, pyvrp, ga, pso, ...) use their whole budget by design, so their
figure is the time limit plus overhead; the constructive and exact solvers show real latency.
Each measured call goes through :func:`mrta_opt.solvers.run.solve` (evaluator included).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mrta_opt.errors import InputError
from mrta_opt.instance import Instance
from mrta_opt.solvers import registry
from mrta_opt.solvers.run import solve

ROOT = Path(__file__).resolve().parents[1] / "instances"
#: (label, instance file): one per size, n = 6, 12, 20, 50.
SIZES = (
    ("n6", "tiny/uniform-n6-m2-k3-s0.json"),
    ("n12", "small/uniform-n12-m3-k3-s0.json"),
    ("n20", "small/uniform-n20-m5-k3-s0.json"),
    ("n50", "mid/uniform-n50-m10-k3-s0.json"),
)
TIME_LIMIT = 2.0


def _solvers() -> list[str]:
    out = []
    for name in registry.names():
        try:
            registry.get(name)
        except InputError:
            continue
        out.append(name)
    return out


@pytest.mark.parametrize("size,path", SIZES, ids=[s for s, _ in SIZES])
@pytest.mark.parametrize("solver", _solvers())
def test_solve_latency(benchmark, solver, size, path):
    f = ROOT / path
    if not f.is_file():
        pytest.skip(f"{f} not generated")
    inst = Instance.load(f)
    s = registry.get(solver)
    reason = s.supports(inst)
    if reason is not None:
        pytest.skip(f"{solver} refuses {size}: {reason}")
    try:
        sol, _ = benchmark.pedantic(
            solve, args=(s, inst), kwargs={"time_limit": TIME_LIMIT, "seed": 0}, rounds=3, iterations=1
        )
    except InputError as exc:  # e.g. a plugin without its checkpoint
        pytest.skip(f"{solver} cannot run here: {exc}")
    assert sol.feasible
    benchmark.extra_info.update(n=inst.n, m=inst.m, time_limit=TIME_LIMIT, objective=sol.objective, optimal=sol.optimal)
