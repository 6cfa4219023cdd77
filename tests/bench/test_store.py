import shutil
import sqlite3
from pathlib import Path

import pytest

from mrta_opt.bench.jobs import InstanceRef, Job, canonical_json
from mrta_opt.bench.store import Store
from mrta_opt.cli import main
from tests.cli_checks import expect_bad_input as bad


def _row(ref, solver="s", seed=0, **kw):
    job = Job(instance=ref, solver=solver, seed=seed, time_limit=1.0, params=kw.pop("params", None))
    base = {
        "kind": "static",
        "instance_sha256": ref.sha256,
        "instance_name": ref.name,
        "instance_set": "t",
        "n": ref.n,
        "m": ref.m,
        "k": ref.k,
        "solver": job.solver_name,
        "params": job.params_json,
        "seed": seed,
        "time_limit": 1.0,
        "status": "ok",
        "objective": 1.5,
        "feasible": True,
        "optimal": False,
        "trace": [[0.1, 1.5]],
        "routes": {"A0": ["T1"]},
        "versions": {"numpy": "x"},
    }
    base.update(kw)
    return base


def test_unique_key_and_json_roundtrip(tmp_path, make_instance):
    ref = InstanceRef.from_instance(make_instance(4, 2), set_name="t")
    with Store(tmp_path / "r.sqlite") as st:
        assert st.conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
        st.add_instance(ref)
        st.add_instance(ref)  # idempotent
        assert st.insert_run(_row(ref)) is True
        assert st.insert_run(_row(ref, objective=99.0)) is False  # same key: ignored, not replaced
        assert st.insert_run(_row(ref, seed=1)) is True
        rows = st.runs()
        assert [r["seed"] for r in rows] == [0, 1]
        assert rows[0]["objective"] == 1.5 and rows[0]["trace"] == [[0.1, 1.5]]
        assert rows[0]["routes"] == {"A0": ["T1"]} and rows[0]["feasible"] is True
        assert st.existing_keys() == {
            ("static", ref.sha256, "s", "{}", 0, 1.0),
            ("static", ref.sha256, "s", "{}", 1, 1.0),
        }
        assert st.instance(ref.sha256).to_dict() == make_instance(4, 2).to_dict()
    # the database itself refuses a duplicate key, whatever the writer does
    conn = sqlite3.connect(tmp_path / "r.sqlite")
    try:
        cols = "kind, instance_sha256, instance_name, instance_set, n, m, k, solver, params, seed, time_limit, status, created_at"
        vals = ("static", ref.sha256, ref.name, "t", 4, 2, 3, "s", "{}", 0, 1.0, "ok", "now")
        try:
            conn.execute(f"INSERT INTO runs ({cols}) VALUES ({','.join('?' * len(vals))})", vals)
            raised = False
        except sqlite3.IntegrityError:
            raised = True
        assert raised
    finally:
        conn.close()


def test_params_key_is_canonical(make_instance):
    ref = InstanceRef.from_instance(make_instance(3, 1))
    a = Job(instance=ref, solver="x", seed=0, time_limit=2, params={"a": 1, "b": 2})
    b = Job(instance=ref, solver="x", seed=0, time_limit=2.0, params={"b": 2, "a": 1})
    assert a.key == b.key
    assert a.key != Job(instance=ref, solver="x", seed=0, time_limit=2, params={"a": 2, "b": 2}).key
    assert canonical_json({"b": 1, "a": [1.5]}) == '{"a":[1.5],"b":1}'


def test_instance_sha_ignores_file_formatting(tmp_path, make_instance):
    inst = make_instance(5, 2)
    inst.dump(tmp_path / "a.json")
    (tmp_path / "b.json").write_text(canonical_json(inst.to_dict()))
    from mrta_opt.bench.jobs import load_instances

    refs = load_instances([tmp_path / "a.json", tmp_path / "b.json"])
    assert refs[0].sha256 == refs[1].sha256
    assert refs[0].sha256 != InstanceRef.from_instance(make_instance(5, 2, seed=1)).sha256


def test_delete_errors(tmp_path, make_instance):
    ref = InstanceRef.from_instance(make_instance(3, 1))
    with Store(tmp_path / "r.sqlite") as st:
        st.add_instance(ref)
        st.insert_run(_row(ref, seed=0))
        st.insert_run(_row(ref, seed=1, status="error", error="boom", objective=None))
        st.insert_run(_row(ref, seed=2, status="error", error="boom", objective=None))
        key = ("static", ref.sha256, "s", "{}", 1, 1.0)
        assert st.delete_errors([key, ("static", ref.sha256, "s", "{}", 0, 1.0)]) == 1  # ok rows stay
        assert [r["seed"] for r in st.runs()] == [0, 2]


# ---------------------------------------------------------------- issue 15: stores that lose or take data
TINY = Path(__file__).resolve().parents[1] / "data" / "tiny.json"


def _bench_args(db, solvers, *extra):
    return [
        "bench",
        "--instances",
        str(TINY),
        "--solvers",
        solvers,
        "--time-limit",
        "0.2",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        str(db),
        *extra,
    ]


def test_retry_errors_only_deletes_own_jobs(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    assert main(_bench_args(db, "bench_helpers:CrashingSolver")) == 0
    with Store(db) as st:
        assert st.count("status = 'error'") == 1
    # another solver's run with --retry-errors must not wipe the crash recorded above
    assert main(_bench_args(db, "greedy", "--retry-errors")) == 0
    with Store(db) as st:
        assert [(r["solver"], r["status"]) for r in st.runs()] == [("test-crash", "error"), ("greedy", "ok")]
    # its own --retry-errors reruns it: the old row goes, a new one comes
    assert main(_bench_args(db, "bench_helpers:CrashingSolver", "--retry-errors")) == 0
    with Store(db) as st:
        assert sorted((r["solver"], r["status"]) for r in st.runs()) == [("greedy", "ok"), ("test-crash", "error")]
        assert st.runs()[-1]["solver"] == "test-crash"


def test_store_file_alone_holds_every_committed_row(tmp_path, make_instance):
    # a killed writer never closes its connection: copy the .sqlite alone while it is still open
    ref = InstanceRef.from_instance(make_instance(3, 1))
    st = Store(tmp_path / "r.sqlite")
    try:
        st.add_instance(ref)
        for seed in range(5):
            assert st.insert_run(_row(ref, seed=seed))
        shutil.copyfile(tmp_path / "r.sqlite", tmp_path / "copy.sqlite")
    finally:
        st.close()
    conn = sqlite3.connect(tmp_path / "copy.sqlite")
    try:
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 5
    finally:
        conn.close()


def _corrupt_store(path, make_instance) -> None:
    ref = InstanceRef.from_instance(make_instance(3, 1))
    with Store(path) as st:
        st.add_instance(ref)
        for seed in range(300):
            st.insert_run(_row(ref, seed=seed, error="x" * 200))
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) > 20 * page
    data[10 * page : 12 * page] = b"\x5a" * (2 * page)  # two pages in the middle of the runs table
    path.write_bytes(bytes(data))


def test_corrupt_store_is_refused_by_bench_and_report(tmp_path, make_instance, capsys):
    db = tmp_path / "r.sqlite"
    _corrupt_store(db, make_instance)
    before = db.read_bytes()
    bad(capsys, *_bench_args(db, "greedy"), words=(str(db), "corrupt"))
    assert db.read_bytes() == before  # not written to
    bad(capsys, "report", "--db", db, "--out", tmp_path / "rep", "--no-bounds", words=(str(db), "corrupt"))
    assert not (tmp_path / "rep").exists()


def _foreign_db(path) -> None:
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    conn.execute("INSERT INTO notes (text) VALUES ('keep me')")
    conn.commit()
    conn.close()


def test_report_and_bench_refuse_another_tools_database_untouched(tmp_path, capsys):
    db = tmp_path / "other.sqlite"
    _foreign_db(db)
    before = db.read_bytes()
    bad(capsys, "report", "--db", db, "--out", tmp_path / "rep", "--no-bounds", words=(str(db), "schema_version"))
    bad(capsys, *_bench_args(db, "greedy"), words=(str(db), "schema_version"))
    assert db.read_bytes() == before  # no table added, still in its own journal mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.sqlite"]


def test_store_of_another_schema_version_is_refused(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    assert main(_bench_args(db, "greedy")) == 0
    conn = sqlite3.connect(db)
    conn.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    bad(capsys, "report", "--db", db, "--out", tmp_path / "rep", "--no-bounds", words=("schema_version '99'",))
    bad(capsys, *_bench_args(db, "greedy"), words=("schema_version '99'",))


def test_report_reads_the_store_read_only(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    assert main(_bench_args(db, "greedy")) == 0
    before = db.read_bytes()
    assert main(["report", "--db", str(db), "--out", str(tmp_path / "rep"), "--no-bounds"]) == 0
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.sqlite", "rep"]  # no -wal, -shm, -journal
    with Store(db, readonly=True) as st:  # the connection itself cannot write
        assert len(st.runs()) == 1
        with pytest.raises(sqlite3.OperationalError, match="readonly"):
            st.conn.execute("DELETE FROM runs")
