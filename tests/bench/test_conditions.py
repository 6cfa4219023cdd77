import platform
import sqlite3

from bench_helpers import GreedyTestSolver
from mrta_opt.bench import conditions
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import Store


def _store(db, make_instance):
    refs = [InstanceRef.from_instance(make_instance(5, 2, seed=s), set_name="t") for s in (0, 1)]
    with Store(db) as st:
        run_jobs(
            make_jobs(refs, [GreedyTestSolver(), "milp"], [0, 1], 1.5, {"milp": {"threads": 1}}),
            st,
            InlineExecutor(),
            progress=False,
        )
        return st.runs(), st.sweeps()


def test_a_sweep_records_machine_threads_packages_and_workers(tmp_path, make_instance):
    runs, sweeps = _store(tmp_path / "r.sqlite", make_instance)
    assert len(sweeps) == 1 and sweeps[0]["finished_at"] >= sweeps[0]["started_at"]
    c = sweeps[0]["conditions"]
    assert c["executor"] == "inline" and c["workers"] == 1 and c["jobs"] == 8
    assert c["time_limits"] == [1.5] and c["seeds"] == [0, 1] and c["solvers"] == ["milp", "test-greedy"]
    assert c["solver_threads"] == {"milp": {"threads": 1}}  # the override, not the default 2
    assert c["machine"]["python"].startswith(platform.python_version())
    assert c["machine"]["logical_cpus"] >= 1 and "numpy" in c["packages"] and "mrta-opt" in c["packages"]
    assert conditions.sweeps_of(runs, sweeps) == {sweeps[0]["id"]: [r["id"] for r in runs]}
    # a second run with nothing left to do records no sweep
    with Store(tmp_path / "r.sqlite") as st:
        refs = [InstanceRef.from_instance(make_instance(5, 2, seed=0), set_name="t")]
        run_jobs(make_jobs(refs, [GreedyTestSolver()], [0], 1.5), st, InlineExecutor(), progress=False)
        assert len(st.sweeps()) == 1


def _block(runs, sweeps):
    head, rows = conditions.conditions_rows(runs, sweeps, ["t"])
    assert head == ["condition", "value"]
    return dict(rows)


def test_conditions_block_reads_the_sweep_back(tmp_path, make_instance):
    runs, sweeps = _store(tmp_path / "r.sqlite", make_instance)
    block = _block(runs, sweeps)
    assert block["time limit per solve or round (s), t"] == "1.5 (milp, test-greedy)"
    assert block["seeds per job, t"] == "2 (milp, test-greedy)"
    assert block["executor, workers"] == "inline, 1 workers"
    assert block["runs with recorded conditions"] == f"{len(runs)} of {len(runs)} (1 sweep(s))"
    assert block["CPU model"] == str(conditions.cpu_model())
    assert block["Python"].startswith(platform.python_version())
    assert block["solver threads"] == "milp: threads=1"
    assert block["numpy"] == sweeps[0]["conditions"]["packages"]["numpy"]
    assert block["torch"] != conditions.NOT_RECORDED  # the row's versions say it (installed or not)


def test_an_old_store_says_not_recorded_instead_of_guessing(tmp_path, make_instance):
    db = tmp_path / "r.sqlite"
    _store(db, make_instance)
    con = sqlite3.connect(db)  # as written before sweeps and the torch version were recorded
    con.execute("DROP TABLE sweeps")
    con.execute("UPDATE runs SET versions = json_remove(versions, '$.torch')")
    con.commit()
    con.close()
    with Store(db, readonly=True) as st:
        runs, sweeps = st.runs(), st.sweeps()
    assert sweeps == []
    block = _block(runs, sweeps)
    for key in (
        "CPU model",
        "cores (logical / physical / usable)",
        "executor, workers",
        "Python",
        "torch",
        "solver threads",
        "thread environment",
    ):
        assert block[key] == conditions.NOT_RECORDED, key
    assert block["numpy"] == runs[0]["versions"]["numpy"]  # what every row recorded still shows
    assert block["runs with recorded conditions"].startswith(f"0 of {len(runs)}")
