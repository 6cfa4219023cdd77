"""Batched rollouts in torch: B instances × N rollouts each, sampled or greedy, on the step
machinery of :mod:`learned.nco.construct` (which says what a move is and how eq. 4 accrues).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from learned.nco.construct import FIT_TOL, Batch, Construction, make_batch
from learned.nco.model import NcoModel

__all__ = ["FIT_TOL", "Batch", "Rollouts", "make_batch", "rollout"]


@dataclass
class Rollouts:
    value: torch.Tensor  # [B, N] eq. 4 / V
    logp: torch.Tensor  # [B, N] summed log-probabilities of the moves taken
    robot: torch.Tensor  # [steps, B, N] robot of each move (-1: no move)
    task: torch.Tensor  # [steps, B, N] task of each move (n: end, -1: no move)

    n: int = 0  # task count (the end move's index)

    def routes(self, b: int, i: int, m: int) -> list[list[int]]:
        """Index routes of rollout ``i`` of instance ``b``."""
        out: list[list[int]] = [[] for _ in range(m)]
        for r, j in zip(self.robot[:, b, i].tolist(), self.task[:, b, i].tolist()):
            if r >= 0 and 0 <= j < self.n:
                out[r].append(j)
        return out


def rollout(
    model: NcoModel,
    batch: Batch,
    n_rollouts: int,
    *,
    greedy: bool = False,
    distinct_first: bool = True,
    generator: torch.Generator | None = None,
) -> Rollouts:
    """Construct ``n_rollouts`` plans per instance. Moves are sampled from the policy
    (``greedy``: argmax); with ``distinct_first`` the N first moves of an instance are distinct
    (POMO's multi-start: sampled without replacement by Gumbel top-k, or the top N when greedy).
    """
    bsz, n, m = batch.sizes
    N = n_rollouts
    c = Construction(model, batch, N)
    logp = torch.zeros(bsz * N, device=batch.task.device)
    moves_r, moves_j = [], []
    for step in range(n + m + 1):
        if c.update():
            break
        flat = c.logits()
        lp_all = torch.log_softmax(flat, dim=-1)
        if step == 0 and distinct_first and N > 1:
            a = _distinct_first(flat.view(bsz, N, -1)[:, 0], N, greedy, generator).reshape(bsz * N)
        elif greedy:
            a = flat.argmax(-1)
        else:
            a = torch.multinomial(lp_all.exp(), 1, generator=generator)[:, 0]
        lp = lp_all[c.rows, a]
        logp = logp + torch.where(c.done, torch.zeros((), device=lp.device), lp)
        r, j = c.apply(a)
        moves_r.append(r)
        moves_j.append(j)
    value = c.finish()
    steps = len(moves_r)
    dev = batch.task.device
    robot = torch.stack(moves_r).view(steps, bsz, N) if steps else torch.empty(0, bsz, N, dtype=torch.long, device=dev)
    task = torch.stack(moves_j).view(steps, bsz, N) if steps else torch.empty(0, bsz, N, dtype=torch.long, device=dev)
    return Rollouts(value=value.view(bsz, N), logp=logp.view(bsz, N), robot=robot.cpu(), task=task.cpu(), n=n)


def _distinct_first(logits: torch.Tensor, N: int, greedy: bool, generator: torch.Generator | None) -> torch.Tensor:
    """``[B, N]`` distinct first moves per instance (repeats only when fewer than N are legal)."""
    score = logits
    if not greedy:
        u = torch.rand(logits.shape, generator=generator, device=logits.device).clamp_(1e-12, 1 - 1e-7)
        score = logits - torch.log(-torch.log(u))
    legal = torch.isfinite(logits).sum(-1)
    top = score.topk(min(N, logits.shape[-1]), dim=-1).indices
    idx = torch.arange(N, device=logits.device)[None, :] % legal.clamp(min=1)[:, None]
    return top.gather(1, idx.clamp(max=top.shape[1] - 1))
