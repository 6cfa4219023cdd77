"""Checkpoints: plain state dicts plus the config dict, read back with
``torch.load(weights_only=True)`` and validated (format, config, every tensor's shape) so a
mismatch fails with one clear :class:`CheckpointError` instead of a torch traceback.

Layout (``mrta-three-layer/1``): ``{"format", "config": TrainConfig.to_dict(), "dims":
{"k", "robot_dim", "task_dim", "state_dim"[, "key_dim"]}, "episode", "networks": {name: state_dict}}``.
"""

from __future__ import annotations

import copy
import io
import pickle
from pathlib import Path
from typing import Any, Mapping

import torch
from torch import nn

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from learned.config import TrainConfig
from learned.features import robot_dim, task_dim
from learned.global_allocation import SATM, AllocationActor, AllocationCritic
from learned.individual_selection import SelectionActor, SelectionCritic, key_dim

FORMAT = "mrta-three-layer/1"
NETWORKS = ("actor", "critic", "mixer", "critic_target", "mixer_target", "selector", "selection_critic",
            "selection_target")


class CheckpointError(InputError):
    """A checkpoint file that is missing, malformed, or does not match the networks."""


def dims(cfg: TrainConfig) -> dict[str, int]:
    d = {"k": cfg.k, "robot_dim": robot_dim(cfg.k, cfg.use_position),
         "task_dim": task_dim(cfg.k, cfg.use_position), "state_dim": robot_dim(cfg.k, False)}
    if cfg.selection_distance:  # (absent from files written before the variant existed)
        d["key_dim"] = key_dim(cfg.k, True)
    return d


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
    data = {"format": FORMAT, "config": cfg.to_dict(), "dims": dims(cfg), "episode": int(episode),
            "networks": {name: nets[name].state_dict() for name in NETWORKS}}
    buf = io.BytesIO()
    torch.save(data, buf)
    write_atomic(path, buf.getvalue())


def read(path: str | Path) -> dict[str, Any]:
    """Load and check the top-level layout (no network built yet)."""
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(str(p), "checkpoint not found")
    try:
        data = torch.load(p, map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, ValueError, OSError, pickle.UnpicklingError) as exc:
        raise CheckpointError(str(p), f"not a readable torch checkpoint ({type(exc).__name__}: "
                                      f"{str(exc).splitlines()[0][:160]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(str(p), f"expected format {FORMAT!r}, got {got!r}")
    for key in ("config", "dims", "networks", "episode"):
        if key not in data:
            raise CheckpointError(f"{p}:{key}", "missing")
    return data


def check_state(module: nn.Module, state: Mapping[str, torch.Tensor], where: str) -> None:
    """Same keys and shapes as ``module``'s, else CheckpointError naming the first difference."""
    own = module.state_dict()
    missing = [k for k in own if k not in state]
    extra = [k for k in state if k not in own]
    if missing or extra:
        raise CheckpointError(where, f"parameters differ: missing {missing[:3]}, unexpected {extra[:3]}")
    for key, t in own.items():
        if tuple(state[key].shape) != tuple(t.shape):
            raise CheckpointError(f"{where}.{key}", f"shape {tuple(state[key].shape)} in the checkpoint, "
                                                    f"{tuple(t.shape)} expected by the config")


def load(path: str | Path, expected: TrainConfig | None = None
         ) -> tuple[TrainConfig, dict[str, nn.Module], int]:
    """``(config, networks, episode)``. With ``expected``, the checkpoint's network shape
    (k, hidden, use_position, selection_distance) must equal it."""
    data = read(path)
    cfg = TrainConfig.from_dict(data["config"], source=f"{path}:config")
    if data["dims"] != dims(cfg):
        raise CheckpointError(f"{path}:dims", f"{data['dims']} does not match its config ({dims(cfg)})")
    if expected is not None:
        for key in ("k", "hidden", "use_position", "selection_distance"):
            if getattr(expected, key) != getattr(cfg, key):
                raise CheckpointError(f"{path}:config.{key}", f"checkpoint has {getattr(cfg, key)!r}, "
                                                              f"expected {getattr(expected, key)!r}")
    nets = build_networks(cfg)
    for name in NETWORKS:
        if name not in data["networks"]:
            raise CheckpointError(f"{path}:networks.{name}", "missing")
        check_state(nets[name], data["networks"][name], f"{path}:networks.{name}")
        nets[name].load_state_dict(data["networks"][name])
    return cfg, nets, int(data["episode"])
