"""The one checkpoint reader of every learned method: files read with
``torch.load(weights_only=True)`` and checked (format, typed top-level fields, every network
tensor's type, dtype, shape and finiteness) so that a bad file is one :class:`CheckpointError`
line, never a torch traceback. Shapes are checked against networks built on torch's ``meta``
device first (no memory), so a small file whose config claims a huge network is refused before
anything of that size is allocated.

A method's checkpoint module keeps only its layout: its format string, how to build its
networks from its config, and which networks the file holds (:func:`read`, then
:func:`load_networks`).
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import torch
from torch import nn

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic


class CheckpointError(InputError):
    """A checkpoint (or resume state) that is missing, malformed, or does not match its config."""


def why(exc: BaseException) -> str:
    """``Type: first line`` of an exception, for a one-line error."""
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
        raise CheckpointError(str(p), f"not a readable torch checkpoint ({why(exc)})") from None


def save(path: str | Path, data: Mapping[str, Any]) -> None:
    """``torch.save`` of ``data``, written atomically (a kill never leaves half a file)."""
    buf = io.BytesIO()
    torch.save(dict(data), buf)
    write_atomic(path, buf.getvalue())


def read(
    path: str | Path,
    fmt: str | None,
    fields: Mapping[str, type | tuple[type, ...]],
    what: str = "",
    retired: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """Load ``path`` and check its top level: a dict whose ``format`` is ``fmt`` (None: no
    format key) and whose ``fields`` have their types (bools are not ints; an ``episode`` or
    ``step`` is ``>= 0``). ``what`` names the kind in the format error (``"a sac-flat checkpoint"``);
    ``retired``: formats no longer loaded, each with why (one line naming it)."""
    p = Path(path)
    data = load_file(p)
    if retired and isinstance(data, dict) and data.get("format") in retired:
        raise CheckpointError(str(p), f"format {data['format']!r} is retired: {retired[data['format']]}")
    if fmt is not None and (not isinstance(data, dict) or data.get("format") != fmt):
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(str(p), f"expected format {fmt!r}{f' ({what})' if what else ''}, got {got!r}"[:300])
    if not isinstance(data, dict):
        raise CheckpointError(str(p), f"expected {what or 'a checkpoint dict'}, got {type(data).__name__}")
    for key, kind in fields.items():
        if key not in data:
            raise CheckpointError(f"{p}:{key}", "missing")
        v = data[key]
        if not isinstance(v, kind) or (isinstance(v, bool) and kind is not bool):
            name = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise CheckpointError(f"{p}:{key}", f"expected {name}, got {type(v).__name__}")
        if key in ("episode", "step") and isinstance(v, int) and v < 0:
            raise CheckpointError(f"{p}:{key}", f"expected an integer >= 0, got {v}")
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
            raise CheckpointError(
                f"{where}.{key}", f"shape {tuple(v.shape)} in the checkpoint, {tuple(t.shape)} expected by the config"
            )
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise CheckpointError(f"{where}.{key}", "NaN or infinite weights")


def load_networks(
    build: Callable[[], Mapping[str, nn.Module]], states: Any, names: Iterable[str], where: str
) -> dict[str, nn.Module]:
    """The networks ``build()`` makes, with ``states[name]`` loaded for each of ``names``:
    every state is checked against networks built on the ``meta`` device first, then the real
    ones are built and loaded (``where``: the file and the key of the states, for the error's
    field: ``"run/x.pt:networks"`` names ``run/x.pt:networks.actor``, ``"x.pt:"`` names ``x.pt:actor``)."""
    if not isinstance(states, Mapping):
        raise CheckpointError(where, f"expected a dict of state dicts, got {type(states).__name__}")
    names = tuple(names)
    at = {n: f"{where}{n}" if where.endswith(":") else f"{where}.{n}" for n in names}
    with torch.device("meta"):  # the shapes the config implies, without allocating them
        shapes = build()
    for name in names:
        if name not in states:
            raise CheckpointError(at[name], "missing")
        check_state(shapes[name], states[name], at[name])
    nets = dict(build())  # as large as the checked tensors already in memory
    for name in names:
        nets[name].load_state_dict(states[name])
    return nets


def parse_config(parse: Callable[[], Any], where: str) -> Any:
    """``parse()`` (a config's ``from_dict``), its InputError / TypeError / ValueError as one
    CheckpointError naming ``where``."""
    try:
        return parse()
    except CheckpointError:
        raise
    except (TypeError, ValueError) as exc:  # InputError included
        raise CheckpointError(where, str(exc)[:300]) from None
