"""Per-decision latency of the learned three-layer policy: one static allocation round on a
``paper-static`` instance with n = 50 tasks, m = 10 robots, K = 3, on one CPU thread
(torch.set_num_threads(1)). Target (brief): <= 10 ms for the greedy round.

    .venv/bin/python -m pytest benchmarks/bench_learned.py --benchmark-json=learned.json

Runs with learned/checkpoints/paper-static.pt and paper-static-distance.pt when present
(else an untrained network of the paper's shape; ``extra_info["checkpoint"]`` says which). The Sequence layer is the one the
plugin would use (``extra_info["sequencer"]``); ``global_layer`` times the Global
Allocation forward + decode alone.
"""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from mrta_opt.generate import generate  # noqa: E402
from learned.three_layer import checkpoint  # noqa: E402
from learned.three_layer.config import TrainConfig  # noqa: E402
from learned.three_layer.features import instance_features  # noqa: E402
from learned.three_layer.plugin import DEFAULT_CHECKPOINT, load_policy  # noqa: E402
from learned.three_layer.policy import ThreeLayerPolicy  # noqa: E402
from learned.three_layer.sequencing import default_sequencer  # noqa: E402

N, M = 50, 10
SEEDS = (0, 1, 2)


@pytest.fixture(scope="module", params=["paper-static", "paper-static-distance"])
def policy(request):
    torch.set_num_threads(1)
    path = DEFAULT_CHECKPOINT.with_name(f"{request.param}.pt")
    if path.is_file():
        return load_policy(path), str(path.name)
    cfg = TrainConfig(allow_stop=False)
    nets = checkpoint.build_networks(cfg, seed=0)
    return ThreeLayerPolicy(
        nets["actor"],
        nets["selector"],
        k=cfg.k,
        use_position=cfg.use_position,
        allow_stop=cfg.allow_stop,
        sequencer=default_sequencer(),
    ), "untrained"


@pytest.fixture(scope="module")
def instances():
    return [generate("paper-static", n=N, m=M, seed=s) for s in SEEDS]


def _info(benchmark, policy, name, plans):
    benchmark.extra_info.update(
        {
            "checkpoint": name,
            "sequencer": type(policy.sequencer).__name__,
            "n": N,
            "m": M,
            "objective_per_seed": [round(p.value, 3) for p in plans],
        }
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_greedy_round(benchmark, policy, instances, seed):
    pol, name = policy
    plan = benchmark(pol.plan, instances[seed], mode="greedy")
    _info(benchmark, pol, name, [plan])


@pytest.mark.parametrize("seed", SEEDS)
def test_best_of_16_round(benchmark, policy, instances, seed):
    pol, name = policy
    plan = benchmark.pedantic(
        pol.plan, args=(instances[seed],), kwargs={"mode": "sample", "n_samples": 16}, rounds=10, iterations=1
    )
    _info(benchmark, pol, name, [plan])


def test_global_layer(benchmark, policy, instances):
    pol, _ = policy
    robots, tasks, _ = instance_features(instances[0], pol.use_position)
    r, t = torch.as_tensor(robots), torch.as_tensor(tasks)

    @torch.inference_mode()
    def forward():
        from learned.three_layer.global_allocation import greedy_decode

        logits = pol.actor(r[None], t[None], torch.ones(1, M, dtype=torch.bool), torch.ones(1, N, dtype=torch.bool))[0]
        return greedy_decode(torch.softmax(logits, -1), t[:, : pol.k], r[:, : pol.k])

    assert benchmark(forward).shape == (N,)
