"""train(init=...): a fresh run starts from another run's networks (few-shot fine-tuning)."""

import pytest
import torch

from learned.three_layer import checkpoint
from learned.three_layer.config import TrainConfig
from learned.three_layer.train import train

TINY = dict(
    episodes=2,
    n_tasks=(6, 6),
    n_robots=(3, 3),
    batch_size=2,
    buffer_size=8,
    selection_buffer_size=32,
    updates_per_episode=1,
    hidden=8,
    eval_every=0,
    checkpoint_every=2,
)


def _same(a, b):
    return all(torch.equal(x, y) for x, y in zip(a.state_dict().values(), b.state_dict().values()))


def test_init_warm_starts_a_fresh_run_and_is_ignored_on_resume(tmp_path):
    src = TrainConfig(seed=0, **TINY)
    train(src, tmp_path / "src", progress=False)
    _, src_nets, _ = checkpoint.load(tmp_path / "src" / "checkpoint.pt")
    tgt = TrainConfig(seed=5, family="uniform", **{**TINY, "episodes": 0})
    train(tgt, tmp_path / "ft", progress=False, init=tmp_path / "src" / "checkpoint.pt")
    _, ft_nets, ep = checkpoint.load(tmp_path / "ft" / "checkpoint.pt")
    assert ep == 0 and all(_same(src_nets[k], ft_nets[k]) for k in checkpoint.NETWORKS)
    # without init the seed-5 networks differ from the source's
    train(tgt, tmp_path / "scratch", progress=False)
    assert not _same(src_nets["actor"], checkpoint.load(tmp_path / "scratch" / "checkpoint.pt")[1]["actor"])
    # resuming continues the fine-tuned run (init is not applied again): the same networks as
    # fine-tuning the source for 2 episodes in one go
    train(
        tgt.replace(episodes=2),
        tmp_path / "ft",
        resume=True,
        progress=False,
        init=tmp_path / "scratch" / "checkpoint.pt",
    )
    train(tgt.replace(episodes=2), tmp_path / "ft2", progress=False, init=tmp_path / "src" / "checkpoint.pt")
    resumed, whole = (checkpoint.load(tmp_path / d / "checkpoint.pt") for d in ("ft", "ft2"))
    assert resumed[2] == whole[2] == 2
    assert all(_same(resumed[1][k], whole[1][k]) for k in checkpoint.NETWORKS)


def test_init_with_other_network_shapes_is_refused(tmp_path):
    train(TrainConfig(seed=0, **TINY), tmp_path / "src", progress=False)
    with pytest.raises(checkpoint.CheckpointError) as info:
        train(
            TrainConfig(seed=0, **{**TINY, "hidden": 16}),
            tmp_path / "ft",
            progress=False,
            init=tmp_path / "src" / "checkpoint.pt",
        )
    assert "hidden" in info.value.field
