"""The scripts in examples/ run top to bottom at their tiny budget (``--tiny``), as a user
would run them (a subprocess of this Python), and write only under the --out folder given."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import ROOT

EXAMPLES = ROOT / "examples"


def run_example(name: str, tmp_path, *extra: str) -> tuple[str, object]:
    out, cwd = tmp_path / "out", tmp_path / "cwd"
    cwd.mkdir()
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--tiny", "--out", str(out), *extra],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert list(cwd.iterdir()) == [], "the example wrote outside --out"
    return proc.stdout, out


def test_solve_one(tmp_path):
    stdout, out = run_example("solve_one.py", tmp_path)
    assert "best: " in stdout
    rows = [ln for ln in stdout.splitlines() if ln.startswith(("greedy ", "ortools "))]
    assert len(rows) == 2 and all(r.endswith("True") for r in rows)
    assert sorted(p.name for p in out.iterdir()) == ["greedy.json", "instance.json", "ortools.json"]
    assert json.loads((out / "ortools.json").read_text())["format"] == "mrta-solution/1"


def test_bench_and_report(tmp_path):
    stdout, out = run_example("bench_and_report.py", tmp_path)
    assert stdout.startswith("9 jobs: 0 already stored, 9 run")  # 3 instances x 3 solvers x 1 seed
    assert "solver=brute-force" in stdout
    assert (out / "results.sqlite").is_file() and (out / "report" / "index.html").is_file()


def test_simulate_episode(tmp_path):
    stdout, out = run_example("simulate_episode.py", tmp_path)
    assert "events of" in stdout and ": identical" in stdout
    assert len([ln for ln in stdout.splitlines() if "gap to the" in ln]) == 3
    assert {p.name for p in out.glob("episode-*.json")} == {
        "episode-rolling_greedy.json",
        "episode-rolling_greedy_1.json",
        "episode-auction.json",
    }


@pytest.mark.torch
def test_train_tiny_policy(tmp_path):
    pytest.importorskip("torch")  # the learned extra
    stdout, out = run_example("train_tiny_policy.py", tmp_path)
    assert stdout.startswith("trained 4 episodes")
    assert (out / "run" / "checkpoint.pt").is_file() and (out / "three-layer.json").is_file()
    assert "three-layer  objective" in stdout and "greedy       objective" in stdout


def test_tutorial_notebook_is_valid_and_its_cells_run_in_order(tmp_path):
    """examples/tutorial.ipynb: nbformat 4 JSON; its code cells, exec'd in order in one
    namespace (as a kernel would run them) at the tiny budget, run without error."""
    nb = json.loads((EXAMPLES / "tutorial.ipynb").read_text())
    assert nb["nbformat"] == 4 and nb["cells"]
    for cell in nb["cells"]:
        assert cell["cell_type"] in ("markdown", "code") and isinstance(cell["source"], list)
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None  # committed without outputs
    runner = tmp_path / "run_notebook.py"
    runner.write_text(
        "import json, sys\n"
        "nb = json.load(open(sys.argv[1]))\n"
        "ns = {'__name__': '__main__'}\n"
        "for i, cell in enumerate(c for c in nb['cells'] if c['cell_type'] == 'code'):\n"
        "    exec(compile(''.join(cell['source']), f'<cell {i}>', 'exec'), ns)\n"
        "print('cells done:', i + 1)\n"
    )
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "MRTA_EXAMPLES_TINY": "1",
        "PYTHONPATH": os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]),
    }
    proc = subprocess.run(
        [sys.executable, str(runner), str(EXAMPLES / "tutorial.ipynb")],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    n_code = sum(c["cell_type"] == "code" for c in nb["cells"])
    assert f"cells done: {n_code}" in proc.stdout
    assert "replayed" in proc.stdout and "Route #1:" in proc.stdout
    assert list(cwd.iterdir()) == []
