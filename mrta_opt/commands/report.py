"""``mrta report``: gap/latency report (report.md, index.html, PNG figures) from a results DB."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("report", help="write a gap/latency report (md, html, png) from a results DB")
    p.add_argument("--db", default="results.sqlite", help="results store (default results.sqlite)")
    p.add_argument("--out", required=True, help="report folder (replaced atomically)")
    p.add_argument("--title", default="mrta-opt benchmark report")
    p.add_argument("--no-bounds", action="store_true",
                   help="do not compute relaxation bounds for instances without a proven optimum")
    p.add_argument("--set", action="append", default=None, metavar="NAME",
                   help="only runs on this instance set (repeatable), e.g. --set mid --set cvrplib")
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.bench.report import write_report

    out = write_report(args.db, args.out, title=args.title, bounds=not args.no_bounds, sets=args.set)
    print(f"mrta report: {out / 'index.html'} ({out / 'report.md'})")
    return 0
