"""Provenance of stored runs: code version, checkpoint hash, stale rows, schema migration,
stale claims, and the bench's one-line refusals of bad seeds and stray JSON files."""

import hashlib
import json
import shutil
import sqlite3
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from bench_helpers import GreedyTestSolver, RefusingSolver
from mrta_opt.bench import provenance
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import _SCHEMA, PROVENANCE_COLUMNS, Store
from mrta_opt.cli import main
from tests.cli_checks import expect_bad_input as bad

TINY = Path(__file__).resolve().parents[1] / "data" / "tiny.json"
CODE_A = {"commit": "a" * 40, "dirty": False, "tree": "tree-a", "version": "0.1.0"}
CODE_B = {"commit": "b" * 40, "dirty": False, "tree": "tree-b", "version": "0.1.0"}


@pytest.fixture
def refs(make_instance):
    return [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t") for n, s in ((4, 0), (5, 1))]


def _git(repo, *args):
    subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed here: the fallback test covers it")
def test_code_version_in_git_tracks_code_folders_not_docs(tmp_path):
    repo = tmp_path / "repo"
    (repo / "mrta_opt").mkdir(parents=True)
    (repo / "mrta_opt" / "a.py").write_text("x = 1\n")
    (repo / "README.md").write_text("hello\n")
    _git(repo, "init", "-q")
    _git(repo, "-c", "user.email=t@t", "-c", "user.name=t", "add", ".")
    _git(repo, "-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "one")
    v1 = provenance.code_version.__wrapped__(str(repo / "mrta_opt"))
    assert len(v1["commit"]) == 40 and v1["dirty"] is False
    (repo / "README.md").write_text("docs only\n")  # not code: same identity, even committed
    _git(repo, "-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qam", "docs")
    v2 = provenance.code_version.__wrapped__(str(repo / "mrta_opt"))
    assert v2["commit"] != v1["commit"] and v2["tree"] == v1["tree"] and v2["dirty"] is False
    (repo / "mrta_opt" / "a.py").write_text("x = 2\n")  # uncommitted code change: dirty, other code
    v3 = provenance.code_version.__wrapped__(str(repo / "mrta_opt"))
    assert v3["dirty"] is True and v3["tree"] != v1["tree"]
    (repo / "mrta_opt" / "a.py").write_text("x = 3\n")
    assert provenance.code_version.__wrapped__(str(repo / "mrta_opt"))["tree"] != v3["tree"]


def test_code_version_without_git_is_the_package_version(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no git on the path: never an error
    v = provenance.code_version.__wrapped__(str(tmp_path))
    assert v["commit"] is None and v["dirty"] is None
    assert v["tree"].startswith("mrta-opt ") and v["version"] == provenance.package_version()


def test_rows_record_the_code_version(tmp_path, refs):
    jobs = make_jobs(refs, [GreedyTestSolver()], [0], 1.0)
    with Store(tmp_path / "r.sqlite") as st:
        run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        rows = st.runs()
    assert [(r.code_commit, r.code_dirty, r.code_tree, r.code_version) for r in rows] == [
        ("a" * 40, False, "tree-a", "0.1.0")
    ] * 2
    assert all(r.checkpoint_sha256 is None and r.provenance is None for r in rows)


def test_rows_made_by_other_code_are_rerun_or_kept(tmp_path, refs):
    jobs = make_jobs(refs, [GreedyTestSolver()], [0, 1], 1.0)
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        kept = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_B, keep_stale=True)
        assert kept.stale == ["4 rows made by other code (commit aaaaaaaaaa): kept (--keep-stale)"]
        assert kept.ran == 0 and {r.code_commit for r in st.runs()} == {"a" * 40}
        rerun = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_B)
        assert rerun.stale == ["4 rows made by other code (commit aaaaaaaaaa): rerun"]
        assert rerun.ran == 4 and rerun.skipped == 0
        assert {r.code_commit for r in st.runs()} == {"b" * 40} and st.count() == 4
        again = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_B)
        assert again.stale == [] and again.ran == 0 and again.skipped == 4


@dataclass(frozen=True)
class CkptParams:
    checkpoint: str = ""


class CheckpointSolver(GreedyTestSolver):
    """A learned-solver stand-in: reads ``default_checkpoint`` unless ``params.checkpoint``."""

    name = "test-ckpt"
    params_type = CkptParams
    default_checkpoint: Path = Path("/nonexistent")


class HookSolver(GreedyTestSolver):
    name = "test-hook"

    def provenance(self, params):
        return {"checkpoint": "model.pt", "checkpoint_sha256": "feed" * 16}


def test_checkpoint_hash_recorded_and_a_changed_checkpoint_is_stale(tmp_path, refs):
    ckpt = tmp_path / "model.pt"
    ckpt.write_bytes(b"weights v1")
    solver = CheckpointSolver()
    solver.default_checkpoint = ckpt
    jobs = make_jobs(refs, [solver, HookSolver()], [0], 1.0)
    with Store(tmp_path / "r.sqlite") as st:
        run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        by = {r.solver: r for r in st.runs()}
        assert by["test-ckpt"].checkpoint_sha256 == hashlib.sha256(b"weights v1").hexdigest()
        assert by["test-ckpt"].provenance == {
            "checkpoint": str(ckpt),
            "checkpoint_sha256": hashlib.sha256(b"weights v1").hexdigest(),
        }
        assert by["test-hook"].checkpoint_sha256 == "feed" * 16
        time.sleep(0.01)
        ckpt.write_bytes(b"weights v2, retrained")
        s = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        old = hashlib.sha256(b"weights v1").hexdigest()[:12]
        assert s.stale == [f"2 rows made by another checkpoint of test-ckpt (sha256 {old}): rerun"]
        assert {r.checkpoint_sha256 for r in st.runs() if r.solver == "test-ckpt"} == {
            hashlib.sha256(b"weights v2, retrained").hexdigest()
        }


def _schema1_store(path, ref):
    ddl = _SCHEMA
    for name, kind in PROVENANCE_COLUMNS:
        ddl = ddl.replace(f" {name} {kind},", "")
    ddl = ddl.replace("    \n", "")
    conn = sqlite3.connect(path)
    conn.executescript(ddl)
    assert "code_tree" not in {r[1] for r in conn.execute("PRAGMA table_info(runs)")}
    conn.execute("INSERT INTO meta VALUES ('schema_version', '1')")
    conn.execute(
        "INSERT INTO instances VALUES (?,?,?,?,?,?,?,?)", (ref.sha256, ref.name, "t", "", ref.n, ref.m, ref.k, ref.text)
    )
    conn.execute(
        "INSERT INTO runs (kind, instance_sha256, instance_name, instance_set, n, m, k, solver, params, "
        "seed, time_limit, status, created_at) VALUES ('static', ?, ?, 't', ?, ?, ?, 'test-greedy', '{}', "
        "0, 1.0, 'refused', '2025-01-01T00:00:00+00:00')",
        (ref.sha256, ref.name, ref.n, ref.m, ref.k),
    )
    conn.commit()
    conn.close()


def test_schema1_store_read_as_is_and_migrated_on_write(tmp_path, refs):
    db = tmp_path / "old.sqlite"
    _schema1_store(db, refs[0])
    with Store(db, readonly=True) as st:  # a report reads it without changing it
        assert st.schema_version == "1" and st.runs()[0].code_tree is None
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0] == "1"
    conn.close()
    jobs = make_jobs(refs[:1], [GreedyTestSolver()], [0, 1], 1.0)
    with Store(db) as st:
        assert st.schema_version == "2"
        s = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        assert s.unknown == 1 and s.ran == 1 and s.stale == []
        assert "1 row stored before code versions were recorded (provenance unknown): kept" in s.notes()
        assert sorted((r.seed, r.code_commit) for r in st.runs()) == [(0, None), (1, "a" * 40)]
        assert (
            st.conn.execute("SELECT value FROM meta WHERE key = 'migrated_from'")
            .fetchone()[0]
            .startswith("schema_version 1")
        )


def test_bench_cli_says_which_rows_it_reruns(tmp_path, capsys, monkeypatch):
    """The stale-row demonstration: bench, the code changes (here: the recorded version), bench."""
    db = tmp_path / "r.sqlite"
    args = [
        "bench",
        "--instances",
        str(TINY),
        "--solvers",
        "greedy",
        "--n-seeds",
        "2",
        "--time-limit",
        "0.2",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        str(db),
    ]
    monkeypatch.setattr("mrta_opt.bench.runner.code_version", lambda: CODE_A)
    assert main(args) == 0
    monkeypatch.setattr("mrta_opt.bench.runner.code_version", lambda: CODE_B)
    capsys.readouterr()
    assert main(args + ["--keep-stale"]) == 0
    err = capsys.readouterr().err
    assert "mrta bench: 2 rows made by other code (commit aaaaaaaaaa): kept (--keep-stale)" in err
    assert main(args) == 0
    out = capsys.readouterr()
    assert "mrta bench: 2 rows made by other code (commit aaaaaaaaaa): rerun" in out.err
    assert "2 jobs: 0 already stored, 2 run" in out.out
    with Store(db) as st:
        assert {r.code_commit for r in st.runs()} == {"b" * 40}


def test_killed_runs_claims_are_cleared_and_its_jobs_run(tmp_path, refs):
    jobs = make_jobs(refs, [GreedyTestSolver()], [0], 1.0)
    other = make_jobs(refs, [GreedyTestSolver()], [7], 1.0)[0]  # a job this run does not have
    with Store(tmp_path / "r.sqlite") as st:
        now = time.time()
        st.conn.execute("INSERT INTO claims VALUES (?,?,?,?,?,?,?,?)", (*jobs[0].key, "gone-host:4242", now - 3600))
        st.conn.execute(
            "INSERT INTO claims VALUES (?,?,?,?,?,?,?,?)", (*other.key, f"{st.owner.split(':')[0]}:999999", now)
        )  # this host, dead pid
        st.conn.execute("INSERT INTO claims VALUES (?,?,?,?,?,?,?,?)", (*jobs[1].key, "busy-host:1", now))
        s = run_jobs(jobs, st, InlineExecutor(), progress=False, code=CODE_A)
        assert sorted(s.reclaimed) == sorted(["gone-host:4242", f"{st.owner.split(':')[0]}:999999"])
        assert s.ran == 1 and s.claimed == 1  # the live other host's claim is respected
        assert [c["owner"] for c in st.claims()] == ["busy-host:1"]
        assert any("2 claims left by a run that is gone" in n for n in s.notes())


def test_seed_past_the_store_integer_is_refused(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    for spec in ("9223372036854775808", "0-9223372036854775808", "3,99999999999999999999"):
        bad(
            capsys,
            "bench",
            "--instances",
            TINY,
            "--solvers",
            "greedy",
            "--seeds",
            spec,
            "--executor",
            "inline",
            "--db",
            db,
            words=("--seeds", "2**63-1"),
        )
    assert not db.exists()


def test_non_instance_json_in_a_folder_is_refused_by_name(tmp_path, capsys):
    d = tmp_path / "set"
    d.mkdir()
    shutil.copy(TINY, d / "a.json")
    (d / "notes.json").write_text(json.dumps({"hello": 1}))
    bad(
        capsys,
        "bench",
        "--instances",
        d,
        "--solvers",
        "greedy",
        "--executor",
        "inline",
        "--db",
        tmp_path / "r.sqlite",
        words=("notes.json", "format"),
    )


def test_refusal_reasons_are_listed_after_the_run(tmp_path, capsys, make_instance):
    d = tmp_path / "set"
    make_instance(7, 2, seed=1).dump(d / "big.json")
    make_instance(4, 2, seed=2).dump(d / "small.json")
    assert (
        main(
            [
                "bench",
                "--instances",
                str(d),
                "--solvers",
                "bench_helpers:RefusingSolver",
                "--executor",
                "inline",
                "--quiet",
                "--time-limit",
                "0.2",
                "--db",
                str(tmp_path / "r.sqlite"),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "1 job refused by the solver" in err
    assert f"  refused: {RefusingSolver.name} on rand-n7-m2-k3-s1 (1 run): n=7 > 5" in err


def test_refusals_differing_only_in_numbers_are_one_line():
    from mrta_opt.bench.failures import refusal_lines

    def row(solver, name, n):
        return {
            "status": "refused",
            "solver": solver,
            "instance_name": name,
            "error": f"solver: {solver} does not support {name}: limited to n <= 8 tasks (this instance has n = {n})",
        }

    lines = refusal_lines([row("bf", "a", 15), row("bf", "b", 20), row("bf", "c", 15), row("milp", "a", 15)])
    assert lines == [
        "refused: bf on a, b, c (3 runs): e.g. limited to n <= 8 tasks (this instance has n = 15)",
        "refused: milp on a (1 run): limited to n <= 8 tasks (this instance has n = 15)",
    ]


def test_a_claim_whose_pid_now_belongs_to_a_later_process_is_stale():
    import os
    import socket

    from mrta_opt.bench.store import _alive, _started_at

    parent = os.getppid()  # alive, and started before this test
    started = _started_at(parent)
    assert started is not None and started <= time.time()
    owner = f"{socket.gethostname()}:{parent}"
    assert _alive(owner, time.time())  # claimed while it ran: its claim
    assert not _alive(owner, started - 3600)  # claimed an hour before it started: a reused pid
    assert not _alive(f"{socket.gethostname()}:999999", time.time())  # no such process
    assert _alive("elsewhere:1", 0.0)  # another host: only its lease ends it
