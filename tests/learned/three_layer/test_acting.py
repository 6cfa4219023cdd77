"""The one three-layer forward (learned/three_layer/acting.py) that training and inference both
act with: the decode chosen by an argument, candidates in order (greedy first under
"best_of"), a batch of decisions deciding as each decision alone, and training's record."""

import pytest
import torch

from mrta_opt.generate import generate
from learned.three_layer import checkpoint
from learned.three_layer.acting import forward, single, stack
from learned.three_layer.config import TrainConfig
from learned.three_layer.episodes import static_decision
from learned.three_layer.policy import ThreeLayerPolicy

CFG = TrainConfig(hidden=16)


@pytest.fixture(scope="module")
def nets():
    return {k: v.eval() for k, v in checkpoint.build_networks(CFG, seed=3).items()}


def decisions(sizes=((9, 3), (6, 4), (10, 2))):
    return [static_decision(generate("paper-static", n=n, m=m, k=3, seed=s), CFG) for s, (n, m) in enumerate(sizes)]


def run(nets, st, seed=0, **kw):
    kw = {"k": 3, "allow_stop": False, **kw}
    return forward(nets["actor"], nets["selector"], st, generator=torch.Generator().manual_seed(seed), **kw)


@pytest.mark.parametrize(
    "global_layer, global_decode", [(True, "argmax"), (True, "sample"), (True, "pack"), (False, "argmax")]
)
def test_candidates_per_decode(nets, global_layer, global_decode):
    st = stack(decisions())
    kw = {"global_layer": global_layer, "global_decode": global_decode}
    greedy = run(nets, st, **kw)
    drawn = run(nets, st, decode="sample", samples=3, **kw)
    best = run(nets, st, decode="best_of", samples=3, **kw)
    assert (greedy.per_decision, drawn.per_decision, best.per_decision) == (1, 3, 4)
    for e, d in enumerate(decisions()):
        assert best.candidates(e)[0] == greedy.candidates(e)[0]  # the greedy candidate first
        for cand in best.candidates(e) + drawn.candidates(e):
            assert len(cand) == len(d.robots)
            flat = [j for sel in cand for j in sel]
            assert len(flat) == len(set(flat)) and all(0 <= j < len(d.tasks) for j in flat)
    again = run(nets, st, decode="best_of", samples=3, **kw)
    assert again.selected == best.selected  # seeded
    other = run(nets, st, seed=1, decode="sample", samples=3, **kw)
    assert other.selected != drawn.selected


@pytest.mark.parametrize("global_layer", [True, False])
def test_a_batch_decides_greedily_as_each_decision_alone(nets, global_layer):
    ds = decisions()
    both = run(nets, stack(ds), global_layer=global_layer)
    for e, d in enumerate(ds):
        assert both.candidates(e) == run(nets, single(d.robots, d.tasks), global_layer=global_layer).selected


def test_inference_is_the_forward(nets):
    d = decisions()[0]
    pol = ThreeLayerPolicy(nets["actor"], nets["selector"], k=3, use_position=False, allow_stop=False)
    for mode, decode in (("greedy", "greedy"), ("sample", "best_of")):
        got = pol.select(
            d.robots.numpy(), d.tasks.numpy(), mode=mode, n_samples=5, generator=torch.Generator().manual_seed(4)
        )
        assert got == run(nets, single(d.robots, d.tasks), seed=4, decode=decode, samples=5).selected


def test_record_is_training_only(nets):
    st = stack(decisions())
    acted = run(nets, st, decode="sample", record=True)
    assert acted.reward.shape == (3,) and acted.policy is not None and acted.transitions
    assert run(nets, st).reward is None
    with pytest.raises(ValueError, match="decode must be 'sample'"):
        run(nets, st, decode="best_of", record=True)
    with pytest.raises(ValueError, match="decode must be one of"):
        run(nets, st, decode="pack")
