"""Latency of one robot's order from the Sequence Optimization layer: n = 20 tasks, one CPU
thread, greedy and best-of-16 sampling.

    .venv/bin/python -m pytest benchmarks/bench_sequence.py --benchmark-json=sequence.json

Uses learned/checkpoints/sequence.pt when present, else an untrained network of the same shape.
"""

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from learned.three_layer.sequence.pointer import PointerConfig, SequencePolicy, build  # noqa: E402

CHECKPOINT = Path(__file__).resolve().parents[1] / "learned" / "checkpoints" / "sequence.pt"


@pytest.fixture(scope="module")
def policy():
    torch.set_num_threads(1)
    if CHECKPOINT.is_file():
        return SequencePolicy.load(CHECKPOINT)
    return SequencePolicy(build(PointerConfig(), seed=0)[0])  # same shapes, same cost


@pytest.mark.parametrize("mode", ["greedy", "sample"])
def test_order_n20(benchmark, policy, mode):
    rng = np.random.default_rng(0)
    start, tasks = rng.random(2) * 20, rng.random((20, 2)) * 20
    order = benchmark(policy.order, start, tasks, mode=mode, n_samples=16, seed=0)
    assert sorted(order) == list(range(20))
