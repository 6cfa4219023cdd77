"""nco behaviour cloning and the fleet-aware decoder: the teacher-forced replay scores the
label, a tiny policy learns a label by heart, padding changes nothing, cloning runs resume
exactly, and the new config fields and checkpoint format are checked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from mrta_opt.errors import InputError
from mrta_opt.evaluator import evaluate_indices, objective
from mrta_opt.generate import generate
from mrta_opt.solvers.run import solve
from learned.nco import checkpoint, clone
from learned.nco import labels as L
from learned.nco.config import NcoConfig
from learned.nco.construct import make_batch
from learned.nco.features import encode
from learned.nco.infer import DecoderWeights, decode, encode_many
from learned.nco.rollout import rollout
from learned.nco.train import greedy_objectives, train

TINY = dict(dim=16, layers=1, heads=2, ff=32)
#: a cheap PyVRP reference for the validation set of the training runs below
REF = dict(validation_pyvrp_iterations=10)


def _label(inst, routes, seed=0, deployed=None) -> clone.Label:
    return clone.Label(inst, tuple(tuple(r) for r in routes), deployed, seed, objective(inst, routes))


def _greedy_label(inst) -> clone.Label:
    sol, _ = solve("greedy", inst, time_limit=30.0, seed=0)
    ids = {t: j for j, t in enumerate(inst.task_ids)}
    routes = [[ids[t] for t in sol.routes.get(r, [])] for r in inst.robot_ids]
    assert evaluate_indices(inst, routes).feasible
    return _label(inst, routes)


CASES = [
    generate("paper-static", n=12, m=4, seed=3),
    generate("uniform", n=10, m=3, k=2, seed=4),
    generate("clustered", n=9, m=5, k=1, seed=5).replace(return_to_start=True),
    generate("limited-robots", n=8, m=1, seed=6),
]


@pytest.mark.parametrize("permute", [False, True])
def test_the_replay_scores_each_label_and_every_step_has_a_target(permute):
    labels = [_greedy_label(i) for i in CASES]
    encs, plans = clone.augmented(labels, np.random.default_rng(0), True, permute)
    model = checkpoint.build(NcoConfig(**TINY), seed=0)
    f = clone.teacher_forced(model, encs, plans)
    got = f.value.detach().numpy() * np.array([e.value_scale for e in encs])
    np.testing.assert_allclose(got, [lab.objective for lab in labels], rtol=1e-4, atol=1e-3)
    served = sum(len(r) for lab in labels for r in lab.routes)
    assert f.moves >= served  # every task move, plus the end moves that are real moves
    assert torch.isfinite(f.loss) and f.loss > 0
    f.loss.backward()
    assert all(p.grad is None or torch.isfinite(p.grad).all() for p in model.parameters())


def test_a_tiny_policy_learns_one_label_by_heart():
    inst = generate("uniform", n=8, m=3, k=2, seed=11)
    lab = _greedy_label(inst)
    model = checkpoint.build(NcoConfig(**TINY), seed=0)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    first = None
    for _ in range(150):
        f = clone.teacher_forced(model, *clone.augmented([lab], np.random.default_rng(0), False, False))
        first = first if first is not None else float(f.loss.detach())
        opt.zero_grad()
        f.loss.backward()
        opt.step()
    assert float(f.loss.detach()) < 0.1 * first and f.accuracy == 1.0
    model.eval()
    assert greedy_objectives(model, [inst])[0] == pytest.approx(lab.objective, abs=1e-6)


def test_padding_changes_no_decision():
    small, big = generate("paper-static", n=9, m=3, seed=1), generate("uniform", n=15, m=6, seed=2)
    model = checkpoint.build(NcoConfig(**TINY), seed=3).eval()
    with torch.no_grad():
        alone = rollout(model, make_batch([encode(small)]), 1, greedy=True, distinct_first=False)
        both = rollout(model, make_batch([encode(small), encode(big)]), 1, greedy=True, distinct_first=False)
    assert both.routes(0, 0, small.m) == alone.routes(0, 0, small.m)
    assert torch.allclose(both.value[0], alone.value[0], atol=1e-5)


@pytest.mark.parametrize("inst", CASES + [generate("uniform", n=12, m=4, seed=9)], ids=lambda i: f"{i.name}-m{i.m}")
def test_numpy_decoder_matches_torch_with_the_fleet_state(inst):
    model = checkpoint.build(NcoConfig(**TINY), seed=4).eval()
    with torch.no_grad():  # larger term weights, so the fleet terms decide moves
        model.decoder.terms.copy_(torch.tensor([2.0, -2.0, -2.0, -2.0, -1.5, 1.0, 2.0]))
    deployed = (np.arange(inst.m) % 2).astype(float)
    with torch.no_grad():
        ref = rollout(
            model, make_batch([encode(inst, deployed=deployed)]), 1, greedy=True, distinct_first=False
        ).routes(0, 0, inst.m)
    enc, pre = encode_many(model, inst, [0], deployed=deployed)
    got = decode(enc, pre, DecoderWeights.of(model), which=np.zeros(1, int), sample=np.zeros(1, bool))[0]
    assert got == ref


def test_data_batches_depend_on_the_step_alone():
    labels = [_label(i, [[] for _ in range(i.m)], seed=s) for s, i in enumerate(CASES * 5)]
    a, b = clone.Data(labels, 2, 4, seed=7), clone.Data(labels, 2, 4, seed=7)
    b.step(5)  # another order of calls
    for s in (0, 3, 4, 9):
        assert [x.seed for x in a.step(s)[0]] == [x.seed for x in b.step(s)[0]]
    seen = sorted(x.seed for s in range(a.batches_per_epoch()) for x in a.step(s)[0])
    assert seen == sorted(x.seed for x in a.train)  # one epoch: each training label once
    assert not {x.seed for x in a.holdout} & set(seen)
    with pytest.raises(InputError, match="label_holdout"):
        clone.Data(labels, len(labels), 4, seed=0)


@pytest.fixture(scope="module")
def label_file(tmp_path_factory) -> Path:
    """The first committed labels of the smallest size, as a .jsonl (the loader regenerates them)."""
    root = Path(__file__).resolve().parents[3]
    recs = [r for r in L.read_records(root / "learned/labels/nco-labels.jsonl.gz") if r["n"] <= 24][:8]
    assert len(recs) == 8
    out = tmp_path_factory.mktemp("clone") / "labels.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in recs))
    return out


def test_cloning_runs_resume_exactly(tmp_path, label_file):
    cfg = NcoConfig(
        **TINY,
        objective="clone",
        labels=str(label_file),
        label_holdout=2,
        clone_batch=3,
        steps=6,
        eval_every=3,
        checkpoint_every=2,
        validation_seeds=1,
        **REF,
    )
    quiet = {"progress": False, "log": lambda *a: None}
    train(cfg, tmp_path / "a", **quiet)
    train(NcoConfig.from_dict({**cfg.to_dict(), "steps": 4}), tmp_path / "b", **quiet)
    train(cfg, tmp_path / "b", resume=True, **quiet)
    cols = lambda p: [  # noqa: E731
        (r.split(",")[0], r.split(",")[10], r.split(",")[12]) for r in (p / "metrics.csv").read_text().splitlines()
    ]
    assert cols(tmp_path / "a") == cols(tmp_path / "b")
    rows = (tmp_path / "a" / "validation.csv").read_text().splitlines()
    head = rows[0].split(",")
    last = dict(zip(head, rows[-1].split(",")))
    assert float(last["holdout_accuracy"]) >= 0 and last["median_gap_to_pyvrp_pct"]
    _, model, data = checkpoint.load(tmp_path / "a" / "last.pt")
    assert data["step"] == 6


def test_fine_tuning_starts_from_the_given_weights(tmp_path, label_file):
    quiet = {"progress": False, "log": lambda *a: None}
    base = NcoConfig(
        **TINY,
        objective="clone",
        labels=str(label_file),
        label_holdout=2,
        clone_batch=3,
        steps=2,
        eval_every=2,
        checkpoint_every=2,
        validation_seeds=1,
        **REF,
    )
    train(base, tmp_path / "clone", **quiet)
    tune = NcoConfig(
        **TINY,
        init=str(tmp_path / "clone" / "last.pt"),
        steps=0,
        n_tasks=(8, 10),
        n_robots=(2, 3),
        rollouts=4,
        validation_seeds=1,
        **REF,
    )
    train(tune, tmp_path / "tune", **quiet)
    a = checkpoint.load(tmp_path / "clone" / "last.pt")[1].state_dict()
    b = checkpoint.load(tmp_path / "tune" / "last.pt")[1].state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(InputError, match="dim"):
        train(
            NcoConfig(
                dim=32,
                layers=1,
                heads=2,
                ff=32,
                init=str(tmp_path / "clone" / "last.pt"),
                steps=0,
                validation_seeds=1,
                **REF,
            ),
            tmp_path / "bad",
            **quiet,
        )


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("objective", "imitate", "objective"),
        ("device", "tpu", "device"),
        ("clone_batch", 0, "clone_batch"),
        ("permute_robots", 1, "permute_robots"),
        ("min_batch", -1, "min_batch"),
    ],
)
def test_new_config_fields_are_checked(field, value, match):
    with pytest.raises(InputError, match=match):
        NcoConfig(**{field: value})
    with pytest.raises(InputError, match="labels"):
        NcoConfig(objective="clone")


def test_a_cuda_device_without_a_gpu_is_one_line(tmp_path):
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    with pytest.raises(InputError, match="device"):
        train(
            NcoConfig(**TINY, device="cuda", steps=1, validation_seeds=1, **REF),
            tmp_path / "x",
            progress=False,
            log=lambda *a: None,
        )


def test_a_first_generation_checkpoint_is_refused_in_one_line(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"format": "mrta-nco/1", "config": {}, "step": 0, "model": {}}, path)
    with pytest.raises(checkpoint.CheckpointError, match="retired"):
        checkpoint.load(path)


@pytest.mark.parametrize("name", ["nco-stage1", "nco", "nco-clone", "nco-finetune"])
def test_the_committed_nco_configs_load(name):
    root = Path(__file__).resolve().parents[3]
    cfg = NcoConfig.from_toml(root / "learned" / "configs" / "nco" / f"{name}.toml")
    if cfg.objective == "clone":
        assert (root / cfg.labels).is_file()
