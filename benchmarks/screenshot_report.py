"""Screenshot an HTML report's first screen (headless Chromium, see mrta_opt/bench/browser.py).

    python benchmarks/screenshot_report.py REPORT_DIR -o reports/screenshots/demo.png

REPORT_DIR is a folder with index.html (``mrta demo`` writes mrta-demo/report). Exit 2 with
one line when the browser is not available here or REPORT_DIR has no index.html; exit 1 if
the page asked for anything outside the machine (each such URL is listed on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from mrta_opt.bench import browser

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("report", help="report folder (with index.html)")
    ap.add_argument("-o", "--out", required=True, help="PNG to write")
    ap.add_argument("--full-page", action="store_true", help="the whole page, not the first screen")
    args = ap.parse_args(argv)
    why = browser.missing()
    if why is not None:
        print(f"screenshot_report: {why}", file=sys.stderr)
        return 2
    if not (Path(args.report) / "index.html").is_file():
        print(f"screenshot_report: {args.report}: no index.html there", file=sys.stderr)
        return 2
    outside = browser.screenshot(args.report, args.out, full_page=args.full_page)
    for url in outside:
        print(f"screenshot_report: request left the machine: {url}", file=sys.stderr)
    print(f"screenshot_report: {args.report} -> {args.out}", file=sys.stderr)
    return 1 if outside else 0


if __name__ == "__main__":
    sys.exit(main())
