"""``python -m learned.experiments ...``: deprecated alias of ``python -m paper ...`` (run from
the checkout, which holds ``paper/``); same subcommands and options, one line on stderr."""

from __future__ import annotations

import importlib
import sys


def main(argv: list[str] | None = None) -> int:
    print(
        "learned.experiments is deprecated: run `python -m paper` from the checkout (same arguments)", file=sys.stderr
    )
    try:
        harness = importlib.import_module("paper.__main__")
    except ImportError:
        print(
            "error: the paper harness (paper/) is not importable here: run from the repository's root", file=sys.stderr
        )
        return 2
    return int(harness.main(argv))


if __name__ == "__main__":
    raise SystemExit(main())
