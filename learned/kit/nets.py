"""Shared network building blocks."""

from __future__ import annotations

import torch
from torch import nn


class Embedding(nn.Module):
    """Paper eq. 5: ``f(x) = W2 · LN(GELU(W1 · x + b1)) + b2``.

    ``x: [..., in_dim] -> [..., out_dim]``.
    """

    def __init__(self, in_dim: int, hidden: int, out_dim: int | None = None):
        super().__init__()
        self.lin1 = nn.Linear(in_dim, hidden)
        self.norm = nn.LayerNorm(hidden)
        self.lin2 = nn.Linear(hidden, out_dim or hidden)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.lin2(self.norm(nn.functional.gelu(self.lin1(x))))


#: Logit for impossible choices; finite so fully-masked padding rows stay NaN-free
#: (their probabilities are ignored through the row masks).
NEG = -1e9


def masked_logits(logits: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """``logits`` with ``NEG`` wherever ``mask`` is False (same shape)."""
    return logits.masked_fill(~mask, NEG)


def entropy(log_probs: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """``-Σ π log π`` over the last dim, counting only ``mask`` entries: ``[..., A] -> [...]``."""
    p = log_probs.exp()
    return -(p * log_probs).masked_fill(~mask, 0.0).sum(-1)
