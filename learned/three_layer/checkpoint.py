"""Checkpoints: plain state dicts plus the config dict, read back with
``torch.load(weights_only=True)`` and validated (format, config, every entry's type, dtype,
shape and finiteness: :mod:`learned.kit.checkpoint`, the reader every method shares) so a bad
file fails with one clear :class:`CheckpointError` instead of a torch traceback.

Layout (``mrta-three-layer/1``): ``{"format", "config": TrainConfig.to_dict(), "dims":
{"k", "robot_dim", "task_dim", "state_dim"[, "key_dim"]}, "episode", "networks": {name: state_dict}}``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any, Mapping

import torch
from torch import nn

from learned.three_layer.config import TrainConfig
from learned.three_layer.features import robot_dim, task_dim
from learned.three_layer.global_allocation import SATM, AllocationActor, AllocationCritic
from learned.three_layer.individual_selection import SelectionActor, SelectionCritic, key_dim
from learned.kit import checkpoint as kit_checkpoint
from learned.kit.checkpoint import (  # noqa: F401 (old paths)
    CheckpointError,
    check_state,
    load_file,
    load_networks,
    torch_load,
)
from learned.kit.checkpoint import why as _why  # noqa: F401 (learned.three_layer.checkpoint._why: the old path)

FORMAT = "mrta-three-layer/1"
NETWORKS = (
    "actor",
    "critic",
    "mixer",
    "critic_target",
    "mixer_target",
    "selector",
    "selection_critic",
    "selection_target",
)


#: Config fields a checkpoint written before them lacks, read as what that checkpoint did:
#: its policy was evaluated with the capacity-aware packing decode and per-round Env B
#: normalisers, and it was trained one episode per step.
LEGACY = {"global_decode": "pack", "dynamic_scale": "round", "envs_per_step": 1}


def dims(cfg: TrainConfig) -> dict[str, int]:
    d = {
        "k": cfg.k,
        "robot_dim": robot_dim(cfg.k, cfg.use_position),
        "task_dim": task_dim(cfg.k, cfg.use_position),
        "state_dim": robot_dim(cfg.k, False),
    }
    if cfg.selection_distance:  # (absent from files written before the variant existed)
        d["key_dim"] = key_dim(cfg.k, True)
    return d


class Temperature(nn.Module):
    """The Global layer's learned α (``target_entropy`` > 0): one parameter, log α."""

    def __init__(self, alpha: float):
        super().__init__()
        self.log_alpha = nn.Parameter(torch.tensor(float(math.log(max(alpha, 1e-8)))))

    def forward(self) -> torch.Tensor:
        return self.log_alpha.exp()


def network_names(cfg: TrainConfig) -> tuple[str, ...]:
    """The networks a checkpoint of ``cfg`` holds: :data:`NETWORKS`, plus ``temperature`` when α
    is tuned (``target_entropy`` > 0)."""
    return NETWORKS + (("temperature",) if cfg.target_entropy > 0 else ())


def build_networks(cfg: TrainConfig, seed: int | None = None) -> dict[str, nn.Module]:
    """All networks of both allocation layers; targets start as copies of their sources."""
    with torch.random.fork_rng():  # seeded initial weights without leaking into global RNG state
        if seed is not None:
            torch.manual_seed(seed)
        nets = _fresh(cfg)
    nets["critic_target"] = copy.deepcopy(nets["critic"])
    nets["mixer_target"] = copy.deepcopy(nets["mixer"])
    nets["selection_target"] = copy.deepcopy(nets["selection_critic"])
    for name in ("critic_target", "mixer_target", "selection_target"):
        nets[name].requires_grad_(False)
    if cfg.target_entropy > 0:
        nets["temperature"] = Temperature(cfg.alpha)
    return nets


def _fresh(cfg: TrainConfig) -> dict[str, nn.Module]:
    d = dims(cfg)
    return {
        "actor": AllocationActor(d["robot_dim"], d["task_dim"], cfg.hidden),
        "critic": AllocationCritic(d["robot_dim"], d["task_dim"], cfg.hidden),
        "mixer": SATM(cfg.hidden),
        "selector": SelectionActor(d["state_dim"], d.get("key_dim", cfg.k + 1), cfg.hidden),
        "selection_critic": SelectionCritic(d["state_dim"], d.get("key_dim", cfg.k + 1), cfg.hidden),
    }


def save(path: str | Path, cfg: TrainConfig, nets: Mapping[str, nn.Module], episode: int) -> None:
    kit_checkpoint.save(
        path,
        {
            "format": FORMAT,
            "config": cfg.to_dict(),
            "dims": dims(cfg),
            "episode": int(episode),
            "networks": {name: nets[name].state_dict() for name in network_names(cfg)},
        },
    )


def read(path: str | Path) -> dict[str, Any]:
    """Load and check the top-level layout (no network built yet)."""
    return kit_checkpoint.read(path, FORMAT, {"config": dict, "dims": dict, "networks": dict, "episode": int})


def load(path: str | Path, expected: TrainConfig | None = None) -> tuple[TrainConfig, dict[str, nn.Module], int]:
    """``(config, networks, episode)``. With ``expected``, the checkpoint's network shape
    (k, hidden, use_position, selection_distance) must equal it."""
    data = read(path)
    cfg = TrainConfig.from_dict({**LEGACY, **data["config"]}, source=f"{path}:config")
    if data["dims"] != dims(cfg):
        raise CheckpointError(f"{path}:dims", f"{data['dims']} does not match its config ({dims(cfg)})")
    if expected is not None:
        for key in ("k", "hidden", "use_position", "selection_distance"):
            if getattr(expected, key) != getattr(cfg, key):
                raise CheckpointError(
                    f"{path}:config.{key}", f"checkpoint has {getattr(cfg, key)!r}, expected {getattr(expected, key)!r}"
                )
    nets = load_networks(lambda: build_networks(cfg), data["networks"], network_names(cfg), f"{path}:networks")
    return cfg, nets, int(data["episode"])
