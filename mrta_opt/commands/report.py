"""``mrta report``: gap/latency report (report.md, index.html, PNG figures) from a results DB."""

from __future__ import annotations


EXAMPLES = """examples:
  mrta report --db results.sqlite -o reports/small
  mrta report --db reports/full/results.sqlite -o /tmp/mid --set mid --no-bounds"""


def register(sub) -> None:
    p = sub.add_parser(
        "report",
        help="write a gap/latency report (md, html, png) from a results DB",
        description="Write report.md, a self-contained index.html and the figures from a results "
        "store: integrity checks, ranking, gaps to certified/proven/best-known "
        "references, latency, dynamic episodes. The folder is replaced atomically.",
        epilog=EXAMPLES,
    )
    p.add_argument("--db", default="results.sqlite", help="results store")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="report folder (replaced atomically)")
    p.add_argument("--title", default="mrta-opt benchmark report")
    p.add_argument(
        "--no-bounds",
        action="store_true",
        help="do not compute relaxation or column-generation bounds for instances without a "
        "proven optimum (cached column-generation bounds are still used)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="NAME",
        help="only runs on this instance set (repeatable), e.g. --set mid --set cvrplib",
    )
    p.set_defaults(func=run)


def plan(db: str, *, bounds: bool, sets: list[str] | None) -> str:
    """What the report is about to compute, from a few cheap queries on the store."""
    from mrta_opt.bench.store import Store

    with Store(db, readonly=True) as store:  # a report never writes to the store it reads
        where, args = (f"WHERE instance_set IN ({','.join('?' * len(sets))})", sets) if sets else ("", [])
        runs, insts = store.conn.execute(
            f"SELECT COUNT(*), COUNT(DISTINCT instance_sha256) FROM runs {where}", args
        ).fetchone()
        unproven = store.conn.execute(
            "SELECT COUNT(DISTINCT instance_sha256) FROM runs WHERE instance_sha256 NOT IN "
            "(SELECT instance_sha256 FROM runs WHERE optimal = 1) AND instance_sha256 NOT IN "
            "(SELECT instance_sha256 FROM bounds)"
        ).fetchone()[0]
    what = f"{runs} runs on {insts} instances"
    if bounds and unproven:
        what += (
            f"; relaxation and column-generation bounds for {unproven} instances without a proven optimum "
            f"or a cached bound (up to 60 s each, 15 min in all, cached in the store; --no-bounds skips)"
        )
    return what + "; references, gaps, latency, figures"


def run(args) -> int:
    import sys
    from pathlib import Path

    from mrta_opt.bench.report import check_report_dir, write_report
    from mrta_opt.errors import InputError

    check_report_dir(Path(args.out), args.db)  # a folder holding the store is never replaced
    if not Path(args.db).is_file():
        raise InputError("--db", f"{args.db}: no such results store")
    print(f"mrta report: computing {plan(args.db, bounds=not args.no_bounds, sets=args.set)}", file=sys.stderr)
    out = write_report(args.db, args.out, title=args.title, bounds=not args.no_bounds, sets=args.set)
    print(f"mrta report: {out / 'index.html'} ({out / 'report.md'})")
    return 0
