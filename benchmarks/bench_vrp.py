"""Quality of the two VRP-solver adapters (``ortools``, ``pyvrp``) against time.

Two parts:
- CVRPLIB (A-n32-k5, P-n50-k7, E-n51-k5, A-n80-k10): distance of the plan and its gap to the
  published optimum (the ``.sol`` cost), median over seeds, per time limit;
- random K = 3 allocation instances (generator family ``uniform``, n = 50, m = 10): objective
  (eq. 4) per time limit, median over seeds.

Run as a script (long: about limits x seeds x instances x solvers seconds)::

    .venv/bin/python benchmarks/bench_vrp.py --limits 1 5 30 --seeds 0 1 2 --out bench_vrp.json

or under pytest-benchmark for a quick speed figure (one short solve per solver):
``.venv/bin/python -m pytest benchmarks/bench_vrp.py --benchmark-only``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import pytest

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.io import write_json
from mrta_opt.solvers import registry
from mrta_opt.vrplib_import import import_vrplib, read_vrplib_solution

CVRPLIB = Path(__file__).resolve().parents[1] / "instances" / "cvrplib" / "vrplib"
CVRP_NAMES = ("A-n32-k5", "P-n50-k7", "E-n51-k5", "A-n80-k10")
SOLVERS = ("ortools", "pyvrp")


def _cvrp_rows(solver: str, limits, seeds, names=CVRP_NAMES):
    rows = []
    for name in names:
        inst = import_vrplib(CVRPLIB / f"{name}.vrp")
        _, best = read_vrplib_solution(CVRPLIB / f"{name}.sol")
        for limit in limits:
            dists, walls, cpus = [], [], []
            for seed in seeds:
                s = registry.get(solver)
                t0, c0 = time.perf_counter(), time.process_time()
                res = s.solve(inst, time_limit=limit, seed=seed)
                walls.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
                ev = evaluate_indices(inst, res.routes)
                # A plan leaving a customer out is not a CVRP solution: count it as missing.
                dists.append(ev.distance if ev.feasible and ev.tasks_served == inst.n else float("inf"))
            med = statistics.median(dists)
            rows.append(
                {
                    "part": "cvrplib",
                    "solver": solver,
                    "instance": name,
                    "limit_s": limit,
                    "distances": dists,
                    "median_distance": med,
                    "optimum": best,
                    "median_gap": (med - best) / best,
                    "max_wall_s": max(walls),
                    "median_cpu_s": statistics.median(cpus),
                }
            )
            print(_fmt(rows[-1]), flush=True)
    return rows


def _random_rows(solver: str, limits, seeds, instance_seeds=(0, 1, 2)):
    from mrta_opt.generate import generate

    rows = []
    for iseed in instance_seeds:
        inst = generate("uniform", n=50, m=10, k=3, seed=iseed)
        for limit in limits:
            vals, walls, cpus = [], [], []
            for seed in seeds:
                s = registry.get(solver)
                t0, c0 = time.perf_counter(), time.process_time()
                res = s.solve(inst, time_limit=limit, seed=seed)
                walls.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
                ev = evaluate_indices(inst, res.routes)
                vals.append(ev.objective if ev.feasible else float("-inf"))
            rows.append(
                {
                    "part": "random",
                    "solver": solver,
                    "instance": inst.name,
                    "limit_s": limit,
                    "objectives": vals,
                    "median_objective": statistics.median(vals),
                    "max_wall_s": max(walls),
                    "median_cpu_s": statistics.median(cpus),
                }
            )
            print(_fmt(rows[-1]), flush=True)
    return rows


def _fmt(row: dict) -> str:
    if row["part"] == "cvrplib":
        return (
            f"{row['solver']:8s} {row['instance']:10s} {row['limit_s']:>5g}s  median {row['median_distance']:g} "
            f"(opt {row['optimum']:g}, gap {100 * row['median_gap']:.2f}%)  runs {row['distances']}  "
            f"max wall {row['max_wall_s']:.2f}s cpu {row['median_cpu_s']:.2f}s"
        )
    return (
        f"{row['solver']:8s} {row['instance']:24s} {row['limit_s']:>5g}s  median objective "
        f"{row['median_objective']:.3f}  runs {[round(v, 3) for v in row['objectives']]}  "
        f"max wall {row['max_wall_s']:.2f}s cpu {row['median_cpu_s']:.2f}s"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    ap.add_argument("--limits", nargs="+", type=float, default=[1.0, 5.0, 30.0])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--parts", nargs="+", default=["cvrplib", "random"], choices=["cvrplib", "random"])
    ap.add_argument("--out", type=Path, default=None, help="write all rows as JSON (atomically)")
    args = ap.parse_args(argv)
    rows = []
    for solver in args.solvers:
        if "cvrplib" in args.parts:
            rows += _cvrp_rows(solver, args.limits, args.seeds)
        if "random" in args.parts:
            rows += _random_rows(solver, args.limits, args.seeds)
    if args.out is not None:
        clean = lambda v: None if isinstance(v, float) and v in (float("inf"), float("-inf")) else v  # noqa: E731
        rows = [{k: [clean(x) for x in v] if isinstance(v, list) else clean(v) for k, v in r.items()} for r in rows]
        write_json(args.out, {"format": "mrta-bench-vrp/1", "rows": rows})
    return 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_bench_cvrp_a32_short(benchmark, solver):
    """Wall time of one 1-second solve of A-n32-k5 (model build included); asserts feasibility."""
    inst = import_vrplib(CVRPLIB / "A-n32-k5.vrp")
    s = registry.get(solver)
    res = benchmark.pedantic(lambda: s.solve(inst, time_limit=1.0, seed=0), rounds=1, iterations=1)
    ev = evaluate_indices(inst, res.routes)
    assert ev.feasible and ev.tasks_served == inst.n


if __name__ == "__main__":
    raise SystemExit(main())
