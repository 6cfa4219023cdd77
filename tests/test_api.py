"""The README's Python API section runs as written (from a folder holding instances/tiny), and
its names are importable from ``mrta_opt`` without making ``import mrta_opt`` heavy."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_readme_python_api_runs(tmp_path):
    blocks = readme_python_blocks()
    assert len(blocks) == 2  # the five-line path, and the Gymnasium env
    shutil.copytree(ROOT / "instances" / "tiny", tmp_path / "instances" / "tiny")
    outs = []
    for i, code in enumerate(blocks):  # as a script file, as a user would paste it (no __main__ guard)
        script = tmp_path / f"block{i}.py"
        script.write_text(code)
        proc = subprocess.run(
            [sys.executable, str(script)],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "MPLBACKEND": "Agg"},
        )
        assert proc.returncode == 0, (i, proc.stderr)
        outs.append(proc.stdout.splitlines())
    assert outs[0][0].endswith(" True")  # objective, feasible
    assert outs[0][1].startswith("40 jobs: 0 already stored, 40 run")  # 10 instances x 2 solvers x 2 seeds
    assert (tmp_path / "r.sqlite").is_file() and (tmp_path / "r-report" / "report.md").is_file()


def test_import_mrta_opt_stays_light():
    code = (
        "import sys, mrta_opt\n"
        "heavy = [m for m in ('mrta_opt.solvers.run', 'mrta_opt.bench.runner', 'mrta_opt.dynamic.simulator',"
        " 'gymnasium', 'matplotlib', 'torch') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "from mrta_opt import solve, run_bench, write_report\n"
        "assert callable(solve) and callable(run_bench) and callable(write_report)\n"
        "assert {'solve', 'run_bench', 'write_report'} <= set(dir(mrta_opt))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
