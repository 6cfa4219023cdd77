"""Latency of the ``nco`` policy and its training throughput (pytest-benchmark).

    .venv/bin/python -m pytest benchmarks/bench_nco.py --benchmark-json=nco.json

Latency: one solve (encoder in torch on one thread + the compiled decoder of
learned/nco/decode_jit.py + the evaluator's choice of the best rollout) with
learned/checkpoints/nco.pt, on ``paper-static`` n = 40, m = 8 (greedy and ×8) and on uniform
n = 100, m = 20. Targets (issues 10, 19): greedy <= 10 ms median at n = 40, m = 8; ×8 <= 50 ms.
benchmarks/nco_latency.py times the committed paper-static s0–s9 against an earlier decoder. Training: instances per second of one training step at the
sizes of learned/configs/nco/nco.toml (mean over a fixed list of steps), of one fine-tuning step
(learned/configs/nco/nco-finetune.toml: 32 rollouts, at least 8 instances) and of one behaviour-cloning
step (32 committed labels of mixed sizes, teacher-forced, augmented).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from mrta_opt.generate import generate  # noqa: E402
from learned.nco import plugin  # noqa: E402
from learned.nco.config import NcoConfig  # noqa: E402
from learned.nco.features import encode  # noqa: E402
from learned.nco.rollout import make_batch, rollout  # noqa: E402
from learned.nco.train import draw  # noqa: E402
from learned.nco import checkpoint  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASES = {"n40-m8": ("paper-static", 40, 8), "n100-m20": ("uniform", 100, 20)}
MODES = {"greedy": plugin.NcoParams(), "x8": plugin.NcoParams(augment=8)}


@pytest.fixture(scope="module", autouse=True)
def _one_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.mark.parametrize("mode", list(MODES))
@pytest.mark.parametrize("case", list(CASES))
def test_nco_solve_latency(benchmark, case, mode):
    if not plugin.CHECKPOINT.is_file():
        pytest.skip("learned/checkpoints/nco.pt not committed")
    fam, n, m = CASES[case]
    insts = [generate(fam, n=n, m=m, seed=s) for s in range(3)]
    plugin.load("")  # load + warm-up outside the timing
    state = {"i": 0}

    def one():
        inst = insts[state["i"] % len(insts)]
        state["i"] += 1
        return plugin.plan(inst, MODES[mode], seed=0)

    benchmark.extra_info.update({"case": case, "mode": mode})
    benchmark.pedantic(one, rounds=15, iterations=1, warmup_rounds=3)


@pytest.mark.parametrize("config", ["nco", "nco-finetune"])
def test_nco_training_throughput(benchmark, config):
    cfg = NcoConfig.from_toml(ROOT / "learned" / "configs" / "nco" / f"{config}.toml")
    model = checkpoint.build(cfg, seed=0)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    steps = [draw(cfg, s) for s in range(6)]
    state = {"i": 0, "instances": 0}

    def step():
        insts, info = steps[state["i"] % len(steps)]
        state["i"] += 1
        state["instances"] += len(insts)
        res = rollout(
            model,
            make_batch([encode(i, transform=t) for i, t in zip(insts, info["transforms"])]),
            cfg.rollouts,
            generator=torch.Generator().manual_seed(0),
        )
        loss = -((res.value - res.value.mean(1, keepdim=True)).detach() * res.logp).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    benchmark.pedantic(step, rounds=6, iterations=1)
    benchmark.extra_info["instances_per_s"] = state["instances"] / (benchmark.stats.stats.mean * state["i"])


def test_nco_cloning_throughput(benchmark):
    from learned.nco import clone
    from learned.nco.labels import instance_of, read_records

    cfg = NcoConfig.from_toml(ROOT / "learned" / "configs" / "nco" / "nco-clone.toml")
    recs = read_records(ROOT / cfg.labels)[:96]
    labels = [
        clone.Label(instance_of(r), tuple(tuple(x) for x in r["routes"]), None, r["seed"], r["objective"]) for r in recs
    ]  # (residual rounds read as fresh ones: the throughput is the same)
    data = clone.Data(labels, 0, cfg.clone_batch, cfg.seed)
    model = checkpoint.build(cfg, seed=0)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    rng = np.random.default_rng(0)
    state = {"i": 0, "instances": 0}

    def step():
        part, _ = data.step(state["i"] % data.batches_per_epoch())
        state["i"] += 1
        state["instances"] += len(part)
        f = clone.teacher_forced(model, *clone.augmented(part, rng, True, True))
        opt.zero_grad()
        f.loss.backward()
        opt.step()

    benchmark.pedantic(step, rounds=3, iterations=1)
    benchmark.extra_info["instances_per_s"] = state["instances"] / (benchmark.stats.stats.mean * state["i"])
