"""The one replay buffer (preallocated tensors, padded axes with per-row lengths, sampled with
the run's numpy generator, saved whole in the resume state) and the soft target update, shared
by the SAC-style methods (three-layer, sac-flat)."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch import nn

Batch = dict[str, torch.Tensor]


def collate(items: Sequence[Mapping[str, torch.Tensor]]) -> Batch:
    """Stack dicts of tensors, zero/False-padding every dim to the batch maximum, so
    decisions with different n and m share a batch (padding is masked out downstream)."""
    out: Batch = {}
    for key in items[0]:
        ts = [it[key] for it in items]
        shape = [max(t.shape[d] for t in ts) for d in range(ts[0].dim())]
        buf = torch.zeros([len(ts), *shape], dtype=ts[0].dtype)
        for b, t in enumerate(ts):
            at: tuple[Any, ...] = (b, *[slice(0, s) for s in t.shape])
            buf[at] = t
        out[key] = buf
    return out


#: A field of a :class:`TensorBuffer`: its per-row shape (ints, or the name of a padded axis
#: such as ``"N"``) and dtype.
FieldSpec = tuple[tuple[int | str, ...], torch.dtype]


class TensorBuffer:
    """FIFO replay of at most ``capacity`` rows in tensors; uniform sampling. The tensors grow
    (doubling, up to ``capacity`` rows) as rows arrive, so memory follows what is stored.

    ``spec`` names each field's per-row shape; a dim given as a string is a padded axis with
    maximum ``axes[name]`` (e.g. ``"N"`` tasks). Rows are stored zero/False-padded to the
    axis maxima with their true length per axis, and a sampled batch is cut to the largest
    length among its rows, so it equals :func:`collate` of the same rows (the padding is
    masked out downstream) at index-gather cost. ``sample`` draws the indices exactly as the
    list buffer did (``rng.integers(0, len, size)``)."""

    def __init__(self, capacity: int, spec: Mapping[str, FieldSpec], axes: Mapping[str, int]):
        self.capacity = int(capacity)
        self.spec = dict(spec)
        self.axes = {a: int(v) for a, v in axes.items()}
        rows = min(self.capacity, 1024)
        self.data = {
            k: torch.zeros((rows, *[self.axes[d] if isinstance(d, str) else d for d in shape]), dtype=dtype)
            for k, (shape, dtype) in self.spec.items()
        }
        self.lengths = {a: torch.zeros(rows, dtype=torch.long) for a in self.axes}
        self.size = 0
        self.next = 0

    def _reserve(self, rows: int) -> None:
        """Room for ``min(rows, capacity)`` rows (the rows past the stored ones are zero)."""
        have = next(iter(self.data.values())).shape[0]
        if min(rows, self.capacity) <= have:
            return
        new = min(self.capacity, max(rows, 2 * have))
        self.data = {k: torch.cat([v, v.new_zeros((new - have, *v.shape[1:]))]) for k, v in self.data.items()}
        self.lengths = {a: torch.cat([v, v.new_zeros(new - have)]) for a, v in self.lengths.items()}

    def __len__(self) -> int:
        return self.size

    def add_batch(self, rows: Mapping[str, torch.Tensor], lengths: Mapping[str, torch.Tensor | int]) -> None:
        """Append ``B`` rows: ``rows[field]`` is ``[B, *shape]`` with each padded axis at most its
        maximum (the rest is zero-padded here); ``lengths[axis]`` is each row's true length
        ``[B]`` (or one int for all). Rows beyond the capacity overwrite the oldest."""
        b = next(iter(rows.values())).shape[0]
        if b == 0:
            return
        if b > self.capacity:  # only the newest `capacity` rows would survive
            rows = {k: v[b - self.capacity :] for k, v in rows.items()}
            lengths = {a: (v[b - self.capacity :] if isinstance(v, torch.Tensor) else v) for a, v in lengths.items()}
            b = self.capacity
        self._reserve(self.size + b)  # before the buffer is full, next == size: slots < size + b
        slots = (self.next + torch.arange(b)) % self.capacity
        for key, (shape, _) in self.spec.items():
            v = rows[key].detach()
            dst = self.data[key]
            if any(isinstance(d, str) for d in shape):
                dst[slots] = 0
                index: tuple[Any, ...] = (slots, *[slice(0, n) for n in v.shape[1:]])
                dst[index] = v.to(dst.dtype)
            else:
                dst[slots] = v.to(dst.dtype)
        for a, length in lengths.items():
            self.lengths[a][slots] = torch.as_tensor(length, dtype=torch.long).expand(b)
        self.next = (self.next + b) % self.capacity
        self.size = min(self.capacity, self.size + b)

    def gather(self, idx: torch.Tensor) -> Batch:
        """Rows ``idx`` as a batch, each padded axis cut to the largest length among them."""
        cut = {a: max(1, int(v[idx].max())) for a, v in self.lengths.items()}
        out: Batch = {}
        for key, (shape, _) in self.spec.items():
            t = self.data[key][idx]
            for d, name in enumerate(shape):
                if isinstance(name, str):
                    t = t.narrow(d + 1, 0, cut[name])
            out[key] = t
        return out

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        idx = rng.integers(0, self.size, size=batch_size)
        return self.gather(torch.as_tensor(idx, dtype=torch.long))

    def state_dict(self) -> dict:
        """The filled rows only, each padded axis cut to its longest row (resume files stay
        as small as the data)."""
        n = self.size
        data = self.gather(torch.arange(n)) if n else {k: v[:0] for k, v in self.data.items()}
        return {
            "capacity": self.capacity,
            "next": self.next,
            "size": n,
            "data": {k: v.clone() for k, v in data.items()},
            "lengths": {a: v[:n].clone() for a, v in self.lengths.items()},
        }

    def load_state_dict(self, state: Mapping) -> None:
        if "items" in state:  # a list buffer's state (resume.pt written before this buffer)
            return self._load_items(int(state["capacity"]), int(state["next"]), list(state["items"]))
        if int(state["capacity"]) != self.capacity or set(state["data"]) != set(self.data):
            raise ValueError(
                f"buffer of capacity {state['capacity']} with fields {sorted(state['data'])}, "
                f"expected {self.capacity} with {sorted(self.data)}"
            )
        n = int(state["size"])
        self._reserve(n)
        for k, v in state["data"].items():
            self.data[k].zero_()
            self.data[k][(slice(0, n), *[slice(0, d) for d in v.shape[1:]])] = v
        for a, v in state["lengths"].items():
            self.lengths[a].zero_()
            self.lengths[a][:n] = v
        self.size, self.next = n, int(state["next"])

    def _load_items(self, capacity: int, nxt: int, items: list) -> None:
        if capacity != self.capacity:
            raise ValueError(f"buffer of capacity {capacity}, expected {self.capacity}")
        self.size = self.next = 0
        for item in items:
            lengths: dict[str, Any] = {}
            for key, (shape, _) in self.spec.items():
                for d, name in enumerate(shape):
                    if isinstance(name, str):
                        lengths[name] = max(lengths.get(name, 0), int(item[key].shape[d]))
            self.add_batch({k: v.unsqueeze(0) for k, v in item.items() if k in self.spec}, lengths)
        self.next = nxt


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """θ' ← τ·θ + (1 − τ)·θ'."""
    for t, s in zip(target.parameters(), source.parameters()):
        t.mul_(1.0 - tau).add_(s, alpha=tau)


# ------------------------------------------------------------------ global layer
