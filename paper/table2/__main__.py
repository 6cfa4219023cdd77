"""``python -m paper.table2 [--budget NAME] [--out DIR] [--runs-dir DIR] [--root DIR] [--jobs N] [--claims]``:
Table 2 alone (``python -m paper`` builds it with the rest of the report)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

from mrta_opt.errors import InputError
from paper.budget import get
from paper.table2 import claim_rows, run


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m paper.table2", description=__doc__.splitlines()[0])
    ap.add_argument("--budget", default="paper")
    ap.add_argument(
        "--root",
        default=".",
        help="the checkout the table is built in: its instances/ and reports/full (default: the current directory)",
    )
    ap.add_argument("--out", default=None, help="report folder (default: <root>/reports/paper)")
    ap.add_argument("--runs-dir", default=None)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--claims", action="store_true", help="print the claim rows as JSON")
    a = ap.parse_args(argv)
    out = a.out if a.out is not None else str(Path(a.root) / "reports" / "paper")
    try:
        budget: Any = get(a.budget)
        run(budget, out, a.jobs, runs_dir=a.runs_dir, root=a.root)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if a.claims:
        print(json.dumps(claim_rows(out), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
