"""``mrta bench`` says what failed: every distinct solver error printed with its solver and
instances, ``--check`` fails on errors, the report's Integrity section lists them; the job
count and a worst-case time before the sweep; progress lines off a terminal."""

from __future__ import annotations

import io

from mrta_opt.bench.failures import error_groups, headline
from mrta_opt.bench.progress import Heartbeat, plan_line
from mrta_opt.cli import main


def _set(tmp_path, make_instance, count=2):
    d = tmp_path / "set"
    for i in range(count):
        make_instance(4, 2, seed=i).dump(d / f"i{i}.json")
    return d


def test_errors_are_printed_and_fail_check(tmp_path, make_instance, capsys):
    d = _set(tmp_path, make_instance)
    db = tmp_path / "r.sqlite"
    argv = [
        "bench",
        "--instances",
        str(d),
        "--solvers",
        "bench_helpers:CrashingSolver,bench_helpers:GreedyTestSolver",
        "--n-seeds",
        "2",
        "--time-limit",
        "1",
        "--db",
        str(db),
        "--executor",
        "inline",
        "--quiet",
    ]
    assert main(argv) == 0  # without --check an error is reported, not fatal
    err = capsys.readouterr().err
    assert "8 jobs (0 already stored, 8 to run): at most ~8 s of solver time" in err
    lines = [ln.strip() for ln in err.splitlines() if ln.strip().startswith("error:")]
    assert lines == [
        "error: test-crash on rand-n4-m2-k3-s0, rand-n4-m2-k3-s1 (4 runs): RuntimeError: deliberate solver bug"
    ]
    # a rerun skips the stored jobs but still names their errors, and --check fails on them
    assert main([*argv, "--check"]) == 1
    out, err = capsys.readouterr()
    assert "8 already stored, 0 run" in out
    assert (
        "error: test-crash on rand-n4-m2-k3-s0, rand-n4-m2-k3-s1 (4 runs): RuntimeError: deliberate solver bug" in err
    )
    assert "CHECK FAILED: 1 distinct solver error" in err
    # the report's Integrity section lists the error too
    rep = tmp_path / "rep"
    assert main(["report", "--db", str(db), "--out", str(rep), "--no-bounds"]) == 0
    md = (rep / "report.md").read_text()
    integrity = md.split("## Integrity", 1)[1].split("\n## ", 1)[0]
    assert "test-crash on rand-n4-m2-k3-s0, rand-n4-m2-k3-s1 (4 runs): RuntimeError: deliberate solver bug" in integrity
    assert "mrta report: computing 8 runs on 2 instances" in capsys.readouterr().err


def test_clean_sweep_passes_check(tmp_path, make_instance, capsys):
    d = _set(tmp_path, make_instance)
    db = tmp_path / "r.sqlite"
    assert (
        main(
            [
                "bench",
                "--instances",
                str(d),
                "--solvers",
                "bench_helpers:GreedyTestSolver",
                "--time-limit",
                "1",
                "--db",
                str(db),
                "--executor",
                "inline",
                "--quiet",
                "--check",
            ]
        )
        == 0
    )
    assert "error" not in capsys.readouterr().err.replace("0 errors", "")


def test_headline_is_the_exception_line():
    tb = (
        'Traceback (most recent call last):\n  File "x.py", line 3, in solve\n    raise ValueError("bad")\n'
        "ValueError: bad things\n"
    )
    assert headline(tb) == "ValueError: bad things"
    assert headline("solver returned unreadable routes: x\nmore") == "solver returned unreadable routes: x"
    assert headline(None) == "(no message)"
    runs = [{"status": "error", "solver": "a", "instance_name": f"i{k}", "error": tb} for k in range(5)]
    runs += [
        {"status": "error", "solver": "b", "instance_name": "i0", "error": "boom"},
        {"status": "ok", "solver": "a", "instance_name": "i9", "error": None},
    ]
    groups = error_groups(runs)
    assert [g.solver for g in groups] == ["a", "b"]
    assert groups[0].line() == "a on i0, i1, i2 and 2 more (5 runs): ValueError: bad things"


def test_plan_line_counts_and_estimates():
    assert plan_line(total=120, stored=30, time_limit=5, workers=2) == (
        "120 jobs (30 already stored, 90 to run): at most ~4 min of solver time (90 solves × 5 s / 2 workers)"
    )
    assert plan_line(total=4, stored=4, time_limit=5, workers=2).endswith("nothing to run")
    assert "3 dynamic episodes at 1 s per round" in plan_line(total=3, stored=0, time_limit=1, workers=1, dynamic=3)


def test_heartbeat_every_30_s_or_a_tenth_of_the_jobs():
    t = [0.0]
    out = io.StringIO()
    beat = Heartbeat(100, stream=out, clock=lambda: t[0])
    for _ in range(9):  # 9 jobs in 9 s: neither 30 s nor 10 jobs yet
        t[0] += 1.0
        beat("ok")
    assert out.getvalue() == ""
    t[0] += 1.0
    beat("error")  # the 10th job, 10 s after the start
    assert out.getvalue() == "mrta bench: 10/100 jobs done (1 error), 10 s elapsed, ~90 s left\n"
    t[0] += 31.0
    beat("ok")  # one slow job: 30 s passed
    assert out.getvalue().splitlines()[-1].startswith("mrta bench: 11/100 jobs done (1 error), 41 s elapsed")
    fast = Heartbeat(100, stream=io.StringIO(), clock=lambda: 0.0)
    for _ in range(99):  # fast jobs: a tenth of them is not enough within the 5 s gap
        fast("ok")
    assert fast.stream.getvalue() == ""
