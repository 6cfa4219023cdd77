"""Process helpers of the parent-death tests (tests/bench/test_parent_death.py,
tests/paper/test_runs.py): find a process's spawned pool workers, wait for them to die, reap
what is left. Linux: reads /proc."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path


def children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def wait_for_workers(proc: subprocess.Popen, count: int, timeout: float, what: str) -> list[int]:
    """The multiprocessing-spawned children of ``proc`` once there are ``count``, then one more
    second (past their initializer, inside their work)."""
    workers: list[int] = []
    deadline = time.monotonic() + timeout
    while len(workers) < count:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"no {what} appeared"
        workers = [c for c in children(proc.pid) if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
        time.sleep(0.2)
    time.sleep(1.0)
    return workers


def all_gone(workers: list[int], timeout: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout
    while any(alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    return not any(alive(w) for w in workers)


def reap(workers: list[int], proc: subprocess.Popen) -> None:
    for w in workers:
        if alive(w):
            os.kill(w, signal.SIGKILL)
    if proc.poll() is None:
        proc.kill()
        proc.wait()
