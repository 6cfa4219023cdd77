import json
import sys
import types

import pytest

from mrta_opt.bench.gaps import gap, gap_table, integrity_failures, references, solver_order, with_gaps
from mrta_opt.bench.jobs import InstanceRef
from mrta_opt.bench.latency import latency_table, time_to_target
from mrta_opt.bench.store import Store


class DB:
    """A store filled with hand-written rows."""

    def __init__(self, path, make_instance, folder=None):
        self.st = Store(path)
        self.refs = []
        for i in range(3):
            inst = make_instance(4 + i, 2, seed=i)
            p = ""
            if folder is not None:
                p = str(folder / f"i{i}.json")
                inst.dump(p)
            ref = InstanceRef.from_instance(inst, set_name="t", path=p)
            self.st.add_instance(ref)
            self.refs.append(ref)

    def add(self, i, solver, objective, *, seed=0, optimal=False, feasible=True, status="ok", trace=None, runtime=1.0):
        ref = self.refs[i]
        self.st.insert_run(
            {
                "kind": "static",
                "instance_sha256": ref.sha256,
                "instance_name": ref.name,
                "instance_set": "t",
                "n": ref.n,
                "m": ref.m,
                "k": ref.k,
                "solver": solver,
                "params": "{}",
                "seed": seed,
                "time_limit": 1.0,
                "status": status,
                "objective": objective,
                "feasible": feasible if status == "ok" else None,
                "optimal": optimal,
                "runtime": runtime,
                "trace": trace if trace is not None else [[runtime, objective]],
                "routes": {},
            }
        )


def test_gap_formula():
    assert gap(100.0, 90.0) == pytest.approx(0.1)
    assert gap(-50.0, -60.0) == pytest.approx(0.2)  # negative optimum: divide by |reference|
    assert gap(0.0, 0.0) == 0.0
    assert gap(10.0, 10.0 - 1e-9) == 0.0


def test_reference_kinds_and_gaps(tmp_path, make_instance):
    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(0, "milp", 10.0, optimal=True)
    db.add(0, "cpsat", 10.0 + 1e-8, optimal=True)
    db.add(0, "greedy", 9.0)
    db.add(1, "cpsat", 20.0, optimal=True)
    db.add(1, "greedy", 15.0)
    db.add(2, "greedy", 7.0, seed=0)
    db.add(2, "greedy", 8.0, seed=1)
    db.add(2, "ga", 0.0, feasible=False)
    db.add(2, "milp", None, status="refused")
    refs = references(db.st, bounds=False)
    kinds = {r.name: (r.kind, r.value) for r in refs.values()}
    assert kinds[db.refs[0].name] == ("certified", pytest.approx(10.0))
    assert kinds[db.refs[1].name] == ("proven", 20.0)
    assert kinds[db.refs[2].name] == ("best-known", 8.0)
    rows = with_gaps(db.st.runs(), refs)
    g = {(r["instance_name"], r["solver"], r["seed"]): r["gap"] for r in rows}
    assert g[(db.refs[0].name, "greedy", 0)] == pytest.approx(0.1)
    assert g[(db.refs[1].name, "greedy", 0)] == pytest.approx(0.25)
    assert g[(db.refs[2].name, "greedy", 0)] == pytest.approx(0.125)
    assert g[(db.refs[2].name, "ga", 0)] is None  # infeasible plans have no gap
    table = {(e["solver"], e["n"]): e for e in gap_table(rows)}
    e = table[("greedy", 6)]
    assert e["median_gap"] == pytest.approx(0.0625) and e["solved"] == 0.5
    assert table[("milp", 6)]["refused"] == 1 and table[("milp", 6)]["solved"] is None
    assert table[("ga", 6)]["infeasible"] == 1 and table[("ga", 6)]["solved"] == 0.0
    assert solver_order(rows)[:2] == ["cpsat", "milp"] and solver_order(rows)[-1] == "ga"
    fails = integrity_failures(db.st)
    assert len(fails) == 1 and "infeasible plan" in fails[0]


def test_disagreement_and_beating_an_optimum_fail(tmp_path, make_instance):
    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(0, "milp", 10.0, optimal=True)
    db.add(0, "cpsat", 11.0, optimal=True)
    db.add(1, "milp", 5.0, optimal=True)
    db.add(1, "pyvrp", 5.0 + 1e-3)
    db.add(2, "milp", 3.0, optimal=True)
    db.add(2, "pyvrp", 3.0 + 1e-8)  # within tolerance: fine
    refs = references(db.st, bounds=False)
    r0 = refs[db.refs[0].sha256]
    assert r0.kind == "best-known" and r0.value == 11.0 and "disagree" in r0.disagreement
    fails = integrity_failures(db.st)
    assert len(fails) == 2
    assert any("proven optima disagree" in f for f in fails)
    assert any("pyvrp" in f and "beats the proven optimum" in f for f in fails)


def test_best_known_file_and_bound_fallback(tmp_path, make_instance, monkeypatch):
    folder = tmp_path / "set"
    db = DB(tmp_path / "r.sqlite", make_instance, folder=folder)
    (folder / "best_known.json").write_text(json.dumps({db.refs[0].name: {"objective": 12.0, "source": "published"}}))
    db.add(0, "greedy", 9.0)
    db.add(1, "greedy", 9.0, feasible=False)
    calls = []
    fake = types.ModuleType("mrta_opt.solvers.bound")
    fake.upper_bound = lambda inst: calls.append(inst.name) or 40.0
    monkeypatch.setitem(sys.modules, "mrta_opt.solvers.bound", fake)
    refs = references(db.st, colgen_budget_s=0)  # no column-generation bound: the fallbacks
    r0, r1, r2 = (refs[r.sha256] for r in db.refs)
    assert (r0.kind, r0.value, r0.bound) == ("best-known", 12.0, 40.0) and "published" in r0.source
    assert (r1.kind, r1.value) == ("bound", 40.0)  # no feasible run: the relaxation bound
    assert (r2.kind, r2.value) == ("bound", 40.0)
    assert len(calls) == 3
    references(db.st, colgen_budget_s=0)
    assert len(calls) == 3  # cached in the bounds table
    assert db.st.bound(db.refs[1].sha256)["value"] == 40.0
    # a best_known.json entry above a proven optimum is an integrity failure
    db.add(0, "milp", 10.0, optimal=True)
    assert any("best_known.json" in f for f in integrity_failures(db.st))


def test_latency_and_time_to_target(tmp_path, make_instance):
    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(0, "milp", 100.0, optimal=True, runtime=2.0, trace=[[0.5, 50.0], [1.0, 96.0], [1.5, 100.0]])
    db.add(0, "greedy", 99.5, runtime=0.01, trace=[])
    db.add(0, "ga", 90.0, runtime=3.0, trace=[[0.2, 90.0]])
    rows = with_gaps(db.st.runs(), references(db.st, bounds=False))
    by = {r["solver"]: r for r in rows}
    assert time_to_target(by["milp"], 0.05) == 1.0 and time_to_target(by["milp"], 0.01) == 1.5
    assert time_to_target(by["greedy"], 0.01) == 0.01  # no trace: its final plan at its runtime
    assert time_to_target(by["ga"], 0.05) is None
    lat = {e["solver"]: e for e in latency_table(rows)}
    assert lat["milp"]["p50"] == 2.0 and lat["milp"]["ttt1_median"] == 1.5
    assert lat["ga"]["ttt5_share"] == 0.0 and lat["ga"]["ttt5_median"] is None


def test_solver_bounds_cap_every_plan(tmp_path, make_instance):
    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(0, "cpsat", 8.0)
    db.st.conn.execute("UPDATE runs SET bound = 9.5 WHERE solver = 'cpsat'")
    db.add(0, "greedy", 9.0)
    refs = references(db.st, bounds=False)
    r0 = refs[db.refs[0].sha256]
    assert (r0.kind, r0.value, r0.bound) == ("best-known", 9.0, 9.5)
    assert not integrity_failures(db.st)
    db.add(0, "ga", 9.7)  # above cpsat's proven bound: impossible
    fails = integrity_failures(db.st)
    assert (
        len(fails) == 1 and "the bound 9.5 proved by cpsat seed 0 is below 1 feasible plan(s), best ga 9.7" in fails[0]
    )


def test_colgen_bound_is_the_reference_without_a_proof(tmp_path, make_instance):
    from mrta_opt.solvers.run import solve

    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(0, "milp", 10.0, optimal=True)
    db.add(1, "greedy", 1.0)  # instances 1 (a feasible run) and 2 (none) have no proof
    refs = references(db.st)
    r0, r1, r2 = (refs[r.sha256] for r in db.refs)
    assert r0.kind == "proven"
    for r, inst_ref in ((r1, db.refs[1]), (r2, db.refs[2])):
        opt = solve("brute-force", db.st.instance(inst_ref.sha256), time_limit=60)[0].objective
        assert r.kind == "colgen bound" and r.value >= opt - 1e-9 and r.bound == r.value
        assert "LP optimum" in r.source
        assert db.st.bound(inst_ref.sha256 + ":colgen")["method"] == "colgen"  # cached
    assert "best known 1" in r1.source
    rows = {r["instance_name"]: r for r in with_gaps(db.st.runs(), refs)}
    assert rows[r1.name]["ref_kind"] == "colgen bound"
    assert rows[r1.name]["gap"] == pytest.approx((r1.value - 1.0) / abs(r1.value))
    assert not integrity_failures(db.st, refs=refs)
    # a plan above the bound is an integrity failure
    db.add(1, "pso", r1.value + 1.0)
    refs = references(db.st, bounds=False)  # cached bounds are used without computing
    assert refs[r1.sha256].kind == "colgen bound"
    fails = integrity_failures(db.st, refs=refs)
    assert len(fails) == 1 and "below 1 feasible plan" in fails[0] and "pso" in fails[0]
    # without bounds and nothing cached: best-known as before
    db2 = DB(tmp_path / "r2.sqlite", make_instance)
    db2.add(1, "greedy", 1.0)
    assert references(db2.st, bounds=False)[db2.refs[1].sha256].kind == "best-known"


def test_stopped_colgen_bound_is_used_then_recomputed_with_more_time(tmp_path, make_instance):
    db = DB(tmp_path / "r.sqlite", make_instance)
    db.add(1, "greedy", 1.0)
    sha = db.refs[1].sha256
    db.st.put_bound(sha + ":colgen", 99.0, "colgen-stopped", 1.0)  # a Lagrangian bound after 1 s
    ref = references(db.st, bounds=False)[sha]
    assert (ref.kind, ref.value) == ("colgen bound", 99.0) and "stopped" in ref.source
    ref = references(db.st, colgen_limit_s=120.0)[sha]  # more time than it had: computed again
    assert ref.kind == "colgen bound" and ref.value < 99.0 and "LP optimum" in ref.source
    assert db.st.bound(sha + ":colgen")["method"] == "colgen"


def test_published_optimum_outranks_bounds_and_a_matched_bound_proves(tmp_path, make_instance):
    from mrta_opt.solvers.run import solve

    folder = tmp_path / "set"
    db = DB(tmp_path / "r.sqlite", make_instance, folder=folder)
    opt = [solve("brute-force", db.st.instance(r.sha256), time_limit=60)[0].objective for r in db.refs]
    (folder / "best_known.json").write_text(
        json.dumps({db.refs[0].name: {"objective": opt[0], "source": "CVRPLIB published optimum"}})
    )
    db.add(0, "greedy", opt[0] - 1.0)
    db.add(1, "brute-force-copy", opt[1])  # the optimum found, but no run proved it
    refs = references(db.st)
    r0, r1 = refs[db.refs[0].sha256], refs[db.refs[1].sha256]
    assert (r0.kind, r0.value) == ("proven", opt[0]) and "published optimum" in r0.source
    # instance 1: the LP bound over routes is integral here and equals the best plan: a proof
    assert (r1.kind, r1.value) == ("proven", pytest.approx(opt[1])) and "column-generation bound" in r1.source
    db.add(1, "greedy", opt[1] - 2.0)  # a worse plan does not change it
    assert references(db.st)[db.refs[1].sha256].kind == "proven"


def test_time_aware_bound_is_the_reference_of_an_episodes_only_instance(tmp_path):
    from mrta_opt.dynamic.policies import AuctionPolicy
    from mrta_opt.dynamic.scenario import staggered_arrivals
    from mrta_opt.dynamic.simulator import simulate
    from mrta_opt.solvers.colgen.cg import colgen_bound
    from tests.conftest import random_instance

    # seed 2: the horizon and the one-at-a-time limit bind (the time-aware bound is lower)
    inst = staggered_arrivals(
        random_instance(10, 4, seed=2), interval=12.0, batch=(1, 2), seed=2, max_active_robots=2, horizon=30.0
    )
    st = Store(tmp_path / "r.sqlite")
    ref = InstanceRef.from_instance(inst, set_name="t", path="")
    st.add_instance(ref)
    ret = simulate(inst, AuctionPolicy()).return_

    def add(kind, solver, objective):
        st.insert_run(
            {
                "kind": kind,
                "instance_sha256": ref.sha256,
                "instance_name": ref.name,
                "instance_set": "t",
                "n": ref.n,
                "m": ref.m,
                "k": ref.k,
                "solver": solver,
                "params": "{}",
                "seed": 0,
                "time_limit": 1.0,
                "status": "ok",
                "objective": objective,
                "feasible": True,
                "optimal": False,
                "runtime": 1.0,
                "trace": [[1.0, objective]],
                "routes": {},
            }
        )

    add("dynamic", "auction", ret)
    r = references(st)[ref.sha256]
    static = colgen_bound(inst, time_limit=60).value
    assert r.kind == "colgen bound" and "time-aware" in r.source
    assert ret - 1e-9 <= r.value < static - 1e-6
    assert st.bound(ref.sha256 + ":colgen-timed")["method"] == "colgen"  # cached
    assert not integrity_failures(st)
    add("static", "greedy", 1.0)  # a static plan on it: the static bound is the reference again
    r = references(st)[ref.sha256]
    assert "time-aware" not in r.source and r.value == pytest.approx(static)
