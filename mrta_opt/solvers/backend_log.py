"""Where a back-end's own log goes when a solver's ``log`` parameter is on: standard error.

Solvers never print on standard output (``mrta solve`` without ``-o`` writes the solution
there); with ``log = False`` (the default) every back-end stays silent. ``mrta solve
--verbose`` sets ``log`` for the solvers that have it.
"""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator


def stderr_line(line: str) -> None:
    """One log line (no newline at its end) on stderr: the CP-SAT log callback."""
    print(line, file=sys.stderr, flush=True)


def stderr_text(text: str) -> None:
    """Log text as the back-end wrote it (its own newlines) on stderr: HiGHS's logging callback."""
    sys.stderr.write(text)
    sys.stderr.flush()


@contextlib.contextmanager
def logger_to_stderr(name: str, enabled: bool) -> Iterator[None]:
    """While ``enabled``: the records of logger ``name`` go to a stderr handler of their own
    and not up to its parents (PyVRP's ``pyvrp`` logger has a handler on stdout, added at its
    import). Off: nothing changes."""
    if not enabled:
        yield
        return
    logger = logging.getLogger(name)
    handler = logging.StreamHandler(sys.stderr)
    saved = logger.propagate, logger.level
    logger.addHandler(handler)
    logger.propagate = False
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.propagate, logger.level = saved


def absl_info_to_stderr() -> None:
    """Let OR-Tools' C++ INFO lines (absl logging: the routing ``log_search`` log) reach stderr.

    Once any CP-SAT solve has run in the process, absl shows only errors on stderr, so the
    routing log would vanish; this lowers that threshold for the rest of the process. Only the
    logs a caller switched on write INFO lines, so the solvers stay silent by default."""
    from ortools.init.python import init

    flags = init.CppFlags()
    flags.stderrthreshold = 0
    flags.log_prefix = True
    init.CppBridge.set_flags(flags)
