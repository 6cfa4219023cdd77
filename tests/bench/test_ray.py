"""The Ray executor on a local Ray instance gives the same results as the process pool, on
instances/tiny with deterministic solvers (built-in greedy and auction, plus test solvers)."""

import os
from pathlib import Path

import pytest

from bench_helpers import CrashingSolver, GreedyTestSolver, HangingSolver, RefusingSolver
from mrta_opt.bench.executors import LocalExecutor, RayExecutor
from mrta_opt.bench.jobs import InstanceRef, load_instances, make_jobs
from mrta_opt.bench.runner import available_solvers, run_jobs
from mrta_opt.bench.store import Store

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    # Ray workers do not inherit this process's sys.path: point them at the test solvers.
    path = os.pathsep.join(p for p in (str(Path(__file__).parent), os.environ.get("PYTHONPATH")) if p)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield
    ray.shutdown()


def _results(db):
    with Store(db) as st:
        return {
            (r["instance_sha256"], r["solver"], r["seed"]): (r["status"], r["objective"], r["routes"])
            for r in st.runs()
        }


def test_ray_matches_local_pool(tmp_path, make_instance, local_ray):
    tiny = Path(__file__).resolve().parents[2] / "instances" / "tiny"
    if tiny.is_dir():
        refs = load_instances([tiny])
    else:
        refs = [InstanceRef.from_instance(make_instance(n, 3, seed=s)) for n, s in ((4, 0), (6, 1), (9, 2))]
    solvers = [s for s in ("greedy", "auction") if s in available_solvers()]  # deterministic built-ins
    solvers += [GreedyTestSolver(), RefusingSolver(), CrashingSolver()]
    jobs = make_jobs(refs, solvers, [0, 1], 1.0)
    big = sum(r.n > 5 for r in refs)
    rex = RayExecutor()
    assert rex.workers == 2 and not rex._started  # joined the running instance, did not start one
    with Store(tmp_path / "ray.sqlite") as st:
        s = run_jobs(jobs, st, rex, progress=False)
    rex.close()
    assert ray.is_initialized()  # close() leaves a Ray it did not start alone
    assert (s.ran, s.refused, s.errors) == (len(jobs), 2 * big, 2 * len(refs))
    assert s.ok == len(jobs) - 2 * big - 2 * len(refs) > 0
    lex = LocalExecutor(workers=2)
    try:
        with Store(tmp_path / "local.sqlite") as st:
            run_jobs(jobs, st, lex, progress=False)
    finally:
        lex.close()
    a, b = _results(tmp_path / "ray.sqlite"), _results(tmp_path / "local.sqlite")
    assert a == b and len(a) == len(jobs)
    assert sum(v[0] == "ok" for v in a.values()) == s.ok


def test_ray_cancels_a_solver_ignoring_its_time_limit(tmp_path, make_instance, local_ray):
    # issue 15 item 8: ray.wait had no timeout, so one hung solver hung the sweep forever
    refs = [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t") for n, s in ((4, 0), (7, 2))]
    jobs = make_jobs(refs, [HangingSolver(), GreedyTestSolver()], [0], 0.5)
    rex = RayExecutor(hard_factor=1.0, hard_slack=2.0)
    with Store(tmp_path / "ray.sqlite") as st:
        s = run_jobs(jobs, st, rex, progress=False)
        rows = st.runs()
    rex.close()
    assert s.ran == 4 and len(rows) == 4
    bad = [r for r in rows if r["status"] != "ok"]
    assert [(r["solver"], r["n"]) for r in bad] == [("test-hang", 7)]
    assert "hard time limit exceeded" in bad[0]["error"]
