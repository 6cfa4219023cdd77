"""``mrta compare A B``: the change in median gap and time per set and solver, and a non-zero
exit past the stated thresholds (CI)."""

from bench_helpers import EmptySolver, FakeExact, GreedyTestSolver
from mrta_opt.bench.compare import Change
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import Store
from mrta_opt.cli import main
from tests.cli_checks import expect_bad_input as bad


class WorseGreedy(EmptySolver):
    """A regression: "test-greedy" that now returns the empty plan."""

    name = "test-greedy"


def _store(path, make_instance, solvers):
    refs = [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t") for n, s in ((4, 0), (6, 1))]
    with Store(path) as st:
        run_jobs(
            make_jobs(refs, solvers, [0], 1.0),
            st,
            InlineExecutor(),
            progress=False,
            code={"commit": "c" * 40, "dirty": False, "tree": "t", "version": "0"},
        )


def test_compare_fails_past_the_gap_threshold(tmp_path, make_instance, capsys):
    a, b = tmp_path / "a.sqlite", tmp_path / "b.sqlite"
    _store(a, make_instance, [FakeExact(), GreedyTestSolver()])
    _store(b, make_instance, [FakeExact(), WorseGreedy()])
    assert main(["compare", str(a), str(a), "--max-gap-increase", "0.5", "--max-time-ratio", "1000"]) == 0
    assert "every change within the thresholds" in capsys.readouterr().out
    assert main(["compare", str(a), str(b)]) == 0  # no threshold: a report, not a check
    out = capsys.readouterr().out
    assert "A: " in out and "code cccccccccc (4 runs)" in out and "+" in out and " pp" in out
    assert main(["compare", str(a), str(b), "--max-gap-increase", "0.5"]) == 1
    out = capsys.readouterr().out
    assert "1 change(s) past the thresholds" in out
    assert "FAILED: t / test-greedy: median gap 0.00% ->" in out and "> --max-gap-increase 0.5" in out


def test_time_ratio_has_a_floor_for_timer_noise():
    c = Change("t", "s", 3, 0.0, 0.0, 0.001, 0.004)
    assert c.time_ratio(0.01) == 1.0 and c.time_ratio(0.0) == 4.0 and c.gap_change == 0.0


def test_compare_bad_input_is_one_line(tmp_path, make_instance, capsys):
    a = tmp_path / "a.sqlite"
    _store(a, make_instance, [GreedyTestSolver()])
    bad(capsys, "compare", a, tmp_path / "missing.sqlite", words=("missing.sqlite", "no such results store"))
    bad(capsys, "compare", a, a, "--max-time-ratio", "0.5", words=("--max-time-ratio",))
    bad(capsys, "compare", a, a, "--max-gap-increase", "nan", words=("--max-gap-increase",))
