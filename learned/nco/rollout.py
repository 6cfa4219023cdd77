"""Batched plan construction in torch: B instances of one size (n, m) × N rollouts each.

A move is (robot r, task j) or (robot r, end). A task is open to a robot while it is unserved
and its demand fits the robot's remaining capacity in every one of the K resources; a robot
with no open task is ended automatically; a rollout is done when every robot has ended.
The value accumulates eq. 4 in value units (divided by V): the task's reward, minus the leg's
distance cost, minus the activation cost at the robot's first task, and on closed routes the
legs back to the starts when the rollout is done. ``value · V`` equals the evaluator's
objective of the decoded plan (tests/learned/test_nco.py checks it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from learned.nco.features import Encoded
from learned.nco.model import NcoModel

#: capacity slack for float demands (the evaluator uses 1e-9 on raw values; features are
#: scaled to ~1, float32)
FIT_TOL = 1e-6


@dataclass
class Batch:
    task: torch.Tensor      # [B, n, TASK_DIM]
    robot: torch.Tensor     # [B, m, ROBOT_DIM]
    demand: torch.Tensor    # [B, n, K]
    capacity: torch.Tensor  # [B, m, K]
    reward: torch.Tensor    # [B, n]
    activation: torch.Tensor  # [B, m]
    legs: torch.Tensor      # [B, n + m, n] cost from node (task or robot start) to task
    leg_rt: torch.Tensor    # [B, m, n]
    closed: torch.Tensor    # [B] bool

    @property
    def sizes(self) -> tuple[int, int, int]:
        return self.task.shape[0], self.task.shape[1], self.robot.shape[1]


def make_batch(encoded: Sequence[Encoded]) -> Batch:
    t = lambda name: torch.from_numpy(__import__("numpy").stack([getattr(e, name) for e in encoded]))  # noqa: E731
    leg_rt, leg_tt = t("leg_rt"), t("leg_tt")
    return Batch(task=t("task"), robot=t("robot"), demand=t("demand"), capacity=t("capacity"),
                 reward=t("reward"), activation=t("activation"), legs=torch.cat([leg_tt, leg_rt], dim=1),
                 leg_rt=leg_rt, closed=torch.tensor([e.closed for e in encoded]))


@dataclass
class Rollouts:
    value: torch.Tensor     # [B, N] eq. 4 / V
    logp: torch.Tensor      # [B, N] summed log-probabilities of the moves taken
    robot: torch.Tensor     # [steps, B, N] robot of each move (-1: no move)
    task: torch.Tensor      # [steps, B, N] task of each move (n: end, -1: no move)

    n: int = 0              # task count (the end move's index)

    def routes(self, b: int, i: int, m: int) -> list[list[int]]:
        """Index routes of rollout ``i`` of instance ``b``."""
        out: list[list[int]] = [[] for _ in range(m)]
        for r, j in zip(self.robot[:, b, i].tolist(), self.task[:, b, i].tolist()):
            if r >= 0 and 0 <= j < self.n:
                out[r].append(j)
        return out


def rollout(model: NcoModel, batch: Batch, n_rollouts: int, *, greedy: bool = False,
            distinct_first: bool = True, generator: torch.Generator | None = None) -> Rollouts:
    """Construct ``n_rollouts`` plans per instance. Moves are sampled from the policy
    (``greedy``: argmax); with ``distinct_first`` the N first moves of an instance are distinct
    (POMO's multi-start: sampled without replacement by Gumbel top-k, or the top N when greedy).
    """
    bsz, n, m = batch.sizes
    N = n_rollouts
    R = bsz * N
    h_t, h_r = model.encoder(batch.task, batch.robot)
    lay = model.decoder.prepare(model.decoder.precompute(h_t, h_r))
    inst = torch.arange(bsz).repeat_interleave(N)
    demand, capacity = batch.demand[inst], batch.capacity[inst]
    reward, activation = batch.reward[inst], batch.activation[inst]
    legs, leg_rt, closed = batch.legs[inst], batch.leg_rt[inst], batch.closed[inst]

    served = torch.zeros(R, n, dtype=torch.bool)
    remaining = capacity.clone()
    cur = (torch.arange(m) + n).expand(R, m).clone()
    used = torch.zeros(R, m, dtype=torch.bool)
    ended = torch.zeros(R, m, dtype=torch.bool)
    value = torch.zeros(R)
    logp = torch.zeros(R)
    rows = torch.arange(R)
    moves_r, moves_j = [], []
    closed_f = closed.float()[:, None, None]

    for step in range(n + m + 1):
        fit = (demand[:, None, :, :] <= remaining[:, :, None, :] + FIT_TOL).all(-1)
        fit &= ~served[:, None, :] & ~ended[:, :, None]
        ended = ended | ~fit.any(-1)
        done = ended.all(-1)
        if bool(done.all()):
            break
        leg = legs.gather(1, cur[:, :, None].expand(-1, -1, n))                   # [R, m, n]
        at_task = cur < n
        ret_cur = torch.where(at_task, leg_rt.gather(2, cur.clamp(max=n - 1)[:, :, None])[..., 0],
                              torch.zeros(()))
        act = activation * (~used).float()
        terms = torch.stack([reward[:, None, :].expand(-1, m, -1), leg, act[:, :, None].expand(-1, -1, n),
                             closed_f * (leg_rt - ret_cur[:, :, None])], dim=-1)
        state = torch.cat([remaining, used.float()[:, :, None]], dim=-1)
        u = model.decoder.logits(lay, cur.view(bsz, N, m), state.view(bsz, N, m, -1), fit.view(bsz, N, m, n),
                                 terms.view(bsz, N, m, n, -1), (~ended).view(bsz, N, m))
        flat = u.reshape(R, m * (n + 1))
        flat = torch.where(done[:, None], torch.zeros_like(flat), flat)          # dummy row for done rollouts
        lp_all = torch.log_softmax(flat, dim=-1)
        if step == 0 and distinct_first and N > 1:
            a = _distinct_first(flat.view(bsz, N, -1)[:, 0], N, greedy, generator).reshape(R)
        elif greedy:
            a = flat.argmax(-1)
        else:
            a = torch.multinomial(lp_all.exp(), 1, generator=generator)[:, 0]
        lp = lp_all[rows, a]
        logp = logp + torch.where(done, torch.zeros(()), lp)
        r, j = a // (n + 1), a % (n + 1)
        live = ~done
        is_task = live & (j < n)
        is_end = live & (j == n)
        jj = j.clamp(max=n - 1)
        gain = reward[rows, jj] - leg[rows, r, jj] - act[rows, r]
        value = value + torch.where(is_task, gain, torch.zeros(()))
        upd = is_task
        served[rows[upd], jj[upd]] = True
        remaining[rows[upd], r[upd]] -= demand[rows[upd], jj[upd]]
        used[rows[upd], r[upd]] = True
        moved = upd[:, None] & (torch.arange(m)[None, :] == r[:, None])
        cur = torch.where(moved, jj[:, None], cur)  # out of place: gathers saved for backward
        ended[rows[is_end], r[is_end]] = True
        moves_r.append(torch.where(live, r, torch.full_like(r, -1)))
        moves_j.append(torch.where(live, j, torch.full_like(j, -1)))

    # closed routes: every used robot drives back from its last task to its start
    last = cur.clamp(max=n - 1)
    back = leg_rt.gather(2, last[:, :, None])[..., 0] * used.float()
    value = value - closed.float() * back.sum(-1)
    steps = len(moves_r)
    robot = torch.stack(moves_r).view(steps, bsz, N) if steps else torch.empty(0, bsz, N, dtype=torch.long)
    task = torch.stack(moves_j).view(steps, bsz, N) if steps else torch.empty(0, bsz, N, dtype=torch.long)
    return Rollouts(value=value.view(bsz, N), logp=logp.view(bsz, N), robot=robot, task=task, n=n)


def _distinct_first(logits: torch.Tensor, N: int, greedy: bool, generator: torch.Generator | None) -> torch.Tensor:
    """``[B, N]`` distinct first moves per instance (repeats only when fewer than N are legal)."""
    score = logits
    if not greedy:
        u = torch.rand(logits.shape, generator=generator).clamp_(1e-12, 1 - 1e-7)
        score = logits - torch.log(-torch.log(u))
    legal = torch.isfinite(logits).sum(-1)
    top = score.topk(min(N, logits.shape[-1]), dim=-1).indices
    idx = torch.arange(N)[None, :] % legal.clamp(min=1)[:, None]
    return top.gather(1, idx.clamp(max=top.shape[1] - 1))
