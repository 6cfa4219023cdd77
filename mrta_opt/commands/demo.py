"""``mrta demo``: the README's main job — a small solver comparison on the embedded tiny set,
into ./mrta-demo/results.sqlite with its report in ./mrta-demo/report/."""

from __future__ import annotations

from pathlib import Path

from mrta_opt.commands import options

#: Solvers the demo compares, those available here (exact, VRP, heuristics, market-based).
DEMO_SOLVERS = ("milp", "cpsat", "pyvrp", "ortools", "greedy", "auction")


EXAMPLES = """examples:
  mrta demo
  mrta demo --time-limit 2 --solvers milp,greedy -o /tmp/demo --check"""


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="compare solvers on the bundled tiny set and write a report",
        description="The README's main job: compare solvers on the bundled tiny set (certified "
        "optima), print the ranking and gaps, and write results.sqlite and "
        "report/ under the output folder.",
        epilog=EXAMPLES,
    )
    p.add_argument("-o", "--out", default="mrta-demo", metavar="DIR", help="folder for results.sqlite and report/")
    p.add_argument("--instances", default=None, help="instance folder (default: the bundled instances/tiny)")
    p.add_argument("--time-limit", type=float, default=1.0, help="seconds per solve")
    options.add_seeds(p, default="0")
    p.add_argument("--workers", type=int, default=None, help="parallel jobs (default: CPU count)")
    p.add_argument("--solvers", default=None, help=f"comma-separated (default: {','.join(DEMO_SOLVERS)})")
    p.add_argument(
        "--check",
        action="store_true",
        help="exit 1 on integrity failures (the CI comparison, python -m mrta_opt.bench.ci, always does)",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.bench.ci import find_instances, run_comparison
    from mrta_opt.bench.runner import available_solvers
    from mrta_opt.errors import InputError
    from mrta_opt.fields import time_limit

    time_limit(args.time_limit, "--time-limit")
    inst_dir = Path(args.instances) if args.instances else find_instances("tiny")
    have = set(available_solvers())
    wanted = [s.strip() for s in args.solvers.split(",")] if args.solvers else list(DEMO_SOLVERS)
    solvers = [s for s in wanted if s in have]
    if not solvers:
        raise InputError("--solvers", f"none of {', '.join(wanted)} is available here")
    missing = [s for s in wanted if s not in have]
    if missing:
        print(f"mrta demo: skipping unavailable solvers: {', '.join(missing)}")
    out = Path(args.out)
    res = run_comparison(
        [inst_dir],
        solvers,
        time_limit=args.time_limit,
        seeds=options.seeds(args),
        db=out / "results.sqlite",
        out=out / "report",
        workers=args.workers,
        title="mrta-opt demo: solvers on the tiny set",
        log=lambda s: print(f"mrta demo: {s}"),
    )
    print(f"mrta demo: {res.summary.line()}")
    print()
    print(res.ranking)
    print()
    print(res.gaps)
    print()
    if res.failures:
        print(f"mrta demo: {len(res.failures)} INTEGRITY FAILURES (see the report):")
        for f in res.failures:
            print(f"  {f}")
    print(f"mrta demo: report {res.out / 'index.html'} (and report.md); results {out / 'results.sqlite'}")
    return 1 if res.failures and args.check else 0
