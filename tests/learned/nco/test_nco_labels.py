"""learned.nco.labels: the behaviour-cloning label maker, its resume rules, seeds and loader."""

from __future__ import annotations

import fcntl
import gzip
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices
from mrta_opt.generate import generate
from mrta_opt.io import read_toml
from learned.nco import labels as L

ROOT = Path(__file__).resolve().parents[3]
#: a budget no test machine runs into: every record is the deterministic ``pyvrp@20it`` one
FAST = L.Teacher(iterations=20, time_limit=600.0, exact_max_n=0)
QUIET = {"log": lambda *a, **k: None}


def _lines(path: Path) -> list[str]:
    return (path / L.LABELS).read_text().splitlines()


@pytest.fixture(scope="module")
def three(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("labels")
    res = L.make(out, 3, workers=1, teacher=FAST, **QUIET)
    assert res == {"written": 3, "skipped": 0, "failed": 0}
    return out


def test_tiny_run_writes_valid_records(three):
    recs = [json.loads(x) for x in _lines(three)]
    assert sorted(r["seed"] for r in recs) == [L.LABEL_SEED0 + i for i in range(3)]
    for r in recs:
        assert {k: r[k] for k in ("seed", "family", "n", "m", "k", "options")} == L.spec(r["seed"] - L.LABEL_SEED0)
        assert r["source"] == "pyvrp@20it" and r["iterations"] >= 20 and r["time"] >= 0
        inst = L.instance_of(r)
        assert len(r["routes"]) == inst.m
        ev = evaluate_indices(inst, r["routes"])
        assert ev.feasible and ev.objective == r["objective"]
    meta = json.loads((three / L.META).read_text())
    assert meta["format"] == L.FORMAT and meta["draw"] == L.DRAW.to_dict() and len(meta["sessions"]) == 1


def test_same_label_same_plan(three):
    # the iteration budget makes the teacher deterministic: solving label 0 again gives its record
    rec = json.loads(_lines(three)[0])
    got = L.solve_label(L.spec(rec["seed"] - L.LABEL_SEED0), FAST)
    assert got["routes"] == rec["routes"]


def test_resume_adds_only_the_missing_and_drops_a_cut_off_line(tmp_path, three):
    out = tmp_path / "run"
    out.mkdir()
    full = (three / L.LABELS).read_bytes()
    lines = full.splitlines(keepends=True)
    # labels 0 and 2 present, label 1's line cut off mid-write
    (out / L.LABELS).write_bytes(lines[0] + lines[2] + lines[1][:25])
    assert len(L.read_records(out / L.LABELS)) == 2  # reading drops the partial line
    res = L.make(out, 4, workers=2, teacher=FAST, **QUIET)
    assert res == {"written": 2, "skipped": 2, "failed": 0}
    text = (out / L.LABELS).read_bytes()
    assert text.startswith(lines[0] + lines[2]) and text.endswith(b"\n")
    recs = [json.loads(x) for x in text.splitlines()]
    assert sorted(r["seed"] for r in recs) == [L.LABEL_SEED0 + i for i in range(4)]
    assert json.loads(lines[1])["routes"] == next(r for r in recs if r["seed"] == L.LABEL_SEED0 + 1)["routes"]
    # nothing left to do: a second resume writes nothing
    assert L.make(out, 4, workers=1, teacher=FAST, **QUIET) == {"written": 0, "skipped": 4, "failed": 0}
    assert len(json.loads((out / L.META).read_text())["sessions"]) == 2


def test_a_bad_middle_line_is_named(tmp_path, three):
    lines = _lines(three)
    (tmp_path / L.LABELS).write_text(lines[0] + '\n{"seed": 5, oops\n' + lines[1] + "\n")
    with pytest.raises(InputError, match=r"labels.jsonl:2: not a label record"):
        L.read_records(tmp_path / L.LABELS)


def test_a_second_maker_on_the_same_folder_is_refused(tmp_path):
    with (tmp_path / L.LOCK).open("a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(InputError, match="another 'labels make'"):
            L.make(tmp_path, 1, teacher=FAST, **QUIET)
    assert not (tmp_path / L.LABELS).exists()


def test_a_broken_meta_or_label_file_is_one_error_and_writes_nothing(tmp_path, three):
    (tmp_path / L.META).write_text("{")
    with pytest.raises(InputError, match=r"meta\.json"):
        L.make(tmp_path, 1, teacher=FAST, **QUIET)
    assert (tmp_path / L.META).read_text() == "{" and not (tmp_path / L.LABELS).exists()
    (tmp_path / L.META).unlink()
    (tmp_path / L.LABELS).write_text("[1]\n" + _lines(three)[0] + "\n")
    with pytest.raises(InputError, match=r"labels.jsonl:1: not a label record"):
        L.make(tmp_path, 2, teacher=FAST, **QUIET)
    assert not (tmp_path / L.META).exists()


def _committed_seeds() -> set[int]:
    seeds = set()
    for man in (ROOT / "instances").glob("*/manifest.json"):
        for e in json.loads(man.read_text()).get("instances", []):
            if "seed" in e:
                seeds.add(int(e["seed"]))
    return seeds


def test_label_seeds_are_disjoint_from_committed_validation_and_training_seeds():
    from learned.three_layer.episodes import TRAIN_SEED_BASE
    from paper.budget import BUDGETS
    from learned.nco.config import NcoConfig
    from learned.nco.train import TRAIN_SEED0, VALIDATION_SEED0, draw

    lo, hi = L.label_seed(0), L.label_seed(L.MAX_LABELS - 1)
    assert (lo, hi) == (500_000, 999_999)
    committed = _committed_seeds()
    assert committed and max(committed) < lo
    # nco validation: seeds 100 .. 100 + validation_seeds - 1, validation_seeds <= 100 (config bound)
    with pytest.raises(InputError):
        NcoConfig(validation_seeds=101)
    assert VALIDATION_SEED0 + 100 <= lo
    # held-out evaluation: seeds 0 .. eval_instances - 1 of every budget
    assert max(max(b.eval_instances, b.eval_instances_dynamic) for b in BUDGETS.values()) < lo
    # training: both trainers draw seeds >= 10**6; check nco's draw itself for several configs
    assert TRAIN_SEED0 > hi and TRAIN_SEED_BASE > hi
    for cfg_seed in (0, 1, 7):
        cfg = NcoConfig(seed=cfg_seed, n_tasks=(20, 24), n_robots=(4, 5), max_batch=2, residual_share=0.2)
        for step in (0, 1, 999):
            insts, _ = draw(cfg, step)
            assert all(int(i.name.rsplit("-s", 1)[1]) > hi for i in insts)
    with pytest.raises(InputError):
        L.label_seed(L.MAX_LABELS)


def test_draw_is_the_nco_training_draw():
    toml = read_toml(ROOT / "learned" / "configs" / "nco" / "nco.toml")
    for key, value in L.DRAW.to_dict().items():
        assert toml[key] == value, key
    specs = [L.spec(i) for i in range(400)]
    assert {s["family"] for s in specs} == set(L.DRAW.families)
    assert all(20 <= s["n"] <= 100 and 4 <= s["m"] <= 20 and s["k"] in (1, 2, 3) for s in specs)
    closed = sum(s["options"]["return_to_start"] for s in specs) / len(specs)
    residual = sum("residual" in s["options"] for s in specs) / len(specs)
    assert 0.08 < closed < 0.25 and 0.12 < residual < 0.3
    assert [L.spec(i) for i in range(5)] == specs[:5]  # deterministic


def test_loader_regenerates_the_instances_and_checks_objectives(tmp_path, three):
    got = list(L.load_labels(three))
    assert len(got) == 3
    for inst, routes, rec in got:
        ref = generate(rec["family"], n=rec["n"], m=rec["m"], k=rec["k"], seed=rec["seed"])
        if rec["options"]["return_to_start"]:
            ref = ref.replace(return_to_start=True)
        res = rec["options"].get("residual")
        if res:
            cost, cap = ref.activation_cost.copy(), ref.capacity.copy()
            for i, left in zip(res["robots"], res["left"]):
                cost[i], cap[i] = 0.0, cap[i] * left
            ref = ref.replace(activation_cost=cost, capacity=cap)
            assert L.deployed(rec).tolist() == [float(i in res["robots"]) for i in range(rec["m"])]
        assert inst.to_dict() == ref.to_dict()
        assert evaluate_indices(ref, routes).objective == rec["objective"]
    # a residual round is among the labels the loader rebuilds
    idx = next(i for i in range(100) if "residual" in L.spec(i)["options"])
    sp = L.spec(idx)
    inst = L.instance_of(sp)
    base = generate(sp["family"], n=sp["n"], m=sp["m"], k=sp["k"], seed=sp["seed"])
    robots = sp["options"]["residual"]["robots"]
    assert np.all(inst.activation_cost[robots] == 0)
    assert np.allclose(
        inst.capacity[robots], base.capacity[robots] * np.array(sp["options"]["residual"]["left"])[:, None]
    )


def test_loader_refuses_a_wrong_objective_or_plan(tmp_path, three):
    rec = json.loads(_lines(three)[0])
    bad = tmp_path / "obj.jsonl"
    bad.write_text(json.dumps({**rec, "objective": rec["objective"] + 1.0}) + "\n")
    with pytest.raises(InputError, match=r"seed 500000\.objective: recorded"):
        list(L.load_labels(bad))
    a = next(i for i, r in enumerate(rec["routes"]) if r)
    dup = [list(r) for r in rec["routes"]]
    dup[(a + 1) % len(dup)].append(dup[a][0])  # a task served twice
    bad.write_text(json.dumps({**rec, "routes": dup}) + "\n")
    with pytest.raises(InputError, match=r"seed 500000\.routes"):
        list(L.load_labels(bad))


def test_export_is_sorted_reproducible_and_loadable(tmp_path, three):
    a, b = tmp_path / "a.jsonl.gz", tmp_path / "b.jsonl.gz"
    assert L.export(three, a) == 3
    L.export(three, b)
    assert a.read_bytes() == b.read_bytes()
    seeds = [json.loads(x)["seed"] for x in gzip.decompress(a.read_bytes()).splitlines()]
    assert seeds == sorted(seeds)
    assert [r["seed"] for _, _, r in L.load_labels(a)] == seeds
    # growing a committed file: a folder with one more label merged into it, in place
    more = tmp_path / "more"
    more.mkdir()
    extra = L.solve_label(L.spec(7), FAST)
    inst = L.instance_of(L.spec(7))
    rec = {**L.spec(7), **extra, "objective": evaluate_indices(inst, extra["routes"]).objective, "at": 0.0}
    (more / L.LABELS).write_text(json.dumps(rec) + "\n")
    assert L.main(["export", str(more), str(a), str(a)]) == 0
    assert [r["seed"] for _, _, r in L.load_labels(a)] == seeds + [L.label_seed(7)]
    assert L.main(["export", str(a)]) == 2


def test_stats_and_cli(three, tmp_path, capsys):
    assert L.main(["stats", str(three)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"3 labels in {three}") and "pyvrp@20it" in text and "per hour" in text
    assert L.main(["make", "--out", str(tmp_path), "--count", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --count: expected an integer in [1, 500000], got 0"
    assert L.main(["make", "--out", str(tmp_path), "--count", "1", "--time-limit", "nan"]) == 2
    assert capsys.readouterr().err.strip().startswith("error: --time-limit: expected seconds")
    assert not (tmp_path / L.LABELS).exists()


def test_labels_never_import_torch():
    code = (
        "import sys; from learned.nco import labels as L; "
        "L.solve_label(L.spec(48), L.Teacher(iterations=5, time_limit=600.0, exact_max_n=100, exact_limit=0.5)); "
        "L.instance_of(L.spec(1)); import mrta_opt.bench.worker; "
        "assert 'torch' not in sys.modules, 'torch imported'"
    )
    assert L.spec(48)["n"] <= 100
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
