import re

import pytest

from bench_helpers import CheatingSolver, EmptySolver, FakeExact, GreedyTestSolver, RefusingSolver
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import Store
from mrta_opt.cli import main


def _bench(db, make_instance, solvers):
    refs = [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t")
            for n, s in ((4, 0), (6, 1), (8, 2))]
    with Store(db) as st:
        run_jobs(make_jobs(refs, solvers, [0], 1.0), st, InlineExecutor(), progress=False)


def test_report_files_ranking_and_self_contained_html(tmp_path, make_instance, capsys):
    db = tmp_path / "r.sqlite"
    _bench(db, make_instance, [EmptySolver(), GreedyTestSolver(), RefusingSolver(), FakeExact()])
    out = tmp_path / "reports" / "x"
    assert main(["report", "--db", str(db), "--out", str(out), "--no-bounds"]) == 0
    assert "index.html" in capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    assert names == ["anytime.png", "gap.png", "index.html", "latency.png", "report.md", "routes.png"]
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "report.md").read_text()
    assert "Integrity failures: **0**" in md and "proven: 3" in md
    ranking = md.split("## Ranking")[1].split("##")[0]
    ranked = re.findall(r"^\| \d+ \| ([\w-]+) \|", ranking, flags=re.M)
    # the greedy plan is what FakeExact "proves", so the empty plan must rank last
    assert set(ranked) == {"test-empty", "test-greedy", "test-refuse", "test-fake-exact"}
    assert ranked[-1] == "test-empty"
    assert "| test-refuse | 6 | 1 |" in md  # the refused size shows up, not hidden
    page = (out / "index.html").read_text()
    assert page.count("data:image/png;base64,") == 4
    assert not re.search(r"""src=["'](?!data:)""", page)  # nothing loaded from outside the file
    # rewriting replaces the folder whole (stale files go) and leaves no temp folders behind
    from mrta_opt.bench.report import write_dir
    write_dir(out, {"report.md": b"new"})
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]
    assert (out / "report.md").read_bytes() == b"new"
    assert sorted(p.name for p in out.parent.iterdir()) == ["x"]


def test_report_puts_integrity_failures_on_top(tmp_path, make_instance):
    db = tmp_path / "r.sqlite"
    _bench(db, make_instance, [GreedyTestSolver(), CheatingSolver()])
    from mrta_opt.bench.report import write_report
    out = write_report(db, tmp_path / "rep", bounds=False)
    md = (out / "report.md").read_text()
    head, _, rest = md.partition("## Ranking")
    assert "Integrity failures: **" in head and "Integrity failures: **0**" not in head
    assert "test-cheat" in head and "infeasible plan" in head
    assert main(["report", "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "o")]) == 2


@pytest.mark.slow  # a real (small) comparison with pool and report; CI also runs `mrta demo` itself
def test_demo_runs_from_any_directory(tmp_path, monkeypatch, capsys):
    # no instances/ here: the demo falls back to the repository's instances/tiny
    monkeypatch.chdir(tmp_path)
    assert main(["demo", "--solvers", "brute-force,greedy,no-such-solver", "--time-limit", "0.5",
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "skipping unavailable solvers: no-such-solver" in out
    assert "median gap" in out and "brute-force" in out and "greedy" in out
    assert (tmp_path / "mrta-demo" / "results.sqlite").is_file()
    assert (tmp_path / "mrta-demo" / "report" / "index.html").is_file()
    with Store(tmp_path / "mrta-demo" / "results.sqlite") as st:
        rows = st.runs()
    assert len(rows) == 2 * len({r["instance_sha256"] for r in rows}) >= 2
    assert all(r["status"] == "ok" and r["feasible"] for r in rows)


def test_variant_labels_split_time_limits_and_params():
    from mrta_opt.bench.report import variant_labels

    rows = [{"solver": "ga", "params": {}, "time_limit": 1.0}, {"solver": "ga", "params": {}, "time_limit": 5.0},
            {"solver": "pso", "params": {"w": 0.5}, "time_limit": 2.0}, {"solver": "pso", "params": {}, "time_limit": 2.0},
            {"solver": "greedy", "params": {}, "time_limit": 1.0}]
    variant_labels(rows)
    assert [r["solver"] for r in rows] == ["ga@1s", "ga@5s", 'pso{"w":0.5}', "pso{}", "greedy"]
