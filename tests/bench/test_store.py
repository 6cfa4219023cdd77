import sqlite3

from mrta_opt.bench.jobs import InstanceRef, Job, canonical_json
from mrta_opt.bench.store import Store


def _row(ref, solver="s", seed=0, **kw):
    job = Job(instance=ref, solver=solver, seed=seed, time_limit=1.0, params=kw.pop("params", None))
    base = {"kind": "static", "instance_sha256": ref.sha256, "instance_name": ref.name,
            "instance_set": "t", "n": ref.n, "m": ref.m, "k": ref.k, "solver": job.solver_name,
            "params": job.params_json, "seed": seed, "time_limit": 1.0, "status": "ok",
            "objective": 1.5, "feasible": True, "optimal": False, "trace": [[0.1, 1.5]],
            "routes": {"A0": ["T1"]}, "versions": {"numpy": "x"}}
    base.update(kw)
    return base


def test_wal_unique_key_and_json_roundtrip(tmp_path, make_instance):
    ref = InstanceRef.from_instance(make_instance(4, 2), set_name="t")
    with Store(tmp_path / "r.sqlite") as st:
        assert st.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        st.add_instance(ref)
        st.add_instance(ref)  # idempotent
        assert st.insert_run(_row(ref)) is True
        assert st.insert_run(_row(ref, objective=99.0)) is False  # same key: ignored, not replaced
        assert st.insert_run(_row(ref, seed=1)) is True
        rows = st.runs()
        assert [r["seed"] for r in rows] == [0, 1]
        assert rows[0]["objective"] == 1.5 and rows[0]["trace"] == [[0.1, 1.5]]
        assert rows[0]["routes"] == {"A0": ["T1"]} and rows[0]["feasible"] is True
        assert st.existing_keys() == {("static", ref.sha256, "s", "{}", 0, 1.0),
                                      ("static", ref.sha256, "s", "{}", 1, 1.0)}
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
        assert st.delete_errors() == 1
        assert [r["seed"] for r in st.runs()] == [0]
