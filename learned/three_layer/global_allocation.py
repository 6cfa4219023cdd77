"""Global Allocation layer (paper §4.1): actor (eq. 5–7), critic (eq. 8) and the SATM mixer.

Shapes: ``robots [B, M, Fr]``, ``robot_mask [B, M]`` (True = allocable, K_i = 1; False =
busy or padding), ``tasks [B, N, Ft]``, ``task_mask [B, N]`` (True = an unallocated task,
S_j = 0; False = padding). The action is one robot per task: ``k [B, N]`` (MultiDiscrete).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from learned.kit.nets import Embedding, masked_logits


def allocation_mask(robot_mask: torch.Tensor, task_mask: torch.Tensor) -> torch.Tensor:
    """``[B, N, M]``: task j may go to robot i iff both are real and robot i is allocable."""
    return task_mask[:, :, None] & robot_mask[:, None, :]


class AllocationActor(nn.Module):
    """π(A_i | T_j) = softmax over allocable robots of (E_i^a)ᵀ E_j^t / √d (eq. 6–7)."""

    def __init__(self, robot_dim: int, task_dim: int, hidden: int):
        super().__init__()
        self.f_a = Embedding(robot_dim, hidden)
        self.f_t = Embedding(task_dim, hidden)
        self.scale = 1.0 / math.sqrt(hidden)

    def forward(
        self, robots: torch.Tensor, tasks: torch.Tensor, robot_mask: torch.Tensor, task_mask: torch.Tensor
    ) -> torch.Tensor:
        """Masked logits ``[B, N, M]`` (``NEG`` at non-allocable robots and padding)."""
        score = torch.einsum("bnd,bmd->bnm", self.f_t(tasks), self.f_a(robots)) * self.scale
        return masked_logits(score, allocation_mask(robot_mask, task_mask))


class AllocationCritic(nn.Module):
    """Q(T_j, A_i) = (E_i^o)ᵀ E_j^p from its own embeddings (eq. 8)."""

    def __init__(self, robot_dim: int, task_dim: int, hidden: int):
        super().__init__()
        self.f_o = Embedding(robot_dim, hidden)
        self.f_p = Embedding(task_dim, hidden)
        self.scale = 1.0 / math.sqrt(hidden)

    def forward(self, robots: torch.Tensor, tasks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(Q [B, N, M], task embeddings E^p [B, N, d])``.

        Eq. 8 is a plain dot product; the 1/√d factor (as in eq. 6) only rescales the
        initial values and keeps early targets and predictions on the same order."""
        q, e_p, _ = self.embed(robots, tasks)
        return q, e_p

    def embed(self, robots: torch.Tensor, tasks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(Q [B, N, M], E^p [B, N, d], robot embeddings E^o [B, M, d])``."""
        e_p, e_o = self.f_p(tasks), self.f_o(robots)
        return torch.einsum("bnd,bmd->bnm", e_p, e_o) * self.scale, e_p, e_o


def robot_context(
    e_p: torch.Tensor, e_o: torch.Tensor, *, action: torch.Tensor | None = None, probs: torch.Tensor | None = None
) -> torch.Tensor:
    """SATM tokens that carry the robot each task went to (``mixer_robot_tokens``): the task's
    embedding plus its robot's, ``E^p_j + E^o_{k_j}`` for the taken ``action [B, N]``, or the
    π-expected robot ``E^p_j + Σ_i π(i|j) E^o_i`` for ``probs [B, N, M]``."""
    if action is not None:
        return e_p + torch.gather(e_o, 1, action.unsqueeze(-1).expand(-1, -1, e_o.shape[-1]))
    assert probs is not None
    return e_p + torch.einsum("bnm,bmd->bnd", probs, e_o)


class SATM(nn.Module):
    """Self-Attention Task MIX: per-task values ``q [B, N]`` -> one value ``[B]``.

    Each task is a token built from its value and its task embedding (context); one
    self-attention layer (padding masked) lets tasks see each other, and the tokens produce
    a non-negative weight w_j and a bias b_j: SATM = Σ_j (w_j · q_j + b_j) over real tasks.
    The weights are generated per task, so any N works, and the result does not depend on
    task order. Weights come from the context alone (not from q), so, as in QMIX, SATM is
    monotone in every q_j and the actor's ascent on it raises each task's expected Q.
    """

    def __init__(self, hidden: int, heads: int = 4):
        super().__init__()
        self.ctx = Embedding(hidden, hidden)
        self.attn = nn.MultiheadAttention(hidden, heads, batch_first=True)
        self.weight = nn.Linear(hidden, 1)
        self.bias = nn.Sequential(nn.Linear(hidden, hidden), nn.GELU(), nn.Linear(hidden, 1))

    def weights(self, context: torch.Tensor, task_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The per-task weight ``w [B, N]`` (>= 0) and bias ``b [B, N]``, from the context alone."""
        x = self.ctx(context)
        # a row with no real task would make attention NaN; it contributes 0 below anyway
        pad = torch.where(task_mask.any(-1, keepdim=True), ~task_mask, torch.zeros_like(task_mask))
        h, _ = self.attn(x, x, x, key_padding_mask=pad, need_weights=False)
        h = h + x
        return nn.functional.softplus(self.weight(h)).squeeze(-1), self.bias(h).squeeze(-1)

    @staticmethod
    def mix(q: torch.Tensor, w: torch.Tensor, b: torch.Tensor, task_mask: torch.Tensor) -> torch.Tensor:
        """Σ_j (w_j · q_j + b_j) over real tasks ``[B]``."""
        return (w * q + b).masked_fill(~task_mask, 0.0).sum(-1)

    def forward(self, q: torch.Tensor, context: torch.Tensor, task_mask: torch.Tensor) -> torch.Tensor:
        """``q [B, N]``, ``context [B, N, d]``, ``task_mask [B, N]`` -> ``[B]``."""
        w, b = self.weights(context, task_mask)
        return self.mix(q, w, b, task_mask)


def greedy_decode(probs: torch.Tensor, demand: torch.Tensor, capacity: torch.Tensor) -> torch.Tensor:
    """Deterministic assignment ``[n]`` from π ``probs [n, M]`` for one decision.

    A per-task argmax sends every task of a kind to the same robot (eq. 7 scores tasks
    independently), overfilling it while others idle. So tasks are taken in decreasing order
    of their top probability and each goes to its most probable robot whose pool still has
    room for it (``demand [n, K]`` against ``capacity [M, K]``, same units); a task that fits
    no pool goes to its argmax robot (Individual Selection will leave it out). Robots with
    probability 0 (masked) are never chosen."""
    p = probs.detach().numpy().astype(np.float64)
    dem = demand.detach().numpy().astype(np.float64)
    cap = capacity.detach().numpy().astype(np.float64) + 1e-6
    load = np.zeros_like(cap)
    out = p.argmax(-1)
    ranked = np.argsort(-p, axis=-1, kind="stable")
    for j in np.argsort(-p.max(-1), kind="stable"):
        for i in ranked[j]:
            if p[j, i] <= 0:
                break
            if (load[i] + dem[j] <= cap[i]).all():
                out[j] = i
                load[i] += dem[j]
                break
    return torch.as_tensor(out)


#: How the Global layer turns π into an assignment (``global_decode`` in the training config,
#: ``decode`` in the solver params): "argmax" — the paper's decode: training samples k ~ π per
#: task (§4.1), greedy inference takes argmax_i π(i | j) per task and best-of-N sampling draws
#: from π; "sample" — training as "argmax", and greedy inference also draws one k ~ π per task
#: (the stochastic policy exactly as trained, seeded); "pack" — capacity-aware packing (this
#: implementation's variant): :func:`greedy_decode` at greedy inference, :func:`pack_sample`
#: (the same packing, each task's robot drawn from π among the robots it still fits) in
#: training and best-of-N sampling.
DECODES = ("argmax", "sample", "pack")


def pack_sample(
    probs: torch.Tensor, demand: torch.Tensor, capacity: torch.Tensor, generator: torch.Generator | None = None
) -> torch.Tensor:
    """The stochastic form of :func:`greedy_decode`: tasks in the same order (decreasing top
    probability), each drawn from π restricted to the robots whose pool still has room for it
    (renormalised; from all of π when it fits none). ``probs [n, M]`` -> ``[n]``; the uniform
    draws come from ``generator`` (``n`` of them, so the stream advances alike every call)."""
    p = probs.detach().numpy().astype(np.float64)
    dem = demand.detach().numpy().astype(np.float64)
    cap = capacity.detach().numpy().astype(np.float64) + 1e-6
    u = torch.rand(len(p), generator=generator, dtype=torch.float64).numpy()
    load = np.zeros_like(cap)
    out = np.zeros(len(p), dtype=np.int64)
    for j in np.argsort(-p.max(-1, initial=0.0), kind="stable"):
        room = (load + dem[j] <= cap).all(-1) & (p[j] > 0)
        w = np.where(room, p[j], 0.0) if room.any() else p[j]
        c = np.cumsum(w)
        i = int(min(np.searchsorted(c, u[j] * c[-1], side="right"), len(c) - 1))
        while w[i] <= 0 and i > 0:  # never a zero-weight robot (rounding at the top end)
            i -= 1
        out[j] = i
        if room[i]:
            load[i] += dem[j]
    return torch.as_tensor(out)


def decode(
    probs: torch.Tensor,
    mode: str,
    *,
    demand: torch.Tensor,
    capacity: torch.Tensor,
    sample: bool,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """One assignment ``[n]`` from π ``probs [n, M]`` (one decision) under ``mode`` (one of
    :data:`DECODES`). ``sample`` False is the greedy-inference decode, True a draw (training,
    best-of-N candidates); ``demand [n, K]`` and ``capacity [M, K]`` are read by "pack" only."""
    if mode not in DECODES:
        raise ValueError(f"global decode must be one of {DECODES}, got {mode!r}")
    if mode == "pack":
        return pack_sample(probs, demand, capacity, generator) if sample else greedy_decode(probs, demand, capacity)
    if mode == "argmax" and not sample:
        return probs.argmax(-1)
    return torch.multinomial(probs, 1, generator=generator).squeeze(-1)
