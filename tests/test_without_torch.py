"""A bare install (no ``learned`` extra, so no torch): the learned solvers and policies say
"needs the learned extra (pip install ...)" instead of a traceback, ``--solvers all`` skips
them, and any import failure in a command is one line with exit 2.

torch's absence is simulated with ``sys.modules["torch"] = None`` (``import torch`` then
raises ImportError and ``find_spec`` finds nothing), in a subprocess where the CLI runs."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from mrta_opt.solvers import registry
from tests.cli_checks import expect_bad_input as bad

ROOT = Path(__file__).resolve().parents[1]
TINY = Path(__file__).parent / "data" / "tiny.json"
HINT = "needs the learned extra (pip install -c constraints.txt -e '.[learned]')"
#: the paper's policy (learned.three_layer.plugin); every plugin from learned/ may be marked, no built-in is
LEARNED = [n for n in registry.names() if n.startswith("three-layer")]
FROM_LEARNED = {n for n, info in registry.catalogue().items() if info.target.startswith("learned.")}
pytestmark = pytest.mark.skipif(not LEARNED, reason="the learned plugin's entry points are not installed")

NO_TORCH = "import sys; sys.modules['torch'] = None\nfrom mrta_opt.cli import main\nsys.exit(main(sys.argv[1:]))\n"


def mrta_without_torch(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", NO_TORCH, *map(str, args)], capture_output=True, text=True, cwd=ROOT, timeout=300
    )


def one_line_error(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrta: error: "), proc.stderr
    for w in words:
        assert w in lines[0]


def test_solvers_list_marks_the_learned_ones():
    proc = mrta_without_torch("solvers")
    assert proc.returncode == 0, proc.stderr
    marked = {line.split()[0] for line in proc.stdout.splitlines() if HINT in line}
    assert set(LEARNED) <= marked <= FROM_LEARNED


def test_solve_and_simulate_with_a_learned_solver_are_one_line(tmp_path):
    out = tmp_path / "sol.json"
    one_line_error(mrta_without_torch("solve", TINY, "--solver", "three-layer", "-o", out), "three-layer", HINT)
    one_line_error(mrta_without_torch("simulate", TINY, "--policy", "three-layer"), "three-layer", HINT)
    one_line_error(mrta_without_torch("simulate", TINY, "--policy", "rolling:three-layer"), HINT)
    one_line_error(
        mrta_without_torch("bench", "--instances", TINY, "--solvers", "three-layer", "--db", tmp_path / "r.sqlite"),
        HINT,
    )
    assert not out.exists() and not (tmp_path / "r.sqlite").exists()


def test_bench_all_skips_the_learned_solvers(tmp_path):
    db = tmp_path / "r.sqlite"
    proc = mrta_without_torch(
        "bench",
        "--instances",
        TINY,
        "--solvers",
        "all",
        "--time-limit",
        "0.5",
        "--executor",
        "inline",
        "--quiet",
        "--db",
        db,
    )
    assert proc.returncode == 0, proc.stderr
    for name in LEARNED:
        assert f"--solvers all skips solver {name!r} {HINT}" in proc.stderr
    with sqlite3.connect(db) as conn:
        solvers = {r[0] for r in conn.execute("SELECT solver FROM runs")}
    assert solvers and not solvers & set(LEARNED)


def test_supports_and_factories_refuse_with_the_hint(monkeypatch):
    from learned.three_layer import plugin
    from mrta_opt.errors import InputError
    from mrta_opt.instance import Instance

    monkeypatch.setitem(sys.modules, "torch", None)
    inst = Instance.load(TINY)
    for cls in (plugin.ThreeLayerSolver, plugin.ThreeLayerLSSolver, plugin.ThreeLayerDistanceSolver):
        assert cls().supports(inst) == HINT
    for factory in (plugin.dynamic_policy, plugin.dynamic_distance_policy):
        with pytest.raises(InputError, match=r"needs the learned extra"):
            factory(time_limit=1.0)


def test_any_import_failure_in_a_command_is_one_line(capsys, monkeypatch):
    def broken():
        raise ModuleNotFoundError("No module named 'somepackage'", name="somepackage")

    monkeypatch.setattr(registry, "describe", broken)
    bad(capsys, "solvers", words=("No module named 'somepackage'",))
