"""The core commands end to end through ``python -m mrta_opt``: generate -> solve -> evaluate,
``mrta solvers``, and bad input: exit 2, exactly one line on stderr, no traceback, and no
(half-)written output file. Each class of bad input runs once as a subprocess; the long
parametrized lists call :func:`mrta_opt.cli.main` in-process (same code path after
argument parsing, a second each cheaper), where a traceback would be an uncaught exception."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from mrta_opt.solvers import registry
from tests.cli_checks import expect_bad_input as main_bad_input

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
BAD = DATA / "bad"


def mrta(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mrta_opt", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def assert_bad_input(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrta: error: "), proc.stderr
    for w in words:
        assert w in lines[0]


def _exact_solver() -> str | None:
    for name in ("brute-force", "milp", "cpsat"):
        try:
            registry.get(name)
        except InputError:
            continue
        return name
    return None


def test_generate_solve_evaluate(tmp_path):
    out = tmp_path / "set"
    gen = mrta("generate", "--family", "uniform", "--n", "6", "--m", "2", "--seeds", "0-1", "--out", out)
    assert gen.returncode == 0, gen.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert [e["file"] for e in manifest["instances"]] == ["uniform-n6-m2-k3-s0.json", "uniform-n6-m2-k3-s1.json"]
    inst = out / "uniform-n6-m2-k3-s0.json"
    solver = _exact_solver()
    if solver is None:  # no exact solver module yet: evaluate an empty plan instead
        sol = tmp_path / "sol.json"
        sol.write_text(
            json.dumps({"format": "mrta-solution/1", "instance": "x", "solver": "hand", "routes": {}, "objective": 0.0})
        )
    else:
        sol = tmp_path / "sol.json"
        done = mrta("solve", inst, "--solver", solver, "--time-limit", "20", "-o", sol)
        assert done.returncode == 0, done.stderr
        assert json.loads(sol.read_text())["optimal"] is True
    ev = mrta("evaluate", inst, sol, "--json")
    assert ev.returncode == 0, ev.stderr
    report = json.loads(ev.stdout)
    assert report["feasible"] is True
    assert report["objective"] == pytest.approx(json.loads(sol.read_text())["objective"], abs=1e-9)


def test_evaluate_hand_checked_and_infeasible():
    ok = mrta("evaluate", DATA / "tiny.json", DATA / "tiny_solution.json")
    assert ok.returncode == 0 and ok.stdout.startswith("objective 7.000000")
    bad = mrta("evaluate", DATA / "tiny.json", DATA / "tiny_solution_overfull.json")
    assert bad.returncode == 1 and "INFEASIBLE" in bad.stdout and "exceeded by 2" in bad.stdout


def test_solvers_lists_the_builtins():
    proc = mrta("solvers")
    assert proc.returncode == 0
    listed = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    for name in registry.BUILTIN:
        assert name in listed


@pytest.mark.parametrize(
    "file, words",
    [
        ("wrong_format.json", ["format"]),
        ("missing_format.json", ["format", "missing"]),
        ("negative_capacity.json", ["robots[1].capacity[0]"]),
        ("ragged_demand.json", ["tasks[2].demand"]),
        ("duplicate_task_id.json", ["duplicate"]),
        ("non_numeric_reward.json", ["tasks[0].reward"]),
        ("off_map.json", ["off the map"]),
        ("k_mismatch.json", ["capacity"]),
        ("nan_literal.json", ["NaN"]),
        ("malformed.json", ["malformed JSON"]),
    ],
)
def test_bad_instance_files(capsys, file, words):
    main_bad_input(capsys, "evaluate", BAD / file, DATA / "tiny_solution.json", words=words)


def test_bad_instance_file_subprocess():
    assert_bad_input(
        mrta("evaluate", BAD / "ragged_demand.json", DATA / "tiny_solution.json"),
        "tasks[2].demand: expected 2 values, got 1",
    )


def test_bad_instance_leaves_no_solution_file(tmp_path):
    target = tmp_path / "out.json"
    assert_bad_input(mrta("solve", BAD / "ragged_demand.json", "--solver", "greedy", "-o", target))
    assert not target.exists() and not list(tmp_path.iterdir())
    target.write_text("old\n")
    assert_bad_input(mrta("solve", BAD / "malformed.json", "--solver", "greedy", "-o", target))
    assert target.read_text() == "old\n"


@pytest.mark.parametrize(
    "args, words",
    [
        (["--solver", "no-such-solver"], ["unknown solver"]),
        (["--solver", "greedy", "--params", "{not json"], ["--params"]),
        (["--solver", "greedy", "--params", "[1]"], ["--params", "JSON object"]),
        (["--solver", "greedy", "--time-limit", "0"], ["--time-limit"]),
        (["--solver", "greedy", "--time-limit", "abc"], ["--time-limit"]),
    ],
)
def test_bad_solve_arguments(capsys, tmp_path, args, words):
    target = tmp_path / "out.json"
    main_bad_input(capsys, "solve", DATA / "tiny.json", *args, "-o", target, words=words)
    assert not target.exists()


def test_missing_files(capsys):
    main_bad_input(capsys, "evaluate", DATA / "nope.json", DATA / "tiny_solution.json", words=["no such file"])
    main_bad_input(capsys, "evaluate", DATA / "tiny.json", DATA / "tiny.json", words=["format"])


@pytest.mark.parametrize(
    "args, words",
    [
        (["--family", "nope"], ["--family"]),
        (["--family", "uniform", "--n", "-1"], ["n"]),
        (["--family", "uniform", "--m", "0"], ["m"]),
        (["--family", "uniform", "--n", "200000"], ["n"]),
        (["--family", "uniform", "--k", "x"], ["--k"]),
        (["--family", "uniform", "--seeds", "5-2"], ["--seeds"]),
        (["--family", "uniform", "--option", "supply"], ["--option"]),
        (["--family", "uniform", "--option", "supply=-2"], ["options.supply"]),
        (["--family", "paper-idealized", "--m", "6"], ["m = k + 1"]),
    ],
)
def test_bad_generate_arguments(capsys, tmp_path, args, words):
    out = tmp_path / "set"
    main_bad_input(capsys, "generate", *args, "--out", out, words=words)
    assert not out.exists()


def test_bad_generate_subprocess(tmp_path):
    out = tmp_path / "set"
    assert_bad_input(mrta("generate", "--family", "uniform", "--n", "-1", "--out", out), "n:")
    assert not out.exists()


def test_bad_vrplib_import(capsys, tmp_path):
    junk = tmp_path / "junk.vrp"
    junk.write_text("hello\n")
    target = tmp_path / "out.json"
    assert_bad_input(mrta("import-vrplib", junk, "-o", target))
    assert not target.exists()
    main_bad_input(capsys, "import-vrplib", tmp_path / "missing.vrp", words=["no such file"])
    main_bad_input(capsys, "import-vrplib", junk, junk, words=["--out-dir"])


def test_argparse_errors_are_one_line(capsys):
    assert_bad_input(mrta("no-such-command"))
    main_bad_input(capsys, "solve")


def test_unwritable_output_path(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    main_bad_input(
        capsys,
        "solve",
        DATA / "tiny.json",
        "--solver",
        "greedy",
        "--time-limit",
        "1",
        "-o",
        blocker / "sol.json",
        words=["cannot write here"],
    )
    main_bad_input(
        capsys,
        "solve",
        DATA / "tiny.json",
        "--solver",
        "greedy",
        "--time-limit",
        "1",
        "-o",
        tmp_path,
        words=["is a directory"],
    )
    main_bad_input(capsys, "generate", "--family", "uniform", "--out", blocker, words=["not a directory"])
    assert blocker.read_text() == "x"


def test_generate_options_reach_the_manifest(capsys, tmp_path):
    out = tmp_path / "set"
    assert (
        main(["generate", "--family", "limited-robots", "--seeds", "0,2", "--option", "supply=0.5", "--out", str(out)])
        == 0
    )
    manifest = json.loads((out / "manifest.json").read_text())
    (call,) = manifest["parameters"]
    assert call["options"]["supply"] == 0.5 and call["seeds"] == [0, 2] and (call["n"], call["m"]) == (50, 6)
    assert [e["seed"] for e in manifest["instances"]] == [0, 2]


def test_out_dash_means_stdout_and_writes_no_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    inst = ROOT / "instances" / "tiny"
    path = sorted(p for p in inst.glob("*.json") if p.name not in ("manifest.json", "best_known.json"))[0]
    assert main(["solve", str(path), "--solver", "greedy", "-o", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["format"].startswith("mrta-solution")
    vrp = ROOT / "instances" / "cvrplib" / "vrplib" / "P-n16-k8.vrp"
    assert main(["import-vrplib", str(vrp), "-o", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["format"].startswith("mrta-instance")
    assert not (tmp_path / "-").exists()


def test_simulate_refuses_out_dash_in_one_line(capsys):
    scen = sorted((ROOT / "instances" / "paper-dynamic").glob("paper-dynamic-*.json"))[0]
    assert main(["simulate", str(scen), "--policy", "greedy", "-o", "-"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err
