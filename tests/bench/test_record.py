"""The run record: frozen from the store to the report, the variant label its own field."""

import dataclasses

import pytest

from bench_helpers import GreedyTestSolver
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.record import RunRecord
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.sections import collect
from mrta_opt.bench.store import Store


def test_rows_are_frozen_records_and_labels_never_rewrite_the_solver(tmp_path, make_instance):
    refs = [InstanceRef.from_instance(make_instance(5, 2, seed=s), set_name="t") for s in (0, 1)]
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        for limit in (1.0, 2.0):  # one solver at two time limits: two variants
            run_jobs(make_jobs(refs, [GreedyTestSolver()], [0], limit), st, InlineExecutor(), progress=False)
        runs = st.runs()
        assert all(isinstance(r, RunRecord) for r in runs)
        with pytest.raises(dataclasses.FrozenInstanceError):
            runs[0].solver = "renamed"
        with pytest.raises(TypeError):
            runs[0]["solver"] = "renamed"  # type: ignore[index]
        data = collect(st, bounds=False)
    rows = data.sets[0].rows
    assert {r.solver for r in rows} == {"test-greedy"}  # the registered name, untouched
    assert {r.label for r in rows} == {"test-greedy (1 s)", "test-greedy (2 s)"}
    assert data.sets[0].base_of == {"test-greedy (1 s)": "test-greedy", "test-greedy (2 s)": "test-greedy"}
    assert {r.solver for r in data.runs} == {"test-greedy"} and all(r.label is None for r in data.runs)


def test_a_record_takes_only_its_own_fields():
    r = RunRecord.of({"solver": "ga", "n": 3})
    assert r["solver"] == r.solver == "ga" and r.get("gap") is None and {**r}["n"] == 3
    assert r.with_(label="ga (1 s)").label == "ga (1 s)" and r.label is None
    with pytest.raises(TypeError, match="solver_base"):
        RunRecord.of({"solver": "ga", "solver_base": "ga"})
