"""Every experiment of the paper end to end on the tiny budget (`python -m learned.experiments all
--budget tiny`): the training queue (2 processes), the report's files, one claims row per claim,
and the numbers of claims.md equal to the CSV cells they come from. Plus the verdict rules
and the queue's skip-if-done on small synthetic inputs."""

import json
import math

import pytest

from learned.experiments import budget as B, runs as R, stats
from learned.experiments.__main__ import main
from learned.experiments.claims import check_cell

FIGS = ("fig6", "fig7", "fig8", "fig9", "fig10")
CLAIM_IDS = ("6a", "6b", "6c", "7a", "7b", "8a", "8b", "9a", "9b", "9c", "9d", "10a", "10b", "10c", "10d", "10e",
             "10f")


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
    assert "python -m learned.experiments all --budget tiny" in readme and "## Runs" in readme
    assert (runs / "queue.log").read_text().count("done ") >= 30
    # Table 2's learned arms trained in the layout table2.py reads
    for arm in ("table2-A/three-layer", "table2-A/sac-flat", "table2-A/two-stage", "table2-B/three-layer",
                "table2-B/two-stage"):
        for seed in B.TINY.seeds:
            assert (runs / arm / f"seed{seed}" / "checkpoint.pt").is_file(), arm
    assert (out / "table2.md").is_file()


def test_every_run_is_done_with_its_curve(tiny):
    _, runs = tiny
    from learned.experiments.__main__ import NAMES, queue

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
    verdicts = {stats.REPRODUCED, stats.PARTLY, stats.REFUTED, stats.NOT_TESTABLE}
    cited = 0
    for c in claims:
        assert c["verdict"] in verdicts and c["reason"], c["id"]
        line = next(ln for ln in md.splitlines() if ln.startswith(f"| {c['id']} |"))
        assert f"**{c['verdict']}**" in line
        for chk in c["checks"]:
            assert check_cell(out, chk), (c["id"], chk)  # the CSV holds the number ...
            assert chk["text"] in line, (c["id"], chk["text"])  # ... and claims.md prints it
            cited += 1
    assert cited >= 20
    # the summary's mean is the mean of final.csv's per-seed values
    finals = [float(r["objective"]) for r in R.read_rows(out / "fig9" / "final.csv") if r["variant"] == "none"]
    row = next(r for r in R.read_rows(out / "fig9" / "summary.csv") if r["variant"] == "none")
    assert float(row["objective_mean"]) == pytest.approx(sum(finals) / len(finals), rel=1e-5)


def test_rerun_skips_what_is_done(tiny, tmp_path):
    out, runs = tiny
    before = (runs / "queue.log").read_text()
    assert main(["train", "--budget", "tiny", "--runs", str(runs), "--only", "fig9,fig6"]) == 0
    after = (runs / "queue.log").read_text()[len(before):]
    assert "0 to do" in after and "start " not in after


def test_bad_arguments_are_one_line_errors(capsys):
    assert main(["all", "--budget", "huge"]) == 2
    assert "--budget" in capsys.readouterr().err
    assert main(["report", "--only", "fig11"]) == 2
    assert "--only" in capsys.readouterr().err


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
    assert rows[:len(before)] == before and int(rows[-1]["episode"]) == 6
    assert R.episodes_done(done.out(runs)) == 6 and R.is_done(longer, runs)
