"""Discrete soft actor-critic (Christodoulou 2019: expectations over actions computed exactly
from π, no reparameterisation) for both allocation layers, plus replay and soft updates.

Global Allocation (paper eq. 9–10):
- actor loss  = −α·H(π) − SATM(Σ_a π(a)·Q(T, a)).  (Eq. 9 prints "−α·Σπ·log π", which
  would *reward* low entropy; the SAC sign, −α·H, is used.) SATM's weights come from the
  context alone, so they are computed without gradient: the actor's gradient is the same,
  and no backward pass runs through the mixer's attention (the mixer is the critic's).
- critic loss = ½‖y − SATM(Q(T, k))‖², with y = r in "bandit" mode (static Env A: one
  allocation round per episode, so there is no next state) and y = r + γ(1−done)·V'(next)
  in "td" mode (dynamic Env B: several rounds), where V' is the target critic and target
  mixer applied to Σ_a π(a|s')·(Q'(s', a) − α log π(a|s')).
Individual Selection: a per-robot MDP (one pick per step), ordinary discrete SAC with a
target critic: y = r + γ(1−done)·Σ_a π(a|s')(Q'(s', a) − α log π(a|s')).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import torch
from torch import nn

from learned.global_allocation import SATM, AllocationActor, AllocationCritic, allocation_mask
from learned.individual_selection import (SelectionActor, SelectionCritic, SelectionState,
                                          selection_mask)
from learned.nets import entropy

Batch = dict[str, torch.Tensor]


# --------------------------------------------------------------------------- replay
def collate(items: Sequence[Mapping[str, torch.Tensor]]) -> Batch:
    """Stack dicts of tensors, zero/False-padding every dim to the batch maximum, so
    decisions with different n and m share a batch (padding is masked out downstream)."""
    out: Batch = {}
    for key in items[0]:
        ts = [it[key] for it in items]
        shape = [max(t.shape[d] for t in ts) for d in range(ts[0].dim())]
        buf = torch.zeros([len(ts), *shape], dtype=ts[0].dtype)
        for b, t in enumerate(ts):
            buf[(b, *[slice(0, s) for s in t.shape])] = t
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
        self.data = {k: torch.zeros((rows, *[self.axes[d] if isinstance(d, str) else d for d in shape]),
                                    dtype=dtype) for k, (shape, dtype) in self.spec.items()}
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
            rows = {k: v[b - self.capacity:] for k, v in rows.items()}
            lengths = {a: (v[b - self.capacity:] if isinstance(v, torch.Tensor) else v) for a, v in lengths.items()}
            b = self.capacity
        self._reserve(self.size + b)  # before the buffer is full, next == size: slots < size + b
        slots = (self.next + torch.arange(b)) % self.capacity
        for key, (shape, _) in self.spec.items():
            v = rows[key].detach()
            dst = self.data[key]
            if any(isinstance(d, str) for d in shape):
                dst[slots] = 0
                index = (slots, *[slice(0, n) for n in v.shape[1:]])
                dst[index] = v.to(dst.dtype)
            else:
                dst[slots] = v.to(dst.dtype)
        for a, v in lengths.items():
            self.lengths[a][slots] = torch.as_tensor(v, dtype=torch.long).expand(b)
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
        return {"capacity": self.capacity, "next": self.next, "size": n,
                "data": {k: v.clone() for k, v in data.items()},
                "lengths": {a: v[:n].clone() for a, v in self.lengths.items()}}

    def load_state_dict(self, state: Mapping) -> None:
        if "items" in state:  # a list buffer's state (resume.pt written before this buffer)
            return self._load_items(int(state["capacity"]), int(state["next"]), list(state["items"]))
        if int(state["capacity"]) != self.capacity or set(state["data"]) != set(self.data):
            raise ValueError(f"buffer of capacity {state['capacity']} with fields {sorted(state['data'])}, "
                             f"expected {self.capacity} with {sorted(self.data)}")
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
            lengths = {}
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
def global_soft_value(actor: AllocationActor, critic: AllocationCritic, mixer: SATM, robots, tasks,
                      robot_mask, task_mask, alpha: float) -> torch.Tensor:
    """SATM(Σ_a π(a|s)·(Q(s, a) − α log π(a|s))) ``[B]`` (the soft state value)."""
    logp = torch.log_softmax(actor(robots, tasks, robot_mask, task_mask), -1)
    q, ctx = critic(robots, tasks)
    valid = allocation_mask(robot_mask, task_mask)
    v = (logp.exp() * (q - alpha * logp)).masked_fill(~valid, 0.0).sum(-1)
    return mixer(v, ctx, task_mask)


def global_critic_loss(critic: AllocationCritic, mixer: SATM, batch: Batch, *, gamma: float = 0.98,
                       alpha: float = 0.05, targets: tuple[AllocationActor, AllocationCritic, SATM] | None = None,
                       diag: dict[str, float] | None = None) -> torch.Tensor:
    """Eq. 10. ``targets`` = (actor, target critic, target mixer) switches on "td" mode.
    ``diag`` (a dict) receives the critic's R² on the batch (:mod:`learned.kit.diagnostics`)."""
    q, ctx = critic(batch["robots"], batch["tasks"])
    q_k = q.gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)  # [B, N]
    pred = mixer(q_k, ctx, batch["task_mask"])
    y = batch["reward"]
    if targets is not None:
        actor, t_critic, t_mixer = targets
        with torch.no_grad():
            v = global_soft_value(actor, t_critic, t_mixer, batch["next_robots"], batch["next_tasks"],
                                  batch["next_robot_mask"], batch["next_task_mask"], alpha)
            # a next state with no open task or no allocable robot has value 0
            live = batch["next_task_mask"].any(-1) & batch["next_robot_mask"].any(-1)
            y = y + gamma * (1.0 - batch["done"]) * torch.where(live, v, torch.zeros_like(v))
    if diag is not None:
        _r2(diag, y, pred)
    return 0.5 * ((y - pred) ** 2).mean()


def _r2(diag: dict[str, float], y: torch.Tensor, pred: torch.Tensor) -> None:
    from learned.kit.diagnostics import R2, explained_variance

    r2 = explained_variance(y, pred)
    if r2 is not None:
        diag[R2] = r2


def global_actor_loss(actor: AllocationActor, critic: AllocationCritic, mixer: SATM, batch: Batch, *,
                      alpha: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 9 -> (loss, mean entropy per task). Critic values are held fixed; gradients
    reach the actor through π (and SATM's input), never the critic's parameters."""
    logits = actor(batch["robots"], batch["tasks"], batch["robot_mask"], batch["task_mask"])
    logp = torch.log_softmax(logits, -1)
    valid = allocation_mask(batch["robot_mask"], batch["task_mask"])
    with torch.no_grad():  # SATM's weights depend on the (fixed) context only: no gradient through them
        q, ctx = critic(batch["robots"], batch["tasks"])
        w, b = mixer.weights(ctx, batch["task_mask"])
    expected_q = (logp.exp() * q).masked_fill(~valid, 0.0).sum(-1)  # [B, N]
    h = entropy(logp, valid).masked_fill(~batch["task_mask"], 0.0)  # [B, N]
    loss = (-alpha * h.sum(-1) - mixer.mix(expected_q, w, b, batch["task_mask"])).mean()
    return loss, h.sum() / batch["task_mask"].sum().clamp(min=1)


# --------------------------------------------------------------- selection layer
def _states(batch: Batch) -> tuple[SelectionState, SelectionState]:
    w = batch.get("dist_weight")  # distance-aware variant only
    now = SelectionState(batch["remaining"], batch["cost"], batch["active"], batch["pool"], batch["available"],
                         batch.get("position"), w)
    nxt = SelectionState(batch["next_remaining"], batch["cost"], batch["next_active"], batch["pool"],
                         batch["next_available"], batch.get("next_position"), w)
    return now, nxt


def _actions(batch: Batch) -> torch.Tensor:
    p = batch["available"].shape[1]
    a = batch["action"]
    return torch.where(a < 0, torch.full_like(a, p), a)  # -1 (stop) -> column P


def selection_critic_loss(critic: SelectionCritic, target: SelectionCritic, actor: SelectionActor,
                          batch: Batch, *, gamma: float, alpha: float, allow_stop: bool) -> torch.Tensor:
    s, s2 = _states(batch)
    q = critic(s).gather(-1, _actions(batch).unsqueeze(-1)).squeeze(-1)
    with torch.no_grad():
        mask2 = selection_mask(s2, allow_stop)
        logp2 = torch.log_softmax(actor(s2, allow_stop), -1)
        v2 = (logp2.exp() * (target(s2) - alpha * logp2)).masked_fill(~mask2, 0.0).sum(-1)
        y = batch["reward"] + gamma * (1.0 - batch["done"]) * v2
    return 0.5 * ((q - y) ** 2).mean()


def selection_actor_loss(actor: SelectionActor, critic: SelectionCritic, batch: Batch, *, alpha: float,
                         allow_stop: bool) -> tuple[torch.Tensor, torch.Tensor]:
    s, _ = _states(batch)
    mask = selection_mask(s, allow_stop)
    logp = torch.log_softmax(actor(s, allow_stop), -1)
    with torch.no_grad():
        q = critic(s)
    p = logp.exp()
    loss = (p * (alpha * logp - q)).masked_fill(~mask, 0.0).sum(-1).mean()
    return loss, entropy(logp, mask).mean()
