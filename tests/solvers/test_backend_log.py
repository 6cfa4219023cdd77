"""``log = True`` (``mrta solve --verbose``): the back-end's own log on stderr; by default the
solvers print nothing at all, on stdout or stderr (captured at the file-descriptor level, so
the C++ back-ends' writes count too)."""

from __future__ import annotations

import json

import pytest

from mrta_opt.cli import main
from mrta_opt.solvers.run import solve
from tests.conftest import random_instance

#: solver -> (deterministic budget, a string only that back-end's own log writes)
BACKENDS = {
    "ortools": ({"solution_limit": 20}, "search.cc"),  # OR-Tools routing's log_search (absl logging)
    "pyvrp": ({"max_iterations": 50}, "PyVRP"),  # PyVRP's progress display header
    "milp": ({"greedy_start": False}, "HiGHS"),  # HiGHS's "Running HiGHS ..." banner
    "cpsat": ({"deterministic_time": 0.3, "greedy_start": False}, "CP-SAT"),  # "Starting CP-SAT solver"
}


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_log_goes_to_stderr_only(name, capfd):
    budget, marker = BACKENDS[name]
    inst = random_instance(8, 2, seed=5)
    capfd.readouterr()
    solve(name, inst, time_limit=5.0, seed=0, params={**budget, "log": True})
    out, err = capfd.readouterr()
    assert out == "", f"{name} wrote on stdout with log=True: {out[:200]!r}"
    assert marker in err, f"{name}: no {marker!r} in stderr: {err[:300]!r}"


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_silent_by_default(name, capfd):
    budget, _ = BACKENDS[name]
    inst = random_instance(8, 2, seed=5)
    capfd.readouterr()
    solve(name, inst, time_limit=5.0, seed=0, params=budget)
    out, err = capfd.readouterr()
    assert (out, err) == ("", ""), f"{name} printed by default: {out[:200]!r} {err[:200]!r}"


def test_cli_verbose_keeps_stdout_for_the_solution(tmp_path, capfd):
    path = tmp_path / "inst.json"
    random_instance(8, 2, seed=5).dump(path)
    capfd.readouterr()
    assert (
        main(
            [
                "solve",
                str(path),
                "--solver",
                "cpsat",
                "--verbose",
                "--params",
                '{"deterministic_time": 0.3, "greedy_start": false}',
            ]
        )
        == 0
    )
    out, err = capfd.readouterr()
    assert json.loads(out)["format"] == "mrta-solution/1"  # stdout: the solution alone
    assert "CP-SAT" in err


def test_cli_verbose_without_a_backend_log_says_so(tmp_path, capfd):
    path = tmp_path / "inst.json"
    random_instance(6, 2, seed=5).dump(path)
    capfd.readouterr()
    assert main(["solve", str(path), "--solver", "greedy", "--verbose"]) == 0
    out, err = capfd.readouterr()
    assert json.loads(out)["solver"] == "greedy"
    assert err.strip() == (
        "mrta solve: --verbose: greedy has no back-end log (solvers with one: ortools, pyvrp, milp, cpsat)"
    )
