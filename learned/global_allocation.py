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

from learned.nets import Embedding, masked_logits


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

    def forward(self, robots: torch.Tensor, tasks: torch.Tensor, robot_mask: torch.Tensor,
                task_mask: torch.Tensor) -> torch.Tensor:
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
        e_p = self.f_p(tasks)
        q = torch.einsum("bnd,bmd->bnm", e_p, self.f_o(robots)) * self.scale
        return q, e_p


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

    def forward(self, q: torch.Tensor, context: torch.Tensor, task_mask: torch.Tensor) -> torch.Tensor:
        """``q [B, N]``, ``context [B, N, d]``, ``task_mask [B, N]`` -> ``[B]``."""
        x = self.ctx(context)
        # a row with no real task would make attention NaN; it contributes 0 below anyway
        pad = torch.where(task_mask.any(-1, keepdim=True), ~task_mask, torch.zeros_like(task_mask))
        h, _ = self.attn(x, x, x, key_padding_mask=pad, need_weights=False)
        h = h + x
        w = nn.functional.softplus(self.weight(h)).squeeze(-1)  # [B, N], >= 0
        b = self.bias(h).squeeze(-1)
        return (w * q + b).masked_fill(~task_mask, 0.0).sum(-1)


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
