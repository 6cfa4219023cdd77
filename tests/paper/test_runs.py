"""The training queue under kills and reruns: a chunk a kill interrupted is undone and trained
again (a kill between the trainer's resume.pt and run.json left a run that failed every rerun,
one before metrics.csv lost rows for good), a run folder is trained by one process at a time,
and the queue's workers die with it."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")

from paper import budget as B, runs as R  # noqa: E402
from tests.pool_workers import all_gone, reap, wait_for_workers  # noqa: E402

HERE = Path(__file__).resolve().parent


def _run(runs):
    budget = B.TINY.replace(runs_dir=str(runs))
    return R.make_run(budget, "fig9", "global", 0, family="paper-static", variants=("none",))


class Killed(BaseException):
    """Stands in for SIGKILL: nothing after it runs (no except clause catches it)."""


def _kill_at(monkeypatch, module, name):
    def die(*a, **kw):
        raise Killed(name)

    monkeypatch.setattr(module, name, die)


def _metrics(out):
    return [{k: v for k, v in r.items() if "wall" not in k} for r in R.read_rows(out / "metrics.csv")]


@pytest.mark.parametrize("where", ["runfolder.write_csv", "loop.plot"], ids=["before-metrics.csv", "before-run.json"])
def test_a_chunk_killed_inside_the_trainers_save_is_redone(tmp_path, monkeypatch, where):
    import importlib

    module, _, where = where.rpartition(".")
    T = importlib.import_module(f"learned.kit.{module}")

    ref_run = _run(tmp_path / "ref")
    R.execute(ref_run, tmp_path / "ref")  # uninterrupted
    run = _run(tmp_path / "runs")
    out = run.out(tmp_path / "runs")
    _kill_at(monkeypatch, T, where)  # resume.pt is written, metrics.csv (or curve.png, run.json) not
    with pytest.raises(Killed):
        R.execute(run, tmp_path / "runs")
    assert (out / "resume.pt").is_file()  # (today's trainer: run.json not yet written, metrics.csv maybe not)
    monkeypatch.undo()
    res = R.execute(run, tmp_path / "runs")  # was: "trainer stopped at episode 0, expected 3"
    assert "undone" in res["repaired"]
    assert R.is_done(run, tmp_path / "runs") and R.episodes_done(out) == run.episodes
    rows = _metrics(out)
    assert [int(r["episode"]) for r in rows] == list(range(run.episodes))  # no row lost
    assert rows == _metrics(ref_run.out(tmp_path / "ref"))  # the same chunk as an uninterrupted run
    assert {int(r["episode"]) for r in R.read_rows(out / "curve.csv")} == {run.episodes}


def test_a_second_trainer_of_a_run_folder_is_refused(tmp_path):
    run = _run(tmp_path)
    out = run.out(tmp_path)
    out.mkdir(parents=True)
    held = R._lock(out)
    try:
        with pytest.raises(R.RunLocked, match=f"pid {os.getpid()}"):
            R.execute(run, tmp_path)
        assert not (out / "checkpoint.pt").exists()
        res = R.run_queue([run], tmp_path)
        assert not res[run.key]["ok"] and "another process" in res[run.key]["error"]
    finally:
        held.close()
    R._lock(out).close()  # released with its holder


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_the_queues_workers_die_with_it(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "experiments_helpers", str(tmp_path)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    workers: list[int] = []
    try:
        workers = wait_for_workers(proc, 2, 120, "pool workers")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        assert all_gone(workers), "a training worker outlived the queue"
    finally:
        reap(workers, proc)
