"""``nco`` checkpoints (``mrta-nco/2``: the fleet-aware decoder; ``mrta-nco/1`` files, of the
decoder that saw only its own robot, are refused with one line): the config dict, the model's state dict, the step and
the validation figures; read back with ``torch.load(weights_only=True)`` and checked —
format, config (sizes bounded before anything is built), every tensor's type, shape and
finiteness, by the kit's reader :mod:`learned.kit.checkpoint` — so a bad file is one
:class:`CheckpointError` line, never a torch traceback."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import torch

from learned.kit import checkpoint as kit_checkpoint
from learned.kit.checkpoint import CheckpointError  # noqa: F401 (learned.nco.checkpoint.CheckpointError: the old path)
from learned.nco.config import NcoConfig
from learned.nco.model import NcoModel

FORMAT = "mrta-nco/2"
#: formats this reader names but no longer loads
RETIRED = {"mrta-nco/1": "the decoder before the fleet state and the distance scale (retrain it)"}


def build(cfg: NcoConfig, seed: int | None = None) -> NcoModel:
    with torch.random.fork_rng():
        if seed is not None:
            torch.manual_seed(seed)
        return NcoModel(cfg.dim, cfg.layers, cfg.heads, cfg.ff)


def save(path: str | Path, cfg: NcoConfig, model: NcoModel, step: int, extra: Mapping[str, Any] | None = None) -> None:
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}  # loadable without the GPU it trained on
    kit_checkpoint.save(
        path,
        {
            "format": FORMAT,
            "config": cfg.to_dict(),
            "step": int(step),
            "model": state,
            **(dict(extra) if extra else {}),
        },
    )


def read(path: str | Path) -> dict[str, Any]:
    """Load and check the top-level layout (:func:`learned.kit.checkpoint.read`)."""
    return kit_checkpoint.read(path, FORMAT, {"config": dict, "model": dict, "step": int}, retired=RETIRED)


def config_of(path: str | Path) -> NcoConfig:
    """The config a checkpoint was trained with (checked, nothing built)."""
    return NcoConfig.from_dict(read(path)["config"], source=f"{path}:config")


def load(path: str | Path) -> tuple[NcoConfig, NcoModel, dict[str, Any]]:
    """``(config, model in eval mode, the whole checkpoint dict)``: every tensor checked by
    :func:`learned.kit.checkpoint.load_networks` (on the ``meta`` device first)."""
    data = read(path)
    cfg = NcoConfig.from_dict(data["config"], source=f"{path}:config")  # bounded before building
    model = kit_checkpoint.load_networks(lambda: {"model": build(cfg)}, data, ("model",), f"{path}:")["model"]
    assert isinstance(model, NcoModel)
    model.eval()
    return cfg, model, data
