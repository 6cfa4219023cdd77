"""Training diagnostics every SAC-style method logs (issue 21): how far its allocation policy
is from uniform, and how much of its target its critic explains.

- :func:`policy_stats` — per decision row, over its real task decisions with at least two
  valid actions: the sum of H(π) / log(#valid actions) (1 for a uniform policy, 0 for a
  deterministic one) and of the largest probability (top-π; 1 / #valid for a uniform policy),
  and their count, so that a caller can average over the decisions of an episode;
- :func:`explained_variance` — the critic's R² on a batch: 1 − Var(target − Q) / Var(target)
  (1: exact, 0: no better than the batch mean; None when the targets do not vary).

The metrics columns (:data:`COLUMNS`) are the means of these over an episode's decisions
(entropy, top-π) and over a training step's gradient steps (R²).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import torch

ENTROPY, TOP, R2 = "charts/global_entropy_ratio", "charts/global_top_pi", "charts/critic_r2"
#: metrics.csv columns of the diagnostics
COLUMNS = (ENTROPY, TOP, R2)


@torch.no_grad()
def policy_stats(
    probs: torch.Tensor, valid: torch.Tensor, real: torch.Tensor | None = None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(Σ entropy / log #valid, Σ top-π, count)`` per row of ``probs [B, N, A]`` (``valid
    [B, N, A]``: the actions a decision may take; ``real [B, N]``: the decisions that count,
    all by default) over its decisions with at least two valid actions."""
    n_valid = valid.sum(-1)
    use = n_valid >= 2
    if real is not None:
        use = use & real
    p = probs.masked_fill(~valid, 0.0)
    h = -(p * torch.log(p.clamp_min(1e-30))).sum(-1)
    ratio = h / torch.log(n_valid.clamp_min(2).to(p.dtype))
    top = p.max(-1).values
    w = use.to(p.dtype)
    return (ratio * w).sum(-1), (top * w).sum(-1), use.sum(-1)


def episode_means(ratio: float, top: float, count: int) -> dict[str, float]:
    """The two policy columns of an episode from its sums (none when it took no such decision)."""
    return {ENTROPY: ratio / count, TOP: top / count} if count else {}


@torch.no_grad()
def explained_variance(target: torch.Tensor, pred: torch.Tensor) -> float | None:
    """1 − Var(target − pred) / Var(target) over a batch; None when the targets do not vary."""
    t, q = target.detach().double().reshape(-1), pred.detach().double().reshape(-1)
    var = float(t.var(unbiased=False)) if t.numel() > 1 else 0.0
    if not var > 1e-12:
        return None
    return 1.0 - float((t - q).var(unbiased=False)) / var


def summary(rows: Sequence[Mapping[str, Any]], window: int = 50) -> str:
    """``, global entropy/log M 0.97, top-π 0.15, critic R² 0.14 (last 50 episodes)``: the means
    of the diagnostics over the last ``window`` rows that have them ('' when none has)."""
    parts = []
    for key, label in ((ENTROPY, "global entropy/log M"), (TOP, "top-π"), (R2, "critic R²")):
        vals = [float(r[key]) for r in rows[-window:] if r.get(key) not in ("", None)]
        vals = [v for v in vals if math.isfinite(v)]
        if vals:
            parts.append(f"{label} {sum(vals) / len(vals):.2f}")
    return f", {', '.join(parts)} (last {min(window, len(rows))} episodes)" if parts else ""
