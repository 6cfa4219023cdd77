"""Checkpoints: round trip, and clear errors for missing files and mismatches."""

import pytest
import torch

from mrta_opt.errors import InputError
from learned.three_layer import checkpoint
from learned.three_layer.checkpoint import CheckpointError
from learned.three_layer.config import TrainConfig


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


# --- crafted checkpoints (issue 15 item 17) ------------------------------------------------


def _saved(tmp_path, **cfg):
    cfg = TrainConfig(hidden=16, **cfg)
    checkpoint.save(tmp_path / "good.pt", cfg, checkpoint.build_networks(cfg, seed=0), episode=3)
    return torch.load(tmp_path / "good.pt", weights_only=True)


def _first(data):
    return next(iter(data["networks"]["actor"]))


def _nan(data):
    k = _first(data)
    data["networks"]["actor"][k] = torch.full_like(data["networks"]["actor"][k], float("nan"))


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d["networks"]["actor"].__setitem__(_first(d), "hello"), "expected a tensor, got str"),
        (
            lambda d: d["networks"]["actor"].__setitem__(_first(d), d["networks"]["actor"][_first(d)].long()),
            "dtype torch.int64",
        ),
        (_nan, "NaN or infinite"),
        (lambda d: d.__setitem__("episode", "abc"), "episode: expected int"),
        (lambda d: d.__setitem__("networks", [1, 2]), "networks: expected dict"),
        (lambda d: d["networks"].__setitem__("actor", 5), "expected a state dict"),
        (lambda d: d.__setitem__("config", "x"), "config: expected dict"),
    ],
)
def test_crafted_entries_are_one_error(tmp_path, edit, match):
    data = _saved(tmp_path)
    edit(data)
    torch.save(data, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match=match):
        checkpoint.load(tmp_path / "bad.pt")


def test_empty_file_is_one_error(tmp_path):
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(CheckpointError, match="empty file"):
        checkpoint.load(tmp_path / "empty.pt")


def test_huge_config_is_refused_before_building_networks(tmp_path, monkeypatch):
    data = _saved(tmp_path)
    data["config"]["hidden"] = 8192  # the largest the config takes: GBs of weights if built; the file holds 16
    torch.save(data, tmp_path / "huge.pt")
    built = []
    real = checkpoint.build_networks
    monkeypatch.setattr(
        checkpoint,
        "build_networks",
        lambda cfg, seed=None: (built.append(torch.get_default_device()), real(cfg, seed))[1],
    )
    with pytest.raises(CheckpointError, match=r"shape \(16, .*\(8192, "):
        checkpoint.load(tmp_path / "huge.pt")
    assert [d.type for d in built] == ["meta"]  # only shapes were built, never real weights
    data["config"]["hidden"] = 200_000  # beyond the config's bound: refused before any network
    torch.save(data, tmp_path / "huge.pt")
    with pytest.raises(InputError, match="hidden"):
        checkpoint.load(tmp_path / "huge.pt")
    assert len(built) == 1


def test_bad_resume_file_is_one_line(tmp_path, capsys):
    from tests.learned.three_layer.test_train import write_cfg
    from tests.cli_checks import expect_bad_input

    cfg = write_cfg(tmp_path / "tiny.toml", episodes=1, eval_every=0)
    out = tmp_path / "run"
    out.mkdir()
    for content in (b"", b"\x00garbage" * 100):
        (out / "resume.pt").write_bytes(content)
        expect_bad_input(capsys, "train", "--config", cfg, "--out", out, "--resume", "--quiet", words=("resume.pt",))
    torch.save({"config": "{}", "episode": 1}, out / "resume.pt")
    expect_bad_input(
        capsys, "train", "--config", cfg, "--out", out, "--resume", "--quiet", words=("resume.pt", "missing")
    )


def test_sequence_policy_file_is_checked_before_it_is_built(tmp_path):
    from learned.three_layer.sequence.pointer import CHECKPOINT_FORMAT, SequencePolicy
    from learned.three_layer.plugin import CHECKPOINTS

    good = torch.load(CHECKPOINTS / "sequence.pt", weights_only=True)
    assert good["format"] == CHECKPOINT_FORMAT
    huge = {**good, "network": {**good["network"], "hidden": 200_000}}
    nan = {**good, "actor": {k: v * float("nan") for k, v in good["actor"].items()}}
    for data, match in (
        (huge, "shape"),
        (nan, "NaN"),
        ({**good, "network": {**good["network"], "hidden": "x"}}, "network config"),
        ({"format": CHECKPOINT_FORMAT}, "network"),
    ):
        torch.save(data, tmp_path / "bad.pt")
        with pytest.raises(InputError, match=match):
            SequencePolicy.load(tmp_path / "bad.pt")


def test_a_plain_pickle_is_one_error_without_torch_warnings(tmp_path):
    # torch.load(weights_only=True) of a plain pickle warned "Detected pickle protocol 4 ..."
    # (printed before the one-line error) and then refused it
    import pickle
    import warnings

    from learned.nco import checkpoint as nco_checkpoint

    path = tmp_path / "old.pt"
    path.write_bytes(pickle.dumps({"format": checkpoint.FORMAT, "config": {}}, protocol=4))
    for load in (checkpoint.load, nco_checkpoint.load):
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            with pytest.raises(InputError, match="not a readable torch checkpoint"):
                load(path)
        assert [str(w.message)[:60] for w in seen] == []
