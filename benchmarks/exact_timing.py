"""Time-to-optimality of the exact solvers (milp, cpsat); prints markdown tables.

    .venv/bin/python benchmarks/exact_timing.py [--parts b,sym,a] [--log results.jsonl]
    .venv/bin/python benchmarks/exact_timing.py --report results.jsonl   # tables from a log

(a) CVRPLIB instances with n <= 22: optimal distance vs the published optimum, and time.
(b) ``uniform`` instances (mrta_opt.generate), K = 3: median / max time to proven optimality.
(sym) identical-robot symmetry breaking on / off (cpsat, and milp's arc formulation).
Every run is appended to the log as one JSON line as soon as it finishes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mrta_opt.evaluator import evaluate_indices  # noqa: E402
from mrta_opt.generate import generate  # noqa: E402
from mrta_opt.solvers.exact_cpsat import CpSatSolver  # noqa: E402
from mrta_opt.solvers.milp import MilpSolver  # noqa: E402
from tests.solvers.cvrp_helper import cvrp_instance  # noqa: E402

CVRPLIB = ROOT / "instances" / "cvrplib" / "vrplib"
CVRP_NAMES = ["P-n16-k8", "P-n19-k2", "P-n20-k2", "P-n21-k2", "P-n22-k2", "P-n22-k8", "E-n22-k4", "E-n23-k3"]
SIZES = [(8, 3), (12, 3), (16, 4), (20, 5)]
SOLVERS = {"milp": MilpSolver, "cpsat": CpSatSolver}


def run_one(solver: str, inst, time_limit: float, params=None) -> dict:
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = SOLVERS[solver]().solve(inst, time_limit=time_limit, seed=0, params=params)
    secs = time.perf_counter() - t0
    ev = evaluate_indices(inst, res.routes)
    return {
        "solver": solver,
        "instance": inst.name,
        "seconds": round(secs, 3),
        "optimal": res.optimal,
        "objective": ev.objective,
        "distance": ev.distance,
        "served": ev.tasks_served,
        "n": inst.n,
        "bound": res.bound,
        "feasible": ev.feasible,
        "info": {k: v for k, v in res.info.items() if isinstance(v, (int, float, str, bool))},
    }


def part_b(log, time_limit: float, seeds: int, solvers) -> None:
    for n, m in SIZES:
        for seed in range(seeds):
            inst = generate("uniform", n=n, m=m, seed=seed)
            for solver in solvers:
                log({"part": "b", "size": f"n={n} m={m}", "seed": seed, **run_one(solver, inst, time_limit)})


def part_a(log, time_limit: float, solvers) -> None:
    for name in CVRP_NAMES:
        inst, cost = cvrp_instance(CVRPLIB / f"{name}.vrp")
        for solver in solvers:
            log({"part": "a", "published": cost, **run_one(solver, inst, time_limit)})


def part_sym(log, time_limit: float) -> None:
    for name in ("P-n16-k8", "P-n22-k8"):
        inst, cost = cvrp_instance(CVRPLIB / f"{name}.vrp")
        for sym in (True, False):
            log(
                {
                    "part": "sym",
                    "published": cost,
                    "symmetry_breaking": sym,
                    **run_one("cpsat", inst, time_limit, {"symmetry_breaking": sym}),
                }
            )
            log(
                {
                    "part": "sym",
                    "published": cost,
                    "symmetry_breaking": sym,
                    "variant": "milp-arcs",
                    **run_one("milp", inst, time_limit, {"symmetry_breaking": sym, "formulation": "arcs"}),
                }
            )


def report(rows: list[dict]) -> str:
    out = []
    a = [r for r in rows if r["part"] == "a"]
    if a:
        out += [
            "## (a) CVRPLIB, exact optimum vs published",
            "",
            "| instance | n | published | solver | distance | served | optimal | seconds |",
            "|---|---|---|---|---|---|---|---|",
        ]
        out += [
            f"| {r['instance']} | {r['n']} | {r['published']} | {r['solver']} | {r['distance']:.0f} | "
            f"{r['served']}/{r['n']} | {r['optimal']} | {r['seconds']:.2f} |"
            for r in a
        ]
        out.append("")
    b = [r for r in rows if r["part"] == "b"]
    if b:
        out += [
            "## (b) uniform, K=3: seconds to proven optimality",
            "",
            "| size | solver | proven | median s | max s |",
            "|---|---|---|---|---|",
        ]
        for size in dict.fromkeys(r["size"] for r in b):
            for solver in SOLVERS:
                rs = [r for r in b if r["size"] == size and r["solver"] == solver]
                if rs:
                    secs = [r["seconds"] for r in rs]
                    out.append(
                        f"| {size} | {solver} | {sum(r['optimal'] for r in rs)}/{len(rs)} | "
                        f"{statistics.median(secs):.2f} | {max(secs):.2f} |"
                    )
        out.append("")
    s = [r for r in rows if r["part"] == "sym"]
    if s:
        out += [
            "## identical-robot symmetry breaking",
            "",
            "| instance | solver | symmetry breaking | optimal | distance | seconds |",
            "|---|---|---|---|---|---|",
        ]
        out += [
            f"| {r['instance']} | {r.get('variant', r['solver'])} | {r['symmetry_breaking']} | {r['optimal']} | "
            f"{r['distance']:.0f} | {r['seconds']:.2f} |"
            for r in s
        ]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="b,sym,a")
    ap.add_argument("--log", default="exact_timing.jsonl")
    ap.add_argument("--time-limit-a", type=float, default=120.0)
    ap.add_argument("--time-limit-b", type=float, default=120.0)
    ap.add_argument("--time-limit-sym", type=float, default=60.0)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--solvers", default="milp,cpsat")
    ap.add_argument("--report", help="only print the tables of an existing log")
    args = ap.parse_args()
    if args.report:
        print(report([json.loads(x) for x in Path(args.report).read_text().splitlines() if x.strip()]))
        return
    rows: list[dict] = []

    def log(row: dict) -> None:
        rows.append(row)
        with open(args.log, "a") as fh:
            fh.write(json.dumps(row) + "\n")

    for part in args.parts.split(","):
        solvers = args.solvers.split(",")
        {
            "a": lambda solvers=solvers: part_a(log, args.time_limit_a, solvers),
            "b": lambda solvers=solvers: part_b(log, args.time_limit_b, args.seeds, solvers),
            "sym": lambda: part_sym(log, args.time_limit_sym),
        }[part]()
    print(report(rows))


if __name__ == "__main__":
    main()
