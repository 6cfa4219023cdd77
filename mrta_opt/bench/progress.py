"""What a sweep says while it runs: the job count and a time estimate before it starts, and,
when stderr is not a terminal (CI, a log file, ``nohup``), a progress line every
``every_s`` seconds or every tenth of the jobs (at most one per ``min_gap_s``) instead of a
progress bar."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, TextIO

#: Seconds between progress lines off a terminal.
EVERY_S = 30.0
#: A tenth of the jobs done prints a line early, but not sooner than this after the last one.
MIN_GAP_S = 5.0


def plan_line(*, total: int, stored: int, time_limit: float, workers: int, dynamic: int = 0) -> str:
    """``120 jobs (30 already stored, 90 to run) at 5 s on 2 workers: at most ~225 s of solver time``.

    The estimate is the worst case of static solves (each uses its whole limit, workers busy
    all the time); many solvers stop earlier. A dynamic episode's limit is per round, so
    episodes are counted apart and not estimated."""
    todo = total - stored
    head = f"{total} jobs ({stored} already stored, {todo} to run)"
    if todo <= 0:
        return f"{head}: nothing to run"
    static = todo - dynamic
    parts = []
    if static > 0:
        parts.append(
            f"at most ~{_duration(static * time_limit / max(1, workers))} of solver time "
            f"({static} solves × {time_limit:g} s / {workers} worker{'s' * (workers != 1)})"
        )
    if dynamic > 0:
        parts.append(f"{dynamic} dynamic episodes at {time_limit:g} s per round (not estimated)")
    return f"{head}: " + "; ".join(parts)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class Heartbeat:
    """Called once per finished job; prints ``mrta bench: 45/90 jobs done (2 errors), 3 min
    elapsed, ~3 min left`` when ``every_s`` seconds have passed since the last line, or
    ``every_jobs`` jobs and at least ``min_gap_s`` seconds. The last job prints nothing (the
    run's summary line follows)."""

    def __init__(
        self,
        total: int,
        *,
        every_s: float = EVERY_S,
        every_jobs: int | None = None,
        min_gap_s: float = MIN_GAP_S,
        prefix: str = "mrta bench",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.total = total
        self.every_s = every_s
        self.min_gap_s = min_gap_s
        self.every_jobs = every_jobs if every_jobs is not None else max(1, total // 10)
        self.prefix = prefix
        self.stream = stream
        self.clock = clock
        self.start = self.last = clock()
        self.done = self.last_done = self.errors = 0

    def __call__(self, status: str | None = None, *_: Any) -> None:
        self.done += 1
        self.errors += status == "error"
        now = self.clock()
        since = now - self.last
        if self.done >= self.total or not (
            since >= self.every_s or (self.done - self.last_done >= self.every_jobs and since >= self.min_gap_s)
        ):
            return
        self.last, self.last_done = now, self.done
        elapsed = now - self.start
        left = elapsed / self.done * (self.total - self.done)
        errs = f" ({self.errors} error{'s' * (self.errors != 1)})" if self.errors else ""
        print(
            f"{self.prefix}: {self.done}/{self.total} jobs done{errs}, {_duration(elapsed)} elapsed, "
            f"~{_duration(left)} left",
            file=self.stream or sys.stderr,
            flush=True,
        )
