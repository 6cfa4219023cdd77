"""``mrta`` command line. Each subcommand lives in :mod:`mrta_opt.commands` as a module with
``register(subparsers)``; bad input ends with one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from mrta_opt.errors import InputError

#: Subcommand modules, in the order ``mrta --help`` lists them.
COMMANDS = ("demo", "solvers", "solve", "evaluate", "generate", "import_vrplib", "bench", "report",
            "simulate", "train")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse's own code)
        self.exit(2, f"mrta: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mrta", description="Multi-robot task allocation toolkit.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        module = f"mrta_opt.commands.{name}"
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"mrta: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mrta: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
