"""CI comparison: every available static solver on instances/tiny + instances/small at a short
time limit, a report, and a non-zero exit on any integrity failure (an infeasible plan, the
exact solvers disagreeing on a proven optimum, a run beating a proven optimum).

    python -m mrta_opt.bench.ci [--out reports/ci] [--time-limit 1] [--workers N]

Budget: jobs × time limit / workers (printed before the run), e.g. 20 instances × 10 solvers
× 1 s / 2 workers ≈ 100 s plus start-up.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from mrta_opt.bench.executors import make_executor
from mrta_opt.bench.jobs import load_instances, make_jobs
from mrta_opt.bench.report import collect, gap_text, ranking_text, render, write_dir
from mrta_opt.bench.runner import RunSummary, available_solvers, run_jobs
from mrta_opt.bench.store import Store
from mrta_opt.errors import InputError

DEFAULT_SETS = ("tiny", "small")


def find_instances(name: str) -> Path:
    """``instances/NAME`` under the working directory, else the one next to the package (a
    source checkout or editable install run from anywhere), else package data
    ``mrta_opt/data/instances/NAME`` (where a wheel would ship the tiny set)."""
    pkg = Path(__file__).resolve().parents[1]
    for base in (Path.cwd() / "instances", pkg.parent / "instances", pkg / "data" / "instances"):
        if (base / name).is_dir():
            return base / name
    raise InputError("--instances", f"no instances/{name} folder in {Path.cwd()} or next to the mrta_opt package")


@dataclass
class Comparison:
    summary: RunSummary
    failures: list[str]
    ranking: str
    gaps: str
    out: Path


def run_comparison(
    instance_dirs: Sequence[Path],
    solvers: Sequence[str],
    *,
    time_limit: float,
    seeds: Sequence[int],
    db: Path,
    out: Path,
    workers: int | None = None,
    executor: str = "local",
    fresh: bool = True,
    title: str = "mrta-opt comparison",
    bounds: bool = False,
    log=print,
) -> Comparison:
    refs = load_instances(list(instance_dirs))
    jobs = make_jobs(refs, list(solvers), list(seeds), time_limit)
    ex = make_executor(executor, workers)
    log(
        f"{len(refs)} instances × {len(solvers)} solvers × {len(seeds)} seeds = {len(jobs)} jobs at "
        f"{time_limit:g} s on {ex.workers} workers: at most ~{len(jobs) * time_limit / ex.workers:.0f} s "
        f"of solver time ({', '.join(solvers)})"
    )
    if fresh:
        for suffix in ("", "-journal", "-wal", "-shm"):
            Path(str(db) + suffix).unlink(missing_ok=True)
    try:
        with Store(db) as store:
            summary = run_jobs(jobs, store, ex)
            data = collect(store, bounds=bounds)
            write_dir(out, render(store, data, title), db)
    finally:
        ex.close()
    return Comparison(summary=summary, failures=data.failures, ranking=ranking_text(data), gaps=gap_text(data), out=out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mrta_opt.bench.ci", description=__doc__.split("\n\n")[0])
    p.add_argument("--instances", nargs="+", default=None, help="instance folders (default: tiny, small)")
    p.add_argument("--solvers", default="all", help="comma-separated names or 'all' (default)")
    p.add_argument("--time-limit", type=float, default=1.0, help="seconds per solve (default 1)")
    p.add_argument("--workers", type=int, default=None, help="default: CPU count")
    p.add_argument("--out", default="reports/ci", help="report folder (default reports/ci)")
    p.add_argument("--db", default=None, help="results store (default OUT/../ci-results.sqlite, recreated)")
    args = p.parse_args(argv)
    try:
        dirs = [Path(d) for d in args.instances] if args.instances else [find_instances(s) for s in DEFAULT_SETS]
        solvers = available_solvers() if args.solvers == "all" else [s.strip() for s in args.solvers.split(",")]
        if not solvers:
            raise InputError("--solvers", "no solver is available")
        out = Path(args.out)
        db = Path(args.db) if args.db else out.parent / f"{out.name}-results.sqlite"
        res = run_comparison(
            dirs,
            solvers,
            time_limit=args.time_limit,
            seeds=[0],
            db=db,
            out=out,
            workers=args.workers,
            title="mrta-opt CI comparison",
        )
    except InputError as exc:
        print(f"mrta ci: error: {exc}", file=sys.stderr)
        return 2
    print(res.summary.line())
    print(res.ranking)
    print(f"report: {res.out / 'index.html'}; results: {db}")
    if res.failures:
        print(f"{len(res.failures)} integrity failures:", file=sys.stderr)
        for f in res.failures:
            print(f"  {f}", file=sys.stderr)
        return 1
    print("integrity: ok (all plans feasible, exact solvers agree, nothing beats a proven optimum)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
