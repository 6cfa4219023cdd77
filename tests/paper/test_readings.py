"""paper/readings.py: the readings train, evaluate and report end to end on the tiny budget; the
verdict rule gives each verdict on synthetic seed totals; `python -m paper train --arms`."""

import json

import pytest

pytest.importorskip("torch")

from paper import readings as RD, stats  # noqa: E402
from paper.__main__ import main  # noqa: E402

ARMS = "paper,strongest,per-instance-s0,tied"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("readings")
    runs, out = root / "runs", root / "report"
    assert main(["readings", "train", "--budget", "tiny", "--runs", str(runs), "--only", ARMS]) == 0
    assert main(["readings", "report", "--budget", "tiny", "--runs", str(runs), "-o", str(out), "--only", ARMS]) == 0
    return runs, out


def test_every_reading_trains_with_its_config(tiny):
    runs, _ = tiny
    spec = json.loads((runs / "readings" / "strongest" / "seed0" / "spec.json").read_text())["config"]
    assert spec["env"] == "dynamic" and spec["family"] == "paper-table2"
    for key, value in RD.STRONGEST.items():
        assert spec[key] == value, key
    tied = json.loads((runs / "readings" / "tied" / "seed1" / "spec.json").read_text())["config"]
    assert tied["family"] == "paper-table2-tied" and tied["env"] == "static"
    one = json.loads((runs / "readings" / "per-instance-s0" / "seed0" / "spec.json").read_text())["config"]
    assert one["instance_seed"] == 0
    assert not (runs / "readings" / "multi-round").exists()  # --only left it out


def test_report_rows_and_references(tiny):
    _, out = tiny
    rows = RD.read_csv(out / "readings.csv")
    got = {(r["arm"], r["variant"], int(r["seed"])) for r in rows}
    for arm in ARMS.split(","):
        decodes = RD.BY_ARM[arm].decodes
        assert {(arm, d, s) for d in decodes for s in (0, 1)} <= got, arm
    assert all(r["instances"] == 1 for r in rows)  # (tiny: one held-out instance, the per-instance run's own)
    assert not any(r["variant"].endswith(RD.HELD_OUT) for r in rows)  # no other held-out instance to score on
    refs = json.loads((out / "readings-references.json").read_text())
    assert set(refs) == {"paper-table2", "paper-table2-tied"}
    assert "blind" in refs["paper-table2"] and "blind" not in refs["paper-table2-tied"]
    for ref in refs.values():  # no allocation beats the proven optimum
        assert ref["eq13_neutral"] <= ref["optimum"] + 1e-6
    md = (out / "readings.md").read_text()
    assert "| strongest | best-of-16 | paper-table2 | 2 |" in md and "per-instance" in md
    # a report of one reading keeps the others' rows
    runs = tiny[0]
    assert main(["readings", "report", "--budget", "tiny", "--runs", str(runs), "-o", str(out), "--only", "tied"]) == 0
    again = {(r["arm"], r["variant"], int(r["seed"])) for r in RD.read_csv(out / "readings.csv")}
    assert again == got


def test_per_instance_runs_are_also_scored_on_the_other_held_out_instances(tiny):
    from paper import budget as B

    runs, _ = tiny
    budget = B.TINY.replace(runs_dir=str(runs), eval_instances=3)
    rows = RD.evaluate_all(budget, ["per-instance-s0"])
    own = [r for r in rows if not r["variant"].endswith(RD.HELD_OUT)]
    held = [r for r in rows if r["variant"].endswith(RD.HELD_OUT)]
    assert {r["instances"] for r in own} == {1} and {r["instances"] for r in held} == {2}  # seeds 1, 2: not 0
    assert {r["variant"] for r in held} == {d + RD.HELD_OUT for d in RD.STATIC_DECODES}
    assert len(held) == len(RD.STATIC_DECODES) * 2  # two training seeds


def test_claim_rows_cite_the_best_of_n_decode(tiny):
    _, out = tiny
    claims = RD.claim_rows(out)
    # per-instance pools a seed only when every per-instance arm has it: only s0 was trained here
    assert {c["id"] for c in claims} == {f"R.{a}" for a in ("paper", "strongest", "tied")}
    assert all(c["verdict"] in stats.VERDICTS for c in claims)


@pytest.mark.parametrize(
    "shares,verdict",
    [
        ([0.30, 0.35, 0.32], stats.REFUTED),
        ([0.95, 0.96, 0.97], stats.REPRODUCED),
        ([0.93, 0.95, 0.94], stats.REPRODUCED),  # below the paper's, non-inferior
        ([0.60, 1.00, 0.90], stats.INCONCLUSIVE),
        ([0.95], stats.NOT_TESTABLE),
    ],
)
def test_verdict_rule_gives_each_verdict(shares, verdict):
    """Non-inferiority of the seeds' share of the optimum against 95 % of the paper's share
    (263.5 / 278.4): a reading exactly at the paper's score can be reproduced."""
    assert RD.verdict(shares)[0] == verdict
    assert RD.verdict([RD.PAPER_SHARE] * 3)[0] == stats.REPRODUCED


def test_bad_arguments_are_one_line(capsys):
    for argv, field in (
        (["readings", "train", "--only", "nope"], "--only"),
        (["readings", "train", "--budget", "nope"], "--budget"),
        (["readings", "report", "--jobs", "0"], "--jobs"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and field in err[0], err


def test_arms_filter_keeps_the_named_runs_only(capsys):
    from paper import __main__ as M, budget as B

    b = B.get("envb")
    q = M.queue(b, ("table2", "fig8"))
    kept = M.filter_arms(q, M.parse_arms("table2-B/three-layer,fig8/selection-only", q))
    assert [r.key for r in kept] == [f"table2-B/three-layer/seed{s}" for s in (0, 1, 2)] + [
        f"fig8/selection-only/seed{s}" for s in (0, 1, 2)
    ]
    assert all(r.episodes == 1000 for r in kept)
    assert main(["train", "--budget", "tiny", "--only", "fig8", "--arms", "table2-B"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--arms" in err[0]


def test_envb_report_evaluates_finished_runs_and_lists_the_rest(tmp_path):
    from paper import envb

    runs, out = tmp_path / "runs", tmp_path / "out"
    assert (
        main(
            [
                "train",
                "--budget",
                "tiny",
                "--runs",
                str(runs),
                "--only",
                "table2,fig8",
                "--arms",
                "table2-B/three-layer,fig8/selection-only/seed0",
            ]
        )
        == 0
    )
    assert envb.main(["--budget", "tiny", "--runs", str(runs), "-o", str(out), "--instances", "1", "--table2", ""]) == 0
    rows = list(__import__("csv").DictReader((out / "envb.csv").read_text().splitlines()))
    assert {(r["experiment"], r["arm"], r["seed"]) for r in rows} == {
        ("table2-B", "three-layer", "0"),
        ("table2-B", "three-layer", "1"),
        ("fig8", "selection-only", "0"),
    }
    md = (out / "envb.md").read_text()
    assert "| table2-B | three-layer | paper-table2-dynamic | 2 |" in md and "484.7 ± 40.6" in md
    assert "table2-B/two-stage/seed0: 0 of 3 episodes" in md  # listed, not evaluated
    # cached: a second report does not re-evaluate (same numbers, cache file beside the checkpoint)
    assert (runs / "table2-B" / "three-layer" / "seed0" / "envb-eval.json").is_file()
    assert envb.main(["--budget", "tiny", "--runs", str(runs), "-o", str(out), "--instances", "1", "--table2", ""]) == 0
    assert list(__import__("csv").DictReader((out / "envb.csv").read_text().splitlines())) == rows
    assert envb.main(["--budget", "tiny", "--instances", "0"]) == 2


def test_the_committed_reading_configs_are_the_harness_runs():
    """learned/configs/three_layer/reading-*.toml are what `python -m paper readings train --budget full` runs
    (apart from seed and the checkpoint / evaluation cadence), so neither drifts from the other."""
    from pathlib import Path

    from learned.three_layer.config import TrainConfig
    from paper import budget as B

    configs = Path(__file__).resolve().parents[2] / "learned" / "configs" / "three_layer"
    cadence = ("seed", "threads", "checkpoint_every", "eval_every")
    seen = set()
    for run in RD.runs(B.get("full")):
        name = "per-instance" if run.arm.startswith("per-instance-") else run.arm
        want = {k: v for k, v in TrainConfig.from_dict(dict(run.config)).to_dict().items() if k not in cadence}
        got = {
            k: v
            for k, v in TrainConfig.from_toml(configs / f"reading-{name}.toml").to_dict().items()
            if k not in cadence
        }
        if name == "per-instance":
            want.pop("instance_seed"), got.pop("instance_seed")
        assert got == want, name
        seen.add(name)
    assert {p.stem[len("reading-") :] for p in configs.glob("reading-*.toml")} == seen
