"""Checkpoints: plain state dicts plus the config dict, read back with
``torch.load(weights_only=True)`` and validated (format, config, every entry's type, dtype,
shape and finiteness) so a bad file fails with one clear :class:`CheckpointError` instead of a
torch traceback. The shapes a config implies are taken from networks built on torch's ``meta``
device (no memory), so a small file whose config claims ``hidden = 200000`` is refused before
anything of that size is allocated.

Layout (``mrta-three-layer/1``): ``{"format", "config": TrainConfig.to_dict(), "dims":
{"k", "robot_dim", "task_dim", "state_dim"[, "key_dim"]}, "episode", "networks": {name: state_dict}}``.
"""

from __future__ import annotations

import copy
import io
import warnings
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


#: Config fields a checkpoint written before them lacks, read as what that checkpoint did:
#: its policy was evaluated with the capacity-aware packing decode and per-round Env B
#: normalisers, and it was trained one episode per step.
LEGACY = {"global_decode": "pack", "dynamic_scale": "round", "envs_per_step": 1}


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


def _why(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0][:160]}" if lines else type(exc).__name__


def torch_load(path: str | Path) -> Any:
    """``torch.load(path, weights_only=True)`` on the CPU without torch's warnings (a plain
    pickle file printed "Detected pickle protocol 4 ..." before the one-line error)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.load(path, map_location="cpu", weights_only=True)


def load_file(path: str | Path) -> Any:
    """``torch.load(weights_only=True)`` of ``path``; any failure is one CheckpointError."""
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(str(p), "checkpoint not found")
    if p.stat().st_size == 0:
        raise CheckpointError(str(p), "empty file (0 bytes), not a torch checkpoint")
    try:
        return torch_load(p)
    except Exception as exc:  # torch raises many types here; none of them should escape as a traceback
        raise CheckpointError(str(p), f"not a readable torch checkpoint ({_why(exc)})") from None


def read(path: str | Path) -> dict[str, Any]:
    """Load and check the top-level layout (no network built yet)."""
    p = Path(path)
    data = load_file(p)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(str(p), f"expected format {FORMAT!r}, got {got!r}"[:300])
    for key, kind in (("config", dict), ("dims", dict), ("networks", dict), ("episode", int)):
        if key not in data:
            raise CheckpointError(f"{p}:{key}", "missing")
        if not isinstance(data[key], kind) or isinstance(data[key], bool):
            raise CheckpointError(f"{p}:{key}", f"expected {kind.__name__}, got {type(data[key]).__name__}")
    if data["episode"] < 0:
        raise CheckpointError(f"{p}:episode", f"expected an integer >= 0, got {data['episode']}")
    return data


def check_state(module: nn.Module, state: Any, where: str) -> None:
    """Same keys, and per key a tensor of the same dtype and shape (finite, when floating) as
    ``module``'s, else CheckpointError naming the first difference. ``module`` may live on the
    ``meta`` device: only its shapes and dtypes are read."""
    if not isinstance(state, Mapping):
        raise CheckpointError(where, f"expected a state dict, got {type(state).__name__}")
    own = module.state_dict()
    missing = [k for k in own if k not in state]
    extra = [k for k in state if k not in own]
    if missing or extra:
        raise CheckpointError(where, f"parameters differ: missing {missing[:3]}, unexpected {extra[:3]}"[:300])
    for key, t in own.items():
        v = state[key]
        if not isinstance(v, torch.Tensor):
            raise CheckpointError(f"{where}.{key}", f"expected a tensor, got {type(v).__name__}")
        if v.dtype != t.dtype:
            raise CheckpointError(f"{where}.{key}", f"dtype {v.dtype} in the checkpoint, {t.dtype} expected")
        if tuple(v.shape) != tuple(t.shape):
            raise CheckpointError(f"{where}.{key}", f"shape {tuple(v.shape)} in the checkpoint, "
                                                    f"{tuple(t.shape)} expected by the config")
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise CheckpointError(f"{where}.{key}", "NaN or infinite weights")


def load(path: str | Path, expected: TrainConfig | None = None
         ) -> tuple[TrainConfig, dict[str, nn.Module], int]:
    """``(config, networks, episode)``. With ``expected``, the checkpoint's network shape
    (k, hidden, use_position, selection_distance) must equal it."""
    data = read(path)
    cfg = TrainConfig.from_dict({**LEGACY, **data["config"]}, source=f"{path}:config")
    if data["dims"] != dims(cfg):
        raise CheckpointError(f"{path}:dims", f"{data['dims']} does not match its config ({dims(cfg)})")
    if expected is not None:
        for key in ("k", "hidden", "use_position", "selection_distance"):
            if getattr(expected, key) != getattr(cfg, key):
                raise CheckpointError(f"{path}:config.{key}", f"checkpoint has {getattr(cfg, key)!r}, "
                                                              f"expected {getattr(expected, key)!r}")
    with torch.device("meta"):  # the shapes the config implies, without allocating them
        shapes = build_networks(cfg)
    for name in NETWORKS:
        if name not in data["networks"]:
            raise CheckpointError(f"{path}:networks.{name}", "missing")
        check_state(shapes[name], data["networks"][name], f"{path}:networks.{name}")
    nets = build_networks(cfg)  # as large as the checked tensors already in memory
    for name in NETWORKS:
        nets[name].load_state_dict(data["networks"][name])
    return cfg, nets, int(data["episode"])
