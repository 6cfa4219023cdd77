"""learned.three_layer.config.TrainConfig: every field checked at construction (one InputError naming it)."""

import math

import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from learned.three_layer.config import TrainConfig


@pytest.mark.parametrize(
    "field, value",
    [("alpha", math.inf), ("alpha", True), ("tau", True), ("gamma", False), ("alpha", math.nan), ("tau", math.inf)],
)
def test_entropy_and_discount_coefficients_are_finite_numbers(field, value):
    # alpha = inf passed the check and the first sampled action raised a torch traceback;
    # alpha = true trained with alpha = 1
    with pytest.raises(InputError) as exc:
        TrainConfig(**{field: value})
    assert exc.value.field == field


def test_infinite_alpha_in_toml_is_one_line_and_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "inf.toml"
    cfg.write_text("episodes = 2\nn_tasks = [6, 8]\nn_robots = [2, 3]\nhidden = 8\nalpha = inf\n")
    out = tmp_path / "run"
    assert main(["train", "--config", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "alpha" in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())


def test_hidden_is_bounded():
    # hidden = 10**6 (10**12 weights per layer) passed and `mrta train` was killed for memory
    with pytest.raises(InputError) as exc:
        TrainConfig(hidden=10**6)
    assert exc.value.field == "hidden"
    assert TrainConfig(hidden=8192).hidden == 8192


def test_a_config_path_that_is_a_directory_is_one_input_error(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        TrainConfig.from_toml(tmp_path)


@pytest.mark.parametrize(
    "field, value",
    [
        ("n_tasks", 5),  # a scalar: TypeError ('int' object is not iterable)
        ("n_robots", "8"),
        ("n_tasks", [8, 10**9]),  # the replay buffers asked for 256 GB
        ("n_robots", [2, 10**6]),
        ("seed", 2**64),  # a traceback in torch.Generator.manual_seed
        ("threads", 100000),
        ("eval_instances", 10**9),  # generated 10**9 held-out instances: a hang
        ("episodes", 10**12),
        ("actor_lr", True),  # a bool passed as the number 1
        ("critic_lr", False),
        ("map_size", 40.0),  # validated, never used: the families' map is 20 x 20
        ("buffer_size", 10**9),
        ("family", 3),
    ],
)
def test_training_config_is_bounded(field, value):
    with pytest.raises(InputError) as exc:
        TrainConfig(**{field: value})
    assert exc.value.field == field


def test_replay_buffers_are_bounded_together():
    # each size within its own bound, together 40 GB of preallocated replay
    with pytest.raises(InputError, match="GiB") as exc:
        TrainConfig(n_tasks=(8, 5000), n_robots=(2, 500), buffer_size=10**5)
    assert exc.value.field == "buffer_size"
    assert TrainConfig(seed=2**63 - 1, threads=256, eval_instances=1000).seed == 2**63 - 1


def test_config_read_is_size_capped(tmp_path, capsys, monkeypatch):
    # --config /dev/zero read without end (the whole device into memory)
    monkeypatch.setenv("MRTA_MAX_INPUT_BYTES", "4096")
    assert main(["train", "--config", "/dev/zero", "-o", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "/dev/zero" in err and "input limit" in err
    assert not (tmp_path / "r").exists()
