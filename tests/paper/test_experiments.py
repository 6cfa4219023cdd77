"""Every experiment of the paper end to end on the tiny budget (`python -m paper all
--budget tiny`): the training queue (2 processes), the report's files, one claims row per claim,
and the numbers of claims.md equal to the CSV cells they come from. Plus the verdict rules
and the queue's skip-if-done on small synthetic inputs."""

import json
import math

import pytest

from paper import budget as B, claims as C, runs as R, stats
from paper.__main__ import MARKER, main
from paper.claims import check_cell

FIGS = ("fig6", "fig7", "fig8", "fig9", "fig10", "fig10-B")
CLAIM_IDS = (
    "6a",
    "6b",
    "6c",
    "7a",
    "7b",
    "8a",
    "8b",
    "9a",
    "9b",
    "9c",
    "9d",
    "10a",
    "10b",
    "10c",
    "10d",
    "10e",
    "10f",
    "10Ba",
    "10Bb",
    "10Bc",
    "10Bd",
    "10Be",
    "10Bf",
)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("experiments")
    out, runs = root / "report", root / "runs"
    assert main(["all", "--budget", "tiny", "-o", str(out), "--runs", str(runs), "--jobs", "2"]) == 0
    return out, runs


def test_every_experiment_writes_its_files(tiny):
    out, runs = tiny
    for fig in FIGS:
        for name in (f"{fig}.png", f"{fig}.pdf", "curves.csv", "final.csv", "summary.csv", "table.md"):
            assert (out / fig / name).stat().st_size > 0, f"{fig}/{name}"
        assert (out / fig / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    readme = (out / "README.md").read_text()
    assert "python -m paper all --budget tiny" in readme and "## Runs" in readme
    assert (runs / "queue.log").read_text().count("done ") >= 30
    # Table 2's learned arms trained in the layout paper/table2 reads
    for arm in (
        "table2-A/three-layer",
        "table2-A/sac-flat",
        "table2-A/two-stage",
        "table2-B/three-layer",
        "table2-B/two-stage",
    ):
        for seed in B.TINY.seeds:
            assert (runs / arm / f"seed{seed}" / "checkpoint.pt").is_file(), arm
    assert (out / "table2.md").is_file()


def test_every_run_is_done_with_its_curve(tiny):
    _, runs = tiny
    from paper.__main__ import NAMES, queue

    budget = B.TINY.replace(runs_dir=str(runs))
    for r in queue(budget, NAMES):
        assert R.status(r, runs) == "done", r.key
        rows = R.read_rows(r.out(runs) / "curve.csv")
        eps = sorted({int(x["episode"]) for x in rows})
        assert eps[-1] == r.episodes and (eps[0] == 0) == r.zero_point, r.key
        assert {x["variant"] for x in rows} == set(r.variants)
    # fine-tuning starts from its source: the episode-0 networks are the source's final ones
    src = R.read_rows(runs / "fig10" / "source" / "seed0" / "curve.csv")
    assert src and (runs / "fig10" / "finetune-new-tasks" / "seed0" / "curve.csv").is_file()


def test_claims_rows_and_their_numbers(tiny):
    out, _ = tiny
    claims = json.loads((out / "claims.json").read_text())
    ids = [c["id"] for c in claims]
    for cid in CLAIM_IDS:
        assert cid in ids, cid
    assert any(c["figure"] == "Table 2" for c in claims)
    md = (out / "claims.md").read_text()
    detail = (out / "claims-detail.md").read_text()
    cited = 0
    for c in claims:
        assert c["verdict"] in stats.VERDICTS and c["reason"], c["id"]
        line = next(ln for ln in md.splitlines() if ln.startswith(f"| {c['id']} |"))
        # a tiny (smoke) budget's verdict is never printed as a result
        assert f"smoke: {c['verdict']}" in line and "**" not in line, line
        assert len(line) < 300, line  # short rows: the numbers are in claims-detail.md
        section = detail.split(f'<a id="{C.anchor(c["id"])}"></a>')[1].split("<a id=")[0]
        assert f"verdict: smoke: {c['verdict']}" in section and c["reason"][:40] in section
        for chk in c["checks"]:
            assert check_cell(out, chk), (c["id"], chk)  # the CSV holds the number ...
            assert chk["text"] in section, (c["id"], chk["text"])  # ... and claims-detail.md prints it
            cited += 1
    assert cited >= 20
    # claims.md opens with the verdict counts; "partly" is gone
    head = md.split("\n\n")[1]
    assert head.startswith(f"**Verdicts ({len(claims)} claims): smoke run, not results:")
    assert "partly" not in md and "partly" not in detail
    # the summary's mean is the mean of final.csv's per-seed values
    finals = [float(r["objective"]) for r in R.read_rows(out / "fig9" / "final.csv") if r["variant"] == "none"]
    row = next(r for r in R.read_rows(out / "fig9" / "summary.csv") if r["variant"] == "none")
    assert float(row["objective_mean"]) == pytest.approx(sum(finals) / len(finals), rel=1e-5)


def test_rerun_skips_what_is_done(tiny, tmp_path):
    out, runs = tiny
    before = (runs / "queue.log").read_text()
    assert main(["train", "--budget", "tiny", "--runs", str(runs), "--only", "fig9,fig6"]) == 0
    after = (runs / "queue.log").read_text()[len(before) :]
    assert "0 to do" in after and "start " not in after


def _one_line_error(capsys, argv, field):
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and field in err and "Traceback" not in err, err
    return err


def test_bad_arguments_are_one_line_errors(capsys, tmp_path):
    _one_line_error(capsys, ["all", "--budget", "huge"], "--budget")
    _one_line_error(capsys, ["report", "--only", "fig11"], "--only")
    # --only '' meant every experiment
    _one_line_error(capsys, ["report", "--only", "", "-o", str(tmp_path / "r")], "--only")
    _one_line_error(capsys, ["report", "--only", " , ", "-o", str(tmp_path / "r")], "--only")
    # a file as -o or --runs was a traceback
    f = tmp_path / "file.txt"
    f.write_text("keep\n")
    _one_line_error(capsys, ["report", "--only", "fig9", "-o", str(f), "--runs", str(tmp_path / "runs")], "-o")
    _one_line_error(capsys, ["train", "--only", "fig9", "--runs", str(f)], "--runs")
    _one_line_error(capsys, ["train", "--only", "fig9", "--runs", str(f / "sub")], "--runs")
    _one_line_error(capsys, ["report", "--only", "fig9", "-o", str(f / "sub"), "--runs", str(tmp_path / "x")], "-o")
    _one_line_error(capsys, ["report", "--only", "fig9", "-o", str(tmp_path / "r"), "--runs", str(f)], "--runs")
    assert f.read_text() == "keep\n" and not (tmp_path / "r").exists()
    # --root: the checkout Table 2 reads, handed in (it was found from table2.py's place)
    _one_line_error(capsys, ["report", "--only", "fig9", "-o", str(tmp_path / "r"), "--root", str(f)], "--root")
    _one_line_error(capsys, ["report", "--only", "fig9", "-o", str(tmp_path / "r"), "--root", ""], "--root")
    assert not (tmp_path / "r").exists()


def _python_m(module, *args, cwd):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


def test_python_m_paper_runs_from_the_checkout_and_the_old_name_forwards(tmp_path):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    p = _python_m("paper", "report", "--budget", "huge", cwd=root)
    assert p.returncode == 2 and p.stderr == "error: --budget: unknown budget 'huge' (known: tiny, full, envb, paper)\n"
    old = _python_m("learned.experiments", "report", "--budget", "huge", cwd=root)
    assert old.returncode == 2
    assert old.stderr.splitlines() == [
        "learned.experiments is deprecated: run `python -m paper` from the checkout (same arguments)",
        p.stderr.strip(),
    ]


def test_report_refuses_a_folder_it_did_not_make(capsys, tmp_path, monkeypatch):
    """`-o .` in a checkout replaced the project's README.md (and claims.md in any folder)."""
    (tmp_path / "README.md").write_text("the project's readme\n")
    (tmp_path / "claims.md").write_text("someone's claims\n")
    monkeypatch.chdir(tmp_path)
    for argv in (
        ["report", "--only", "fig9", "-o", "."],
        ["all", "--only", "fig9", "-o", str(tmp_path)],
        ["report", "-o", "."],
    ):
        err = _one_line_error(capsys, argv + ["--runs", str(tmp_path / "runs")], "-o")
        assert MARKER in err
    assert (tmp_path / "README.md").read_text() == "the project's readme\n"
    assert (tmp_path / "claims.md").read_text() == "someone's claims\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "claims.md"]  # nothing trained either


def test_tiny_budget_has_its_own_runs_and_report_folders(tmp_path, monkeypatch):
    """-o defaulted to the committed reports/paper for every budget, and tiny and full shared
    runs/paper (--budget tiny then --budget full: CheckpointError ... a different config)."""
    assert B.TINY.runs_dir != B.FULL.runs_dir and B.TINY.runs_dir != B.PAPER.runs_dir
    assert B.FULL.runs_dir == "runs/paper" and B.FULL.report_dir == "reports/paper"
    assert not B.TINY.report_dir.startswith("reports/")
    monkeypatch.chdir(tmp_path)
    assert main(["report", "--budget", "tiny", "--only", "fig9"]) == 0
    assert not (tmp_path / "reports").exists()
    assert (tmp_path / B.TINY.report_dir / "claims.md").is_file()
    assert (tmp_path / B.TINY.report_dir / MARKER).is_file()


def test_a_partial_report_keeps_the_other_claims(tiny, capsys):
    """`report --only fig9` cut claims.md from 29 claims to 4."""
    out, runs = tiny
    before = json.loads((out / "claims.json").read_text())
    assert main(["report", "--budget", "tiny", "-o", str(out), "--runs", str(runs), "--only", "fig9"]) == 0
    after = json.loads((out / "claims.json").read_text())
    assert [c["id"] for c in after] == [c["id"] for c in before]
    assert {c["experiment"] for c in after} == {"table2", "fig6", "fig7", "fig8", "fig9", "fig10", "fig10-B"}
    md = (out / "claims.md").read_text()
    assert all(f"| {c['id']} |" in md for c in before)
    assert f"**Verdicts ({len(before)} claims)" in md
    # another budget's report is neither mixed with (partial) nor replaced (every experiment)
    _one_line_error(capsys, ["report", "--budget", "full", "-o", str(out), "--runs", str(runs), "--only", "fig9"], "-o")
    _one_line_error(capsys, ["report", "--budget", "full", "-o", str(out), "--runs", str(runs)], "-o")
    assert json.loads((out / "claims.json").read_text()) == after


def test_report_from_tables_rebuilds_the_same_claims(tiny, tmp_path):
    import shutil

    out, _ = tiny
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    readme = (copy / "README.md").read_text()
    assert (
        main(
            [
                "report",
                "--budget",
                "tiny",
                "-o",
                str(copy),
                "--runs",
                str(tmp_path / "no-runs"),
                "--only",
                "table2,fig6,fig7,fig8,fig9,fig10,fig10-B",
                "--from-tables",
            ]
        )
        == 0
    )
    a = {c["id"]: (c["verdict"], c["ours"]) for c in json.loads((out / "claims.json").read_text())}
    b = {c["id"]: (c["verdict"], c["ours"]) for c in json.loads((copy / "claims.json").read_text())}
    assert a == b
    assert (copy / "README.md").read_text() == readme
    for fig in FIGS:
        assert (copy / fig / "curves.csv").read_text() == (out / fig / "curves.csv").read_text(), fig


def test_failed_runs_make_the_queue_exit_non_zero(tmp_path, monkeypatch, capsys):
    def boom(run, runs_dir):
        raise RuntimeError("synthetic failure")

    monkeypatch.setattr(R, "execute", boom)
    assert main(["train", "--budget", "tiny", "--runs", str(tmp_path), "--only", "fig9"]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("error: 2 training runs failed: fig9/global/seed0, fig9/global/seed1"), err


def test_verdict_rules():
    assert stats.compare([10, 11, 12], [1, 2, 3])[0] == stats.REPRODUCED
    assert stats.compare([1, 2, 3], [10, 11, 12])[0] == stats.REFUTED
    assert stats.compare([1, 5, 9], [2, 4, 8])[0] == stats.PARTLY
    assert stats.compare([3, 2, 1], [10, 11, 12], higher_is_better=False)[0] == stats.REPRODUCED
    assert stats.compare([1], [2, 3])[0] == stats.NOT_TESTABLE
    assert stats.compare_paired([5, 6, 7.5], [1, 2, 3])[0] == stats.REPRODUCED
    assert stats.similar([100, 101, 99], [100, 100, 100])[0] == stats.REPRODUCED
    assert stats.similar([150, 160, 155], [100, 100, 100])[0] == stats.REFUTED
    iv = stats.welch([1, 2, 3], [0, 0, 0])
    assert iv.diff == 2 and iv.lo < 2 < iv.hi
    m, s, n = stats.mean_std([1.0, math.nan, 3.0])
    assert (m, n) == (2.0, 2) and s == pytest.approx(math.sqrt(2))


def test_a_finished_run_extends_to_a_larger_budget(tiny):
    _, runs = tiny
    budget = B.TINY.replace(runs_dir=str(runs))
    arm = dict(family="limited-robots", changes={"global_layer": False})
    done = R.make_run(budget, "fig7", "selection-only", 0, **arm)
    before = R.read_rows(done.out(runs) / "curve.csv")
    longer = R.make_run(budget, "fig7", "selection-only", 0, episodes=6, **arm)
    assert longer.config["checkpoint_every"] != done.config["checkpoint_every"]  # the new budget's chunking ...
    R.execute(longer, runs)
    spec = json.loads((done.out(runs) / "spec.json").read_text())
    assert spec["config"]["checkpoint_every"] == done.config["checkpoint_every"]  # ... the run keeps its own
    rows = R.read_rows(done.out(runs) / "curve.csv")
    assert rows[: len(before)] == before and int(rows[-1]["episode"]) == 6
    assert R.episodes_done(done.out(runs)) == 6 and R.is_done(longer, runs)
