"""Table 2 (paper.table2): the tiny run end to end, "not trained" rows, the
learned path with a real checkpoint, and the claims' verdict rule on synthetic numbers."""

import json
import shutil
from pathlib import Path

import pytest

from paper import table2

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """One tiny run: three-layer checkpoints present (the committed ones, as seed 0), the
    other arms absent."""
    out = tmp_path_factory.mktemp("table2")
    runs = out / "runs"
    for env, ckpt in (("A", "paper-static.pt"), ("B", "paper-dynamic.pt")):
        d = runs / f"table2-{env}" / "three-layer" / "seed0"
        d.mkdir(parents=True)
        shutil.copy(ROOT / "learned" / "checkpoints" / ckpt, d / "checkpoint.pt")
    # a run the training queue has not finished: its checkpoint is not evaluated
    d = runs / "table2-A" / "two-stage" / "seed0"
    d.mkdir(parents=True)
    shutil.copy(ROOT / "learned" / "checkpoints" / "paper-static.pt", d / "checkpoint.pt")
    (d / "run.json").write_text(json.dumps({"episodes_done": 1}))
    (d / "spec.json").write_text(json.dumps({"config": {"episodes": 3}}))
    # ... nor one whose first chunk has not even recorded its progress yet
    d = runs / "table2-B" / "two-stage" / "seed0"
    d.mkdir(parents=True)
    shutil.copy(ROOT / "learned" / "checkpoints" / "paper-dynamic.pt", d / "checkpoint.pt")
    (d / "spec.json").write_text(json.dumps({"config": {"episodes": 3}}))
    data = table2.run("tiny", out, runs_dir=runs, root=ROOT)
    return out, data


def rows_of(data, set_name):
    st = next(s for s in data["sets"] if s["set"] == set_name)
    return {r["method"]: r for r in st["rows"]}


def test_tiny_run_writes_every_table_file(tiny):
    out, data = tiny
    for ext in ("md", "csv", "tex", "json"):
        assert (out / f"table2.{ext}").stat().st_size > 0
    md = (out / "table2.md").read_text()
    assert "## Calibration" in md and "Env A" in md and "paper-dynamic" in md
    assert [s["set"] for s in data["sets"]] == ["paper-table2", "paper-table2-dynamic", "paper-static", "paper-dynamic"]
    rows = rows_of(data, "paper-table2")
    for m in ("ga", "pso", "auction", "cbba", "greedy", "ortools", "pyvrp"):
        assert rows[m]["status"] == "ok" and rows[m]["runs"] == 2
        # total return is the eq. 4 objective: return − dis cost, run by run
        for v in rows[m]["values"]:
            assert v["total"] == pytest.approx(v["return"] - v["dis"])
    assert rows_of(data, "paper-table2-dynamic")["auction"]["status"] == "ok"
    assert data["integrity_failures"] == [] and "Integrity" in md
    # the csv carries the paper's figure beside ours on the calibrated set
    line = next(
        ln
        for ln in (out / "table2.csv").read_text().splitlines()
        if ln.startswith("paper-table2,A,ga,ok") and ",total," in ln
    )
    assert ",224.2,0.2," in line


def test_missing_checkpoints_give_not_trained_rows(tiny):
    _, data = tiny
    a = rows_of(data, "paper-table2")
    assert a["sac-flat"]["status"] == "not trained" and "values" not in a["sac-flat"]
    assert a["two-stage"]["status"] == "not trained"
    assert "seed0 still training (1 of 3 episodes)" in a["two-stage"]["note"]
    b = rows_of(data, "paper-table2-dynamic")["two-stage"]
    assert b["status"] == "not trained" and "seed0 still training (0 of 3 episodes)" in b["note"]
    md = (tiny[0] / "table2.md").read_text()
    assert "| sac-flat (SAC) | 182.3 ± 20.3 | not trained |" in md


def test_present_checkpoint_gives_learned_rows(tiny):
    _, data = tiny
    a = rows_of(data, "paper-table2")["three-layer"]
    assert a["status"] == "ok" and a["runs"] == 2 and a["seeds"] == [0]
    b = rows_of(data, "paper-table2-dynamic")["three-layer"]
    assert b["status"] == "ok" and b["runs"] == 2
    # the same checkpoints run zero-shot on the other family, labelled so
    assert rows_of(data, "paper-static")["three-layer (Table 2 checkpoints)"]["status"] == "ok"


def test_rerun_reuses_the_store_and_reruns_rewritten_checkpoints(tiny):
    import os
    import sqlite3

    out, data = tiny

    def created(solver):
        con = sqlite3.connect(out / "table2.sqlite")
        try:
            return sorted(
                r[0]
                for r in con.execute(
                    "SELECT created_at FROM runs WHERE solver = ? AND instance_set = 'paper-table2'", (solver,)
                )
            )
        finally:
            con.close()

    ga, tl = created("ga"), created("three-layer")
    ckpt = out / "runs" / "table2-A" / "three-layer" / "seed0" / "checkpoint.pt"
    os.utime(ckpt)  # retrained in place: its stored runs are stale
    again = table2.run("tiny", out, runs_dir=out / "runs", root=ROOT)
    assert created("ga") == ga  # not rerun
    assert len(created("three-layer")) == len(tl) and min(created("three-layer")) > max(tl)
    assert rows_of(again, "paper-table2")["ga"]["total"] == rows_of(data, "paper-table2")["ga"]["total"]


def test_absolute_verdict_rule_is_the_harness_one():
    from paper import stats

    assert stats.absolute_verdict(270.0, 263.5)[0] == "reproduced"
    assert stats.absolute_verdict(210.0, 263.5)[0] == "inconclusive"
    assert stats.absolute_verdict(130.0, 263.5)[0] == "refuted"
    # one interval and verdict rule: Table 2 restates none of its own (it had interval / verdict)
    for name in ("interval", "verdict", "absolute_verdict", "paired_diffs"):
        assert not any(hasattr(m, name) for m in _table2_modules()), name


def _table2_modules():
    import importlib
    import pkgutil

    return [table2] + [importlib.import_module(f"paper.table2.{m.name}") for m in pkgutil.iter_modules(table2.__path__)]


def test_table2_std_is_the_stats_std_at_ddof_0():
    """Table 2's "± std" and "seeds ±" are paper.stats.mean_std's population std (the meaning
    the committed table2.md and claims.md use), not a restated one."""
    import statistics

    from paper import stats

    vals = _vals([200.0, 210.0, 190.0], seeds=(0, 1))
    s = table2.summarise(vals)
    xs = [v["total"] for v in vals]
    assert s["total"]["std"] == stats.mean_std(xs, ddof=stats.TABLE2_DDOF)[1] == statistics.pstdev(xs)
    assert s["total"]["seed_std"] == statistics.pstdev([200.0, 201.0])
    assert stats.mean_std([1.0, 3.0])[1] == statistics.stdev([1.0, 3.0])  # seeds' replicates: sample std
    with pytest.raises(ValueError):
        stats.mean_std([1.0, 3.0], ddof=2)


def test_no_path_is_derived_from_a_modules_place():
    """Every path is handed in (``-o``, ``--runs``, ``--root``): table2 read reports/ and
    instances/ through Path(__file__).parents[2], which breaks outside a checkout."""
    src = ROOT / "paper"
    offenders = [str(p.relative_to(ROOT)) for p in src.rglob("*.py") if "__file__" in p.read_text(encoding="utf-8")]
    assert offenders == []


def test_paths_are_relative_to_the_root_handed_in(tmp_path):
    from paper.table2 import arms

    s = table2.settings_for("tiny")
    assert arms.default_runs_dir(object(), s, tmp_path) == tmp_path / "runs" / "tiny"
    assert arms.path_param(tmp_path / "runs" / "x.pt", tmp_path.resolve()) == str(Path("runs") / "x.pt")
    assert arms.path_param(Path("/elsewhere/x.pt"), tmp_path.resolve()) == "/elsewhere/x.pt"


def _row(method, group, values):
    return {"method": method, "group": group, "status": "ok", **table2.summarise(values), "values": values}


def _vals(xs, seeds=(0,)):
    return [
        {
            "instance": f"i{i}",
            "seed": s,
            "total": x + s,
            "return": x + 100,
            "dis": 100.0 - i,
            "gap": None,
            "ref_kind": "none",
            "latency": 0.1,
        }
        for s in seeds
        for i, x in enumerate(xs)
    ]


def test_claim_rows_on_synthetic_numbers(tmp_path):
    base = [200.0, 210.0, 190.0, 220.0, 205.0, 195.0]
    noise = [3.0, -4.0, 5.0, -2.0, 4.0, -5.0]
    ours = _vals([b + 20 for b in base], seeds=(0, 1, 2))
    a_rows = [
        _row("three-layer", "learned", ours),
        _row("pso", "baseline", _vals(base)),  # ours clearly higher: reproduced
        _row("ga", "baseline", _vals([b + 20 + n for b, n in zip(base, noise)])),  # a wash
        _row("auction", "baseline", _vals([b + 40 for b in base])),  # clearly higher: refuted
        {"method": "sac-flat", "group": "learned", "status": "not trained", "note": "no checkpoint"},
    ]
    b_rows = [
        _row("three-layer", "learned", _vals([480.0 + n for n in noise], seeds=(0, 1))),
        _row("auction", "baseline", _vals([400.0] * 6)),
        _row("two-stage", "learned", _vals([350.0] * 6, seeds=(0, 1))),
    ]
    data = {
        "budget": "synthetic",
        "sets": [{"set": "paper-table2", "rows": a_rows}, {"set": "paper-table2-dynamic", "rows": b_rows}],
    }
    (tmp_path / "table2.json").write_text(json.dumps(data))
    rows = {r["claim"]: r for r in table2.claim_rows(tmp_path)}
    assert all(set(r) == {"claim", "paper", "ours", "verdict", "reason"} for r in rows.values())
    v = {c.split(" (")[0]: r["verdict"] for c, r in rows.items()}
    # "matches PSO": equivalence within ±5 %; ours is 10 % above: outside the margin
    assert v["Env A: three-layer matches pso in total return"] == "refuted"
    assert v["Env A: three-layer beats ga in total return"] == "inconclusive"
    assert v["Env A: three-layer beats auction in total return"] == "refuted"
    assert v["Env A: three-layer beats sac-flat in total return"] == "not testable"
    assert v["Env B: three-layer beats two-stage in total return"] == "reproduced"
    assert v["Env B: three-layer beats auction in total return"] == "reproduced"
    # 221 vs 263.5: within 25 %; 480.5 vs 484.7: within 10 %
    absolute = [r for c, r in rows.items() if "total return (Table 2:" in c]
    assert [r["verdict"] for r in absolute] == ["inconclusive", "reproduced"]
    assert "sac-flat: not trained" in rows["Env A: three-layer beats sac-flat in total return (Table 2)"]["reason"]
    # equal dis costs (same synthetic values): no difference, not the paper's sign
    dis = rows["Env B: two-stage has a higher dis cost than three-layer (Table 2)"]
    assert dis["verdict"] == "inconclusive" and dis["paper"] == "439.4 vs 316.5"
    # the unit is the seed: 3 seed means, not 3 x 6 instance values
    beats = rows["Env A: three-layer beats ga in total return (Table 2)"]
    assert "seed means three-layer [" in beats["ours"] and "unit: training/solver seed" in beats["reason"]
    # equivalence with pso reproduced when ours matches it
    a_rows[1] = _row("pso", "baseline", _vals([b + 21 for b in base], seeds=(0, 1, 2)))
    (tmp_path / "table2.json").write_text(json.dumps(data))
    t21 = table2.claim_rows(tmp_path)[0]
    assert t21["claim"].startswith("Env A: three-layer matches pso") and t21["verdict"] == "reproduced"


def test_bad_budget_is_an_input_error():
    from mrta_opt.errors import InputError

    with pytest.raises(InputError):
        table2.settings_for(None)


def test_store_travels_gzipped_and_is_restored_only_when_missing(tmp_path):
    from paper.table2 import pack_store, unpack_store

    db = tmp_path / "table2.sqlite"
    assert not unpack_store(db)  # neither file: nothing to do
    db.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 40)
    pack_store(db)
    gz = tmp_path / "table2.sqlite.gz"
    first = gz.read_bytes()
    pack_store(db)
    assert gz.read_bytes() == first  # same store, same archive bytes
    original = db.read_bytes()
    db.write_bytes(b"newer working copy")
    assert not unpack_store(db) and db.read_bytes() == b"newer working copy"  # never overwrites
    db.unlink()
    assert unpack_store(db) and db.read_bytes() == original
