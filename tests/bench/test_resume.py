"""Kill -9 a running ``mrta bench`` and start it again: the remaining jobs run, finished ones
are not recomputed, and no partial or duplicate row exists."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _rows(db):
    conn = sqlite3.connect(db)
    try:
        return conn.execute(
            "SELECT id, created_at, instance_sha256, solver, params, seed, time_limit, "
            "status, objective, routes FROM runs ORDER BY id"
        ).fetchall()
    except sqlite3.OperationalError:  # table not created yet
        return []
    finally:
        conn.close()


def test_sigkill_then_resume(tmp_path, make_instance):
    d = tmp_path / "tiny"
    for i in range(6):
        make_instance(4 + i % 3, 2, seed=i).dump(d / f"i{i}.json")
    db = tmp_path / "r.sqlite"
    cmd = [
        sys.executable,
        "-m",
        "mrta_opt",
        "bench",
        "--instances",
        str(d),
        "--solvers",
        "bench_helpers:SlowSolver",
        "--n-seeds",
        "2",
        "--time-limit",
        "2",
        "--db",
        str(db),
        "--workers",
        "1",
    ]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 60
    try:
        while len(_rows(db)) < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no rows appeared"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its pool workers, mid-job
        proc.wait()
    before = _rows(db)
    assert 3 <= len(before) < 12
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert f"12 jobs: {len(before)} already stored, {12 - len(before)} run" in out.stdout
    after = _rows(db)
    assert len(after) == 12
    keys = [r[2:7] for r in after]
    assert len(set(keys)) == 12
    assert after[: len(before)] == before  # ids, timestamps and results untouched
    assert all(r[7] == "ok" and r[8] is not None and r[9] is not None for r in after)
    conn = sqlite3.connect(db)
    try:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    finally:
        conn.close()
