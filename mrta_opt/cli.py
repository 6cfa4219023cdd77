"""``mrta`` command line. Each subcommand lives in :mod:`mrta_opt.commands` as a module with
``register(subparsers)``; bad input ends with one line on stderr and exit status 2."""

from __future__ import annotations

import argparse
import errno
import importlib
import importlib.util
import os
import sys

from mrta_opt.errors import InputError

#: Subcommand modules, in the order ``mrta --help`` lists them.
COMMANDS = (
    "demo",
    "solvers",
    "solve",
    "evaluate",
    "generate",
    "import_vrplib",
    "bench",
    "report",
    "compare",
    "simulate",
    "train",
)
#: Commands from the extras branch (plot, export), after the core ones.
COMMANDS += ("plot", "export")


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
                out.append(
                    textwrap.fill(" ".join(para.split()), width, initial_indent=indent, subsequent_indent=indent)
                )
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

    parser = _Parser(
        prog="mrta", description="Multi-robot task allocation toolkit. `mrta COMMAND --help` describes each command."
    )
    parser.add_argument("--version", action="version", version=f"mrta-opt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")
    for name in COMMANDS:
        module = f"mrta_opt.commands.{name}"
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module).register(sub)
    return parser


#: errno values that mean "this output cannot be written" rather than a missing input.
_WRITE_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EIO, errno.ENAMETOOLONG}
)


def os_error_line(exc: OSError) -> str:
    """One line for an OSError that escaped a command (disk full mid-run, permission denied):
    ``PATH: cannot write (No space left on device)``."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    name = exc.filename if exc.filename is not None else exc.filename2
    where = f"{os.fsdecode(name) if isinstance(name, bytes) else name}: " if name is not None else ""
    line = f"{where}cannot write ({reason})" if exc.errno in _WRITE_ERRNOS else f"{where}{reason}"
    return line.encode("utf-8", "backslashreplace").decode("utf-8")  # a non-UTF-8 name prints too


def _sqlite_disk_error(exc: BaseException) -> str | None:
    """The message of a SQLite error that means the store cannot be written (disk full,
    read-only, cannot open), else None: other database errors are bugs and stay tracebacks."""
    if type(exc).__module__ != "sqlite3":
        return None
    text = str(exc)
    words = ("full", "readonly", "read-only", "unable to open", "disk i/o", "out of memory")
    return text if any(w in text.lower() for w in words) else None


def _quiet_stdout() -> bool:
    """Flush stdout; when that fails, drop what is left in its buffer (it cannot be written) so
    the exit is quiet, and say so (True: stdout is the file that could not be written)."""
    try:
        sys.stdout.flush()
        return False
    except (OSError, ValueError):
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return True


class _NamedStdout:
    """``sys.stdout`` for the length of :func:`main`, so an OSError in writing it (``> /dev/full``)
    names ``<stdout>`` in the one-line error; everything else goes to the real stream."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def _named(self, call, *args):
        try:
            return call(*args)
        except OSError as exc:
            if exc.filename is None and not isinstance(exc, BrokenPipeError):
                exc.filename = "<stdout>"
            raise

    def write(self, text: str) -> int:
        return self._named(self._stream.write, text)

    def flush(self) -> None:
        self._named(self._stream.flush)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    stdout = sys.stdout
    if stdout is not None:
        sys.stdout = _NamedStdout(stdout)  # type: ignore[assignment]
    try:
        return _main(argv)
    finally:
        if isinstance(sys.stdout, _NamedStdout):
            sys.stdout = stdout


def _main(argv: list[str] | None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # `mrta solve ... > /dev/full`: the output is lost, say so here (not at exit)
        return status
    except InputError as exc:
        print(f"mrta: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:  # a missing optional package: one line, not a traceback
        print(
            f"mrta: error: {exc} (a package this needs is not installed here; the learned solvers "
            f"need the learned extra: pip install -c constraints.txt -e '.[learned]')",
            file=sys.stderr,
        )
        return 2
    except BrokenPipeError:  # `mrta ... | head`: the reader is gone, nothing left to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        print("mrta: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # disk full, permission denied, ... in any command: one line, exit 2
        if _quiet_stdout() and exc.filename is None and exc.filename2 is None:
            exc.filename = "<stdout>"
        print(f"mrta: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:
        line = _sqlite_disk_error(exc)
        if line is None:
            raise
        _quiet_stdout()
        print(f"mrta: error: results store: cannot write ({line})", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
