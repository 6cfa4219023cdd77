import json
import os
import time

import pytest

from bench_helpers import (
    CheatingSolver,
    CrashingSolver,
    DyingSolver,
    EmptyExact,
    GreedyTestSolver,
    HangingSolver,
    RefusingSolver,
)
from mrta_opt.bench.executors import InlineExecutor, LocalExecutor
from mrta_opt.bench.jobs import InstanceRef, instance_files, load_instances, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import Store
from mrta_opt.cli import main
from mrta_opt.evaluator import evaluate


@pytest.fixture
def refs(make_instance):
    return [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t") for n, s in ((4, 0), (5, 1), (7, 2))]


def test_inline_run_stores_rescored_rows(tmp_path, refs, make_instance):
    jobs = make_jobs(refs, [GreedyTestSolver(), RefusingSolver(), CrashingSolver()], [0, 1], 1.0)
    with Store(tmp_path / "r.sqlite") as st:
        s = run_jobs(jobs, st, InlineExecutor(), progress=False)
        assert (s.total, s.ran, s.ok, s.refused, s.errors) == (18, 18, 6 + 4, 2, 6)
        rows = st.runs()
        assert len(rows) == 18
        for r in rows:
            if r["solver"] == "test-crash":
                assert r["status"] == "error" and "deliberate solver bug" in r["error"]
            elif r["solver"] == "test-refuse" and r["n"] > 5:
                assert r["status"] == "refused" and "n=7 > 5" in r["error"] and r["objective"] is None
            else:
                inst = st.instance(r["instance_sha256"])
                ev = evaluate(inst, r["routes"])
                assert r["status"] == "ok" and r["feasible"] and r["objective"] == ev.objective
                assert r["versions"]["numpy"] and "mrta-opt" in r["versions"]
                assert r["trace"][-1][1] == pytest.approx(r["objective"])
        # a second run with the same jobs runs nothing
        again = run_jobs(jobs, st, InlineExecutor(), progress=False)
        assert (again.skipped, again.ran) == (18, 0)


def test_local_pool_matches_inline_and_isolates_a_dying_worker(tmp_path, refs):
    jobs = make_jobs(refs, [GreedyTestSolver()], [0, 1], 1.0) + make_jobs(refs, [DyingSolver()], [0], 1.0)
    ex = LocalExecutor(workers=2)
    try:
        with Store(tmp_path / "pool.sqlite") as st:
            s = run_jobs(jobs, st, ex, progress=False)
            pool_rows = st.runs()
    finally:
        ex.close()
    assert s.ran == 9 and len(pool_rows) == 9
    dead = [r for r in pool_rows if r["status"] == "error"]
    # only the job that really kills its worker is an error; the rest, in flight with it, reran
    assert [(r["solver"], r["n"]) for r in dead] == [("test-die", 7)]
    assert "worker process died" in dead[0]["error"]
    with Store(tmp_path / "inline.sqlite") as st:
        run_jobs([j for j in jobs if j.solver_name == "test-greedy"], st, InlineExecutor(), progress=False)
        inline = {(r["instance_sha256"], r["seed"]): r["objective"] for r in st.runs()}
    pooled = {(r["instance_sha256"], r["seed"]): r["objective"] for r in pool_rows if r["solver"] == "test-greedy"}
    assert pooled == inline


def test_infeasible_plan_is_caught_by_the_parent(tmp_path, make_instance):
    refs = [InstanceRef.from_instance(make_instance(15, 2, seed=s)) for s in range(3)]
    with Store(tmp_path / "r.sqlite") as st:
        s = run_jobs(make_jobs(refs, [CheatingSolver()], [0], 1.0), st, InlineExecutor(), progress=False)
        rows = st.runs()
    assert s.infeasible == 3 and len(s.integrity) == 3
    assert all(r["feasible"] is False and r["optimal"] is False for r in rows)
    assert all("claimed optimal but infeasible" in r["integrity"] for r in rows)


def test_instance_folders_manifest_and_glob(tmp_path, make_instance):
    d = tmp_path / "set"
    for i in range(3):
        make_instance(3 + i, 2, seed=i).dump(d / f"i{i}.json")
    (d / "best_known.json").write_text(json.dumps({"x": {"objective": 1.0, "source": "t"}}))
    assert [f.name for f, s in instance_files([d])] == ["i0.json", "i1.json", "i2.json"]
    (d / "manifest.json").write_text(json.dumps({"instances": [{"file": "i2.json"}, {"file": "i0.json"}]}))
    assert [f.name for f, _ in instance_files([d])] == ["i2.json", "i0.json"]
    refs = load_instances([d, d / "i1.json"])
    assert [r.n for r in refs] == [5, 3, 4] and {r.set_name for r in refs} == {"set"}


def test_cli_bench_with_unregistered_solver_class(tmp_path, make_instance, capsys):
    d = tmp_path / "set"
    for i in range(2):
        make_instance(4, 2, seed=i).dump(d / f"i{i}.json")
    db = tmp_path / "r.sqlite"
    argv = [
        "bench",
        "--instances",
        str(d),
        "--solvers",
        "bench_helpers:GreedyTestSolver",
        "--n-seeds",
        "2",
        "--time-limit",
        "1",
        "--db",
        str(db),
        "--executor",
        "inline",
        "--check",
    ]
    assert main(argv) == 0
    assert "4 jobs: 0 already stored, 4 run" in capsys.readouterr().out
    assert main(argv) == 0
    assert "4 already stored, 0 run" in capsys.readouterr().out
    assert main(["bench", "--instances", str(d), "--solvers", "nope", "--db", str(db)]) == 2
    assert main(["bench", "--instances", str(tmp_path / "missing"), "--solvers", "x", "--db", str(db)]) == 2


def test_dynamic_episodes_are_replayed_and_stored(tmp_path, make_instance):
    from mrta_opt.bench.dynamic import make_episode_jobs
    from mrta_opt.bench.gaps import integrity_failures

    refs = [InstanceRef.from_instance(make_instance(6, 2, seed=s)) for s in range(2)]
    jobs = make_episode_jobs(refs, ["nearest", "auction"], [0], 1.0)
    jobs += make_jobs(refs, [EmptyExact()], [0], 1.0)
    with Store(tmp_path / "r.sqlite") as st:
        s = run_jobs(jobs, st, InlineExecutor(), progress=False)
        assert s.ok == 6 and not s.integrity
        eps = st.runs(kind="dynamic")
        assert len(eps) == 4 and {r["solver"] for r in eps} == {"nearest", "auction"}
        for r in eps:
            assert r["feasible"] and r["metrics"]["rounds"] >= 1 and "round_latencies_s" in r["metrics"]
            assert r["objective"] == r["reward"] - r["activation_cost"] - r["distance_cost"]
        # a (wrong) proof that the empty plan is optimal: every episode earning more is caught
        fails = [f for f in integrity_failures(st) if "above the static optimum" in f]
        positive = [r for r in eps if r["objective"] > 1e-6]
        assert positive and len(fails) == len(positive)
        # the event log is kept with the row, and the report draws the robots' timeline from it
        assert all(any(e["type"] == "deploy" for e in r["metrics"]["events"]) for r in positive)
        from mrta_opt.bench.report import collect, set_figures

        data = collect(st, bounds=False)
        figs = {stem: enc for s in data.sets for stem, _, enc in set_figures(st, data, s)}
        assert figs["unnamed-timeline"]["png"].startswith(b"\x89PNG")


def test_cli_check_fails_on_an_infeasible_plan(tmp_path, make_instance, capsys):
    d = tmp_path / "set"
    make_instance(15, 2, seed=0).dump(d / "i0.json")
    argv = [
        "bench",
        "--instances",
        str(d),
        "--solvers",
        "bench_helpers:GreedyTestSolver,bench_helpers:CheatingSolver",
        "--time-limit",
        "1",
        "--db",
        str(tmp_path / "r.sqlite"),
        "--executor",
        "inline",
    ]
    assert main(argv) == 0  # without --check a bad plan is recorded, not fatal
    assert main(argv + ["--check"]) == 1
    assert "CHECK FAILED" in capsys.readouterr().err


def test_progress_bar_is_quiet_in_ci(monkeypatch):
    import sys as _sys
    from mrta_opt.bench.runner import progress_enabled

    monkeypatch.setattr(_sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.setenv("CI", "true")
    assert progress_enabled() is False
    monkeypatch.delenv("CI")
    assert progress_enabled() is True


def test_a_solver_ignoring_its_time_limit_is_killed(tmp_path, refs):
    jobs = make_jobs(refs, [HangingSolver()], [0], 0.5) + make_jobs(refs, [GreedyTestSolver()], [0], 0.5)
    ex = LocalExecutor(workers=2, hard_factor=1.0, hard_slack=1.5)
    try:
        with Store(tmp_path / "r.sqlite") as st:
            s = run_jobs(jobs, st, ex, progress=False)
            rows = st.runs()
    finally:
        ex.close()
    assert s.ran == 6 and len(rows) == 6
    bad = [r for r in rows if r["status"] != "ok"]
    assert [(r["solver"], r["n"]) for r in bad] == [("test-hang", 7)]
    assert "hard time limit exceeded" in bad[0]["error"]


class _RivalExecutor(InlineExecutor):
    """Inline, while a second bench on the same store (another connection) stores the first
    job's row while this run is solving it, and the third job's before this run reaches it."""

    def __init__(self, db, jobs):
        self.db, self.jobs = db, jobs

    def _rival_stores(self, job):
        from mrta_opt.bench.runner import result_row

        with Store(self.db) as other:
            other.add_instance(job.instance)
            other.insert_run(result_row(job, job.instance.load(), {"status": "error", "error": "rival"}))

    def run(self, payloads):
        self._rival_stores(self.jobs[2])
        for p, res in super().run(payloads):
            if p.index == 0:
                self._rival_stores(self.jobs[0])
            yield p, res


def test_rows_another_bench_stored_first_are_reported_and_its_done_jobs_skipped(tmp_path, refs):
    jobs = make_jobs(refs, [GreedyTestSolver()], [0], 1.0)
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        s = run_jobs(jobs, st, _RivalExecutor(db, jobs), progress=False)
        rows = st.runs()
    assert (s.total, s.skipped, s.ran, s.not_stored, s.ok) == (3, 1, 2, 1, 1)
    assert "1 results not stored: another run on this store stored those jobs first" in s.line()
    # one row per job; the rival's rows stand, this run's row for job 0 was not silently counted
    assert sorted((r["instance_name"], r["error"]) for r in rows) == sorted(
        [(jobs[0].instance.name, "rival"), (jobs[1].instance.name, None), (jobs[2].instance.name, "rival")]
    )


def test_jobs_another_live_run_claimed_are_left_to_it_and_a_dead_runs_claims_lapse(tmp_path, refs):
    import socket
    import subprocess
    import sys

    jobs = make_jobs(refs, [GreedyTestSolver()], [0], 1.0)
    db = tmp_path / "r.sqlite"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    with Store(db) as st:
        host = socket.gethostname()
        for job, pid in ((jobs[0], os.getppid()), (jobs[1], dead.pid)):  # a live run's, a killed run's
            st.conn.execute("INSERT INTO claims VALUES (?,?,?,?,?,?,?,?)", (*job.key, f"{host}:{pid}", time.time()))
        s = run_jobs(jobs, st, InlineExecutor(), progress=False)
        assert (s.ran, s.claimed) == (2, 1)
        assert "1 jobs left to another run on this store that is running them" in s.line()
        assert {r["instance_name"] for r in st.runs()} == {jobs[1].instance.name, jobs[2].instance.name}
        assert [tuple(r) for r in st.conn.execute("SELECT owner FROM claims")] == [(f"{host}:{os.getppid()}",)]
        # a claim older than its lease lapses even for a live owner
        st.conn.execute("UPDATE claims SET claimed_at = 0")
        assert run_jobs(jobs, st, InlineExecutor(), progress=False).ran == 1


def test_a_run_past_its_time_limit_gets_an_integrity_note(tmp_path, refs):
    # issue 15 item 7: milp ran 45 s on a 2 s limit and the row looked like any other
    from bench_helpers import OverrunSolver

    jobs = make_jobs(refs[:1], [OverrunSolver(), GreedyTestSolver()], [0], 0.2)
    with Store(tmp_path / "r.sqlite") as st:
        s = run_jobs(jobs, st, InlineExecutor(), progress=False)
        rows = {r["solver"]: r for r in st.runs()}
    assert rows["test-overrun"]["status"] == "ok" and rows["test-overrun"]["feasible"]
    assert "overran the time limit 0.2 s" in rows["test-overrun"]["integrity"]
    assert rows["test-greedy"]["integrity"] is None
    assert len(s.integrity) == 1 and "test-overrun" in s.integrity[0]
