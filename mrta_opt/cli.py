"""``mrta`` command line. Each subcommand lives in :mod:`mrta_opt.commands` as a module with
``register(subparsers)``; bad input ends with one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from mrta_opt.errors import InputError

#: Subcommand modules, in the order ``mrta --help`` lists them.
COMMANDS = ("demo", "solvers", "solve", "evaluate", "generate", "import_vrplib", "bench", "report", "compare",
            "simulate", "train")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's real default in its help (None and off switches say nothing). In the
    description and the example epilog, paragraphs are wrapped but indented lines (examples,
    lists) and ``examples:`` headings are kept as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        import textwrap

        out = []
        for para in text.strip("\n").split("\n\n"):
            lines = para.splitlines()
            if any(ln.startswith("  ") or ln.endswith(":") for ln in lines):
                out.append("\n".join(indent + ln for ln in lines))
            else:
                out.append(textwrap.fill(" ".join(para.split()), width, initial_indent=indent,
                                         subsequent_indent=indent))
        return "\n\n".join(out)

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or isinstance(action.default, list) and not action.default:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, exit 2 (argparse's own code)
        self.exit(2, f"mrta: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from mrta_opt import __version__

    parser = _Parser(prog="mrta", description="Multi-robot task allocation toolkit. "
                                              "`mrta COMMAND --help` describes each command.")
    parser.add_argument("--version", action="version", version=f"mrta-opt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")
    for name in COMMANDS:
        module = f"mrta_opt.commands.{name}"
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"mrta: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:  # a missing optional package: one line, not a traceback
        print(f"mrta: error: {exc} (a package this needs is not installed here; the learned solvers "
              f"need the learned extra: pip install -c constraints.txt -e '.[learned]')", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `mrta ... | head`: the reader is gone, nothing left to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print("mrta: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
