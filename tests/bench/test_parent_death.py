"""Killing ``mrta bench`` (SIGKILL or SIGTERM) stops its pool workers too (issue 15 item 11:
they kept running for ever, re-parented to PID 1)."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.pool_workers import all_gone, reap, wait_for_workers

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_workers_exit_when_the_bench_parent_is_killed(tmp_path, make_instance, sig):
    make_instance(7, 2, seed=2).dump(tmp_path / "i" / "hang.json")  # test-hang sleeps 600 s on n = 7
    cmd = [
        sys.executable,
        "-m",
        "mrta_opt",
        "bench",
        "--instances",
        str(tmp_path / "i"),
        "--solvers",
        "bench_helpers:HangingSolver",
        "--time-limit",
        "100",
        "--db",
        str(tmp_path / "r.sqlite"),
        "--workers",
        "1",
        "--quiet",
    ]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    workers: list[int] = []
    try:
        workers = wait_for_workers(proc, 1, 90, "pool worker")  # the pool worker, busy with the hanging job
        proc.send_signal(sig)
        proc.wait(timeout=60)
        if sig == signal.SIGTERM:
            assert proc.returncode == 128 + signal.SIGTERM
            assert b"Traceback" not in proc.stderr.read()
        assert all_gone(workers), "pool worker outlived the bench"
    finally:
        reap(workers, proc)
