"""``mrta compare A.sqlite B.sqlite``: the change in median gap and median time per solver and
set from a baseline store to a candidate one; exit 1 past a stated threshold (CI)."""

from __future__ import annotations

EXAMPLES = """examples:
  mrta compare baseline.sqlite results.sqlite
  mrta compare main.sqlite branch.sqlite --max-gap-increase 0.5 --max-time-ratio 2 --set tiny

Exit status: 0 when every change is within the thresholds given (or none is given), 1 when one
is past them (each listed), 2 on bad input."""


def register(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="compare two results stores (gap and time per solver and set)",
        description="Print, per instance set and solver variant, the median gap and median wall "
        "time in a baseline store A and a candidate store B over the instances both "
        "ran, and the change; exit 1 when a change is past --max-gap-increase or "
        "--max-time-ratio.",
        epilog=EXAMPLES,
    )
    p.add_argument("baseline", metavar="A.sqlite", help="baseline results store")
    p.add_argument("candidate", metavar="B.sqlite", help="candidate results store")
    p.add_argument(
        "--max-gap-increase",
        type=float,
        default=None,
        metavar="PP",
        help="fail when a median gap grows by more than PP percentage points (e.g. 0.5)",
    )
    p.add_argument(
        "--max-time-ratio",
        type=float,
        default=None,
        metavar="R",
        help="fail when a median time grows more than R-fold (e.g. 2)",
    )
    p.add_argument(
        "--time-floor",
        type=float,
        default=0.01,
        metavar="S",
        help="times below S seconds count as S in the time ratio (timer noise)",
    )
    p.add_argument("--set", action="append", default=None, metavar="NAME", help="only this set (repeatable)")
    p.set_defaults(func=run)


def run(args) -> int:
    import math

    from mrta_opt.bench import tables
    from mrta_opt.bench.compare import compare, table
    from mrta_opt.errors import InputError

    limits = (
        ("--max-gap-increase", args.max_gap_increase, 0.0),
        ("--max-time-ratio", args.max_time_ratio, 1.0),
        ("--time-floor", args.time_floor, 0.0),
    )
    for name, v, lo in limits:
        if v is not None and (not math.isfinite(v) or v < lo):
            raise InputError(name, f"expected a finite number >= {lo:g}, got {v!r}")
    cmp = compare(
        args.baseline,
        args.candidate,
        sets=args.set,
        max_gap_increase=args.max_gap_increase,
        max_time_ratio=args.max_time_ratio,
        time_floor=args.time_floor,
    )
    print(f"A: {args.baseline}: code {'; '.join(cmp.commits_a) or 'no runs'}")
    print(f"B: {args.candidate}: code {'; '.join(cmp.commits_b) or 'no runs'}")
    print(tables.text(table(cmp, args.time_floor)))
    if cmp.failures:
        print(f"mrta compare: {len(cmp.failures)} change(s) past the thresholds:")
        for f in cmp.failures:
            print(f"  FAILED: {f}")
        return 1
    if args.max_gap_increase is not None or args.max_time_ratio is not None:
        print("mrta compare: every change within the thresholds")
    return 0
