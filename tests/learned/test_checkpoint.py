"""Checkpoints: round trip, and clear errors for missing files and mismatches."""

import pytest
import torch

from mrta_opt.errors import InputError
from learned import checkpoint
from learned.checkpoint import CheckpointError
from learned.config import TrainConfig


def test_round_trip(tmp_path):
    cfg = TrainConfig(hidden=16)
    nets = checkpoint.build_networks(cfg, seed=3)
    checkpoint.save(tmp_path / "c.pt", cfg, nets, episode=7)
    cfg2, nets2, ep = checkpoint.load(tmp_path / "c.pt", expected=cfg)
    assert cfg2 == cfg and ep == 7
    for name in checkpoint.NETWORKS:
        a, b = nets[name].state_dict(), nets2[name].state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a)


def test_seeded_build_is_deterministic_and_leaves_global_rng():
    state = torch.random.get_rng_state()
    a = checkpoint.build_networks(TrainConfig(hidden=8), seed=5)["actor"].state_dict()
    b = checkpoint.build_networks(TrainConfig(hidden=8), seed=5)["actor"].state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert torch.equal(state, torch.random.get_rng_state())


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="checkpoint not found"):
        checkpoint.load(tmp_path / "nope.pt")


def test_not_a_checkpoint(tmp_path):
    (tmp_path / "x.pt").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="not a readable torch checkpoint"):
        checkpoint.load(tmp_path / "x.pt")
    torch.save({"format": "something-else"}, tmp_path / "y.pt")
    with pytest.raises(CheckpointError, match="expected format"):
        checkpoint.load(tmp_path / "y.pt")


def test_config_mismatch(tmp_path):
    cfg = TrainConfig(hidden=16)
    checkpoint.save(tmp_path / "c.pt", cfg, checkpoint.build_networks(cfg), episode=0)
    with pytest.raises(CheckpointError, match=r"config\.hidden.*16.*32"):
        checkpoint.load(tmp_path / "c.pt", expected=TrainConfig(hidden=32))


def test_shape_mismatch_names_the_tensor(tmp_path):
    cfg = TrainConfig(hidden=16)
    nets = checkpoint.build_networks(cfg)
    checkpoint.save(tmp_path / "c.pt", cfg, nets, episode=0)
    data = torch.load(tmp_path / "c.pt", weights_only=True)
    data["networks"]["actor"]["f_a.lin1.weight"] = torch.zeros(16, 9)
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match=r"networks\.actor\.f_a\.lin1\.weight.*\(16, 9\).*\(16, 5\)"):
        checkpoint.load(tmp_path / "bad.pt")
    data["config"]["bogus"] = 1
    torch.save(data, tmp_path / "bad2.pt")
    with pytest.raises(InputError, match="bogus"):
        checkpoint.load(tmp_path / "bad2.pt")
