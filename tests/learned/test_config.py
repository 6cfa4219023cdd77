"""learned.config.TrainConfig: every field checked at construction (one InputError naming it)."""

import math

import pytest

from mrta_opt.cli import main
from mrta_opt.errors import InputError
from learned.config import TrainConfig


@pytest.mark.parametrize("field, value", [("alpha", math.inf), ("alpha", True), ("tau", True), ("gamma", False),
                                          ("alpha", math.nan), ("tau", math.inf)])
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
    with pytest.raises(InputError, match="cannot read"):
        TrainConfig.from_toml(tmp_path)
