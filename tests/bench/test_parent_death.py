"""Killing ``mrta bench`` (SIGKILL or SIGTERM) stops its pool workers too (issue 15 item 11:
they kept running for ever, re-parented to PID 1)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_workers_exit_when_the_bench_parent_is_killed(tmp_path, make_instance, sig):
    make_instance(7, 2, seed=2).dump(tmp_path / "i" / "hang.json")  # test-hang sleeps 600 s on n = 7
    cmd = [sys.executable, "-m", "mrta_opt", "bench", "--instances", str(tmp_path / "i"), "--solvers",
           "bench_helpers:HangingSolver", "--time-limit", "100", "--db", str(tmp_path / "r.sqlite"),
           "--workers", "1", "--quiet"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 90
        while not workers:  # the pool worker, busy with the hanging job
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no pool worker appeared"
            workers = [c for c in _children(proc.pid)
                       if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
            time.sleep(0.2)
        time.sleep(1.0)  # the worker is past its initializer, inside the job
        proc.send_signal(sig)
        proc.wait(timeout=60)
        if sig == signal.SIGTERM:
            assert proc.returncode == 128 + signal.SIGTERM
            assert b"Traceback" not in proc.stderr.read()
        deadline = time.monotonic() + 30
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), "pool worker outlived the bench"
    finally:
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
