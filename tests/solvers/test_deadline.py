"""Large legal instances under a short time limit (break-it pass, HIGH): at n = 10 000 the
heuristics took 11-25 s and 5-7 GB for a 2 s limit and returned an empty plan reported as
success. Every heuristic now checks its deadline inside its loops, keeps its best plan, falls
back on the cheap first plan (:mod:`mrta_opt.solvers.deadline`) and says so in ``info``.

The one wall-clock assertion allowed (the contract's ``1.1 x limit + 0.5 s``); n = 2 000,
m = 40 at 1 s reproduces the overrun on the old code (greedy: 10 s, OR-Tools 5.8 s and an
empty plan, PyVRP 7.9 s at 2 s)."""

from __future__ import annotations

import numpy as np
import pytest

from mrta_opt.budget import PROMISE
from mrta_opt.cli import main
from mrta_opt.generate import generate
from mrta_opt.routes.validate import feasible
from mrta_opt.solvers.base import Trace
from mrta_opt.solvers.deadline import model_cap, model_tasks, restrict, stop_info, stop_message
from mrta_opt.solvers.run import solve

SLACK = PROMISE.allowed  # the contract's 1.1 x limit + 0.5 s (mrta_opt/budget/overrun.py)
HEURISTICS = ["greedy", "auction", "cbba", "ga", "pso", "ortools", "pyvrp"]


@pytest.fixture(scope="module")
def large():
    return generate("uniform", n=2000, m=40, k=3, seed=0)


@pytest.mark.parametrize("name", HEURISTICS)
def test_large_instance_returns_within_the_limit_with_a_plan_or_the_flag(large, name):
    sol, res = solve(name, large, time_limit=1.0, seed=0)
    assert sol.runtime_s <= SLACK(1.0), (name, sol.runtime_s)
    assert sol.feasible
    served = sum(len(r) for r in res.routes)
    assert served > 0 or res.info.get("empty_at_deadline") is True, (name, res.info)
    assert sol.objective > 0 or res.info.get("empty_at_deadline") is True
    if res.info.get("stopped") is not None:
        assert res.info["stopped"] == "time_limit"


@pytest.mark.parametrize("name", ["greedy", "auction", "cbba", "ga", "pso"])
def test_no_time_for_any_plan_says_so(large, name):
    # 0.1 ms: not even the first plan's first round fits; the empty plan comes with the flag
    sol, res = solve(name, large, time_limit=1e-4, seed=0)
    assert not any(res.routes) and sol.objective == 0
    assert res.info["stopped"] == "time_limit" and res.info["empty_at_deadline"] is True


def test_mrta_solve_prints_one_line_for_an_empty_plan_at_the_deadline(capsys, tmp_path, large):
    path = tmp_path / "large.json"
    large.dump(path)
    capsys.readouterr()
    code = main(["solve", str(path), "--solver", "greedy", "--time-limit", "0.0001", "-o", str(tmp_path / "s.json")])
    err = capsys.readouterr().err.splitlines()
    assert code == 0
    assert err == ["greedy: time limit reached before any plan; returning the empty plan"]


def test_no_flag_when_the_limit_does_not_bind():
    inst = generate("uniform", n=12, m=3, k=3, seed=1)
    for name, params in (
        ("greedy", {}),
        ("auction", {}),
        ("cbba", {}),
        ("ga", {"generations": 5}),
        ("pso", {"iterations": 5}),
    ):
        _, res = solve(name, inst, time_limit=60.0, seed=0, params=params)
        assert "stopped" not in res.info and "empty_at_deadline" not in res.info, name


def test_stop_info_and_message():
    inst = generate("uniform", n=5, m=2, k=3, seed=0)
    trace = Trace(inst)
    assert stop_info(trace, False) == {}
    assert stop_info(trace, True) == {"stopped": "time_limit", "empty_at_deadline": True}
    assert stop_message("ga", stop_info(trace, True)) == (
        "ga: time limit reached before any plan; returning the empty plan"
    )
    trace.offer([[0], []], value=1.0)
    assert stop_info(trace, True) == {"stopped": "time_limit"}
    assert stop_message("ga", stop_info(trace, True)) is None


def test_capped_model_keeps_the_first_plan_and_maps_back(large):
    assert model_cap(2.0, 2000) == 707 and model_cap(10.0, 2000) == 1581 and model_cap(100.0, 2000) == 2000
    first = [[5, 3], [], [1999]] + [[] for _ in range(37)]
    keep = model_tasks(large, first, 10)
    assert len(keep) == 10 and {3, 5, 1999} <= set(keep.tolist()) and np.all(np.diff(keep) > 0)
    sub = restrict(large, keep)
    assert sub.n == 10 and sub.task_ids == tuple(large.task_ids[j] for j in keep)
    assert np.array_equal(sub.task_pos, large.task_pos[keep]) and np.array_equal(sub.reward, large.reward[keep])
    assert feasible(sub, [[0]] + [[] for _ in range(39)])
