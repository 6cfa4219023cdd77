"""Benchmark cheap solvers on a committed instance folder and write the report (``mrta bench``
then ``mrta report``, from Python).

    python examples/bench_and_report.py --out /tmp/bench
    python examples/bench_and_report.py --tiny --out /tmp/bench   # 3 instances, 1 seed (the test)

The results store (resumable: a second run only adds missing jobs) and the report folder
(index.html, report.md, figures as PNG and PDF, tables as CSV and LaTeX) go under --out.
"""

import argparse
import os
import tempfile
from pathlib import Path

import csv

from mrta_opt import run_bench, write_report

ROOT = Path(__file__).resolve().parents[1]

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--instances", default=str(ROOT / "instances" / "tiny"), help="instance folder")
parser.add_argument("--out", help="folder for results.sqlite and report/ (default: a new temporary folder)")
parser.add_argument(
    "--tiny",
    action="store_true",
    default=bool(os.environ.get("MRTA_EXAMPLES_TINY")),
    help="tiny budget (also: MRTA_EXAMPLES_TINY=1)",
)
args = parser.parse_args()
out = Path(args.out or tempfile.mkdtemp(prefix="mrta-bench-"))
out.mkdir(parents=True, exist_ok=True)

# 1. The instances: a folder's files (the tiny set has certified optima in best_known.json, so
#    the report's gaps are to proven optima). --tiny keeps three of them.
files = sorted(p for p in Path(args.instances).glob("*.json") if p.name not in ("manifest.json", "best_known.json"))
instances = files[:3] if args.tiny else [args.instances]

# 2. The sweep: every (instance, solver, seed) job not yet in the store, run in this process.
#    Cheap solvers only: greedy and the auction are constructive, brute force proves tiny optima.
solvers = ["greedy", "auction", "brute-force"]
summary = run_bench(
    instances,
    solvers,
    seeds=range(1 if args.tiny else 3),
    time_limit=1.0 if args.tiny else 2.0,
    db=out / "results.sqlite",
)
print(summary.line())

# 3. The report: ranking by median gap, gaps by size, anytime curves, route maps.
report = write_report(out / "results.sqlite", out / "report", title="example: cheap solvers")
print(f"report: {report / 'index.html'} (and report.md)")
for table in sorted(report.glob("*-ranking.csv")):  # each table is also written as CSV (and LaTeX)
    print(f"{table.name}:")
    with open(table, newline="") as fh:
        for row in csv.DictReader(fh):
            print("  " + "  ".join(f"{k}={v}" for k, v in row.items() if k in ("rank", "solver", "median gap (%)")))
