"""``nco`` checkpoints (``mrta-nco/2``: the fleet-aware decoder; ``mrta-nco/1`` files, of the
decoder that saw only its own robot, are refused with one line): the config dict, the model's state dict, the step and
the validation figures; read back with ``torch.load(weights_only=True)`` and checked —
format, config (sizes bounded before anything is built), every tensor's type, shape and
finiteness — so a bad file is one :class:`CheckpointError` line, never a torch traceback."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Mapping

import torch

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from learned.checkpoint import torch_load
from learned.nco.config import NcoConfig
from learned.nco.model import NcoModel

FORMAT = "mrta-nco/2"
#: formats this reader names but no longer loads
RETIRED = {"mrta-nco/1": "the decoder before the fleet state and the distance scale (retrain it)"}


class CheckpointError(InputError):
    """A checkpoint that is missing, malformed, or does not match its config."""


def build(cfg: NcoConfig, seed: int | None = None) -> NcoModel:
    with torch.random.fork_rng():
        if seed is not None:
            torch.manual_seed(seed)
        return NcoModel(cfg.dim, cfg.layers, cfg.heads, cfg.ff)


def save(path: str | Path, cfg: NcoConfig, model: NcoModel, step: int, extra: Mapping[str, Any] | None = None) -> None:
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}  # loadable without the GPU it trained on
    data = {"format": FORMAT, "config": cfg.to_dict(), "step": int(step), "model": state,
            **(dict(extra) if extra else {})}
    buf = io.BytesIO()
    torch.save(data, buf)
    write_atomic(path, buf.getvalue())


def read(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(str(p), "checkpoint not found")
    if p.stat().st_size == 0:
        raise CheckpointError(str(p), "empty file, not a checkpoint")
    try:
        data = torch_load(p)
    except Exception as exc:  # noqa: BLE001 -- torch raises many types for a bad file; all are one line
        first = (str(exc).splitlines() or [""])[0][:160]
        raise CheckpointError(str(p), f"not a readable torch checkpoint ({type(exc).__name__}: {first})") from None
    if isinstance(data, dict) and data.get("format") in RETIRED:
        raise CheckpointError(str(p), f"format {data['format']!r} is retired: {RETIRED[data['format']]}")
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(str(p), f"expected format {FORMAT!r}, got {got!r}")
    for key in ("config", "model", "step"):
        if key not in data:
            raise CheckpointError(f"{p}:{key}", "missing")
    if not isinstance(data["step"], int) or isinstance(data["step"], bool):
        raise CheckpointError(f"{p}:step", "expected an integer")
    if not isinstance(data["model"], dict):
        raise CheckpointError(f"{p}:model", "expected a state dict")
    return data


def config_of(path: str | Path) -> NcoConfig:
    """The config a checkpoint was trained with (checked, nothing built)."""
    return NcoConfig.from_dict(read(path)["config"], source=f"{path}:config")


def load(path: str | Path) -> tuple[NcoConfig, NcoModel, dict[str, Any]]:
    """``(config, model in eval mode, the whole checkpoint dict)``."""
    data = read(path)
    cfg = NcoConfig.from_dict(data["config"], source=f"{path}:config")  # bounded before building
    model = build(cfg)
    own = model.state_dict()
    state = data["model"]
    missing = [k for k in own if k not in state]
    extra = [k for k in state if k not in own]
    if missing or extra:
        raise CheckpointError(f"{path}:model", f"parameters differ: missing {missing[:3]}, unexpected {extra[:3]}")
    for key, t in own.items():
        v = state[key]
        if not isinstance(v, torch.Tensor) or v.dtype != t.dtype:
            raise CheckpointError(f"{path}:model.{key}", f"expected a {t.dtype} tensor, got {type(v).__name__}")
        if tuple(v.shape) != tuple(t.shape):
            raise CheckpointError(f"{path}:model.{key}", f"shape {tuple(v.shape)}, expected {tuple(t.shape)}")
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise CheckpointError(f"{path}:model.{key}", "contains NaN or infinity")
    model.load_state_dict(state)
    model.eval()
    return cfg, model, data
