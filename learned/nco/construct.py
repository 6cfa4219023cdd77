"""One plan construction in torch, step by step: B instances (padded to one size n, m) × N
rollouts each. Shared by sampled / greedy rollouts (:mod:`learned.nco.rollout`) and the
teacher-forced pass of behaviour cloning (:mod:`learned.nco.clone`).

A move is (robot r, task j) or (robot r, end). A task is open to a robot while it is unserved
and its demand fits the robot's remaining capacity in every one of the K resources; a robot
with no open task is ended automatically; a rollout is done when every robot has ended.
The value accumulates eq. 4 in value units (divided by V): the task's reward, minus the leg's
distance cost, minus the activation cost at the robot's first task, and on closed routes the
legs back to the starts when the rollout is done. ``value · V`` equals the evaluator's
objective of the decoded plan (tests/learned/test_nco.py checks it).

Padding: a padded task demands 2 (capacities are scaled to at most 1), a padded robot has
capacity -1, so neither ever takes part in a move; the fleet state counts real robots only.
The numpy inference decoder (:mod:`learned.nco.infer`) computes the same state and terms
(:func:`fleet_state`, :func:`move_terms` have numpy twins there; a test compares decisions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import torch

from learned.nco.features import Encoded
from learned.nco.model import NcoModel

#: capacity slack for float demands (the evaluator uses 1e-9 on raw values; features are
#: scaled to ~1, float32)
FIT_TOL = 1e-6
PAD_DEMAND, PAD_CAPACITY = 2.0, -1.0


@dataclass
class Batch:
    task: torch.Tensor  # [B, n, TASK_DIM]
    robot: torch.Tensor  # [B, m, ROBOT_DIM]
    demand: torch.Tensor  # [B, n, K]
    capacity: torch.Tensor  # [B, m, K]
    reward: torch.Tensor  # [B, n]
    activation: torch.Tensor  # [B, m]
    legs: torch.Tensor  # [B, n + m, n] cost from node (task or robot start) to task
    leg_rt: torch.Tensor  # [B, m, n]
    lens: torch.Tensor  # [B, n + m, n] length / S from node to task
    closed: torch.Tensor  # [B] bool
    real: torch.Tensor  # [B, n + m] bool: not padding
    m_real: torch.Tensor  # [B] robots that are not padding

    @property
    def sizes(self) -> tuple[int, int, int]:
        return self.task.shape[0], self.task.shape[1], self.robot.shape[1]

    def to(self, device: torch.device | str) -> Batch:
        return Batch(**{k: getattr(self, k).to(device) for k in self.__dataclass_fields__})


def _pad(a: np.ndarray, shape: tuple[int, ...], fill: float) -> np.ndarray:
    out = np.full(shape, fill, dtype=np.float32)
    out[tuple(slice(0, s) for s in a.shape)] = a
    return out


def make_batch(encoded: Sequence[Encoded]) -> Batch:
    """Stack ``encoded`` into one batch, padded to the largest n and m among them."""
    n = max(e.task.shape[0] for e in encoded)
    m = max(e.robot.shape[0] for e in encoded)
    k = encoded[0].demand.shape[1]

    def stack(name: str, shape: tuple[int, ...], fill: float = 0.0) -> torch.Tensor:
        return torch.from_numpy(np.stack([_pad(getattr(e, name), shape, fill) for e in encoded]))

    leg_rt, leg_tt = stack("leg_rt", (m, n)), stack("leg_tt", (n, n))
    len_rt, len_tt = stack("len_rt", (m, n)), stack("len_tt", (n, n))
    real = torch.from_numpy(
        np.stack([np.concatenate([np.arange(n) < e.task.shape[0], np.arange(m) < e.robot.shape[0]]) for e in encoded])
    )
    tdim, rdim = encoded[0].task.shape[1], encoded[0].robot.shape[1]
    return Batch(
        task=stack("task", (n, tdim)),
        robot=stack("robot", (m, rdim)),
        demand=stack("demand", (n, k), PAD_DEMAND),
        capacity=stack("capacity", (m, k), PAD_CAPACITY),
        reward=stack("reward", (n,)),
        activation=stack("activation", (m,)),
        legs=torch.cat([leg_tt, leg_rt], dim=1),
        leg_rt=leg_rt,
        lens=torch.cat([len_tt, len_rt], dim=1),
        closed=torch.tensor([e.closed for e in encoded]),
        real=real,
        m_real=torch.tensor([e.robot.shape[0] for e in encoded]),
    )


def fleet_state(remaining: torch.Tensor, used: torch.Tensor, ended: torch.Tensor, m_real: torch.Tensor) -> torch.Tensor:
    """``[R, m, STATE_DIM]``: own remaining capacity and deployed flag, the other live robots'
    mean and largest remaining capacity, and their share of the other real robots."""
    live = (~ended).to(remaining.dtype)[..., None]  # [R, m, 1]
    count = live.sum(1, keepdim=True) - live  # other live robots
    mean = ((remaining * live).sum(1, keepdim=True) - remaining * live) / count.clamp(min=1.0)
    big = torch.where(live > 0, remaining, torch.full_like(remaining, -1.0))
    if remaining.shape[1] > 1:
        top = big.topk(2, dim=1)
        first = top.values[:, :1].expand_as(big)
        other = torch.where(
            torch.arange(big.shape[1], device=big.device)[None, :, None] == top.indices[:, :1],
            top.values[:, 1:2].expand_as(big),
            first,
        )
    else:
        other = torch.full_like(big, -1.0)
    other = other.clamp(min=0.0)
    share = count / (m_real.to(remaining.dtype)[:, None, None] - 1.0).clamp(min=1.0)
    return torch.cat([remaining, used.to(remaining.dtype)[..., None], mean, other, share], dim=-1)


def move_terms(
    reward: torch.Tensor,
    leg: torch.Tensor,
    act: torch.Tensor,
    ret_change: torch.Tensor,
    length: torch.Tensor,
    fit: torch.Tensor,
    m_real: torch.Tensor,
) -> torch.Tensor:
    """``[R, m, n, N_TERMS]`` in :data:`learned.nco.model.TERMS` order. ``leg``, ``length``
    ``[R, m, n]`` from each robot's node, ``act [R, m]``, ``ret_change [R, m, n]``, ``fit [R, m, n]``."""
    m = fit.shape[1]
    fitf = fit.to(leg.dtype)
    others_fit = (fitf.sum(1, keepdim=True) - fitf) / (m_real.to(leg.dtype)[:, None, None] - 1.0).clamp(min=1.0)
    far = torch.where(fit, length, torch.full_like(length, float("inf")))
    if m > 1:
        low = far.topk(2, dim=1, largest=False)
        alt = torch.where(
            torch.arange(m, device=leg.device)[None, :, None] == low.indices[:, :1],
            low.values[:, 1:2].expand_as(far),
            low.values[:, :1].expand_as(far),
        )
    else:  # no other robot: as if none could take the task
        alt = torch.full_like(far, float("inf"))
    closer = torch.where(torch.isfinite(alt), alt - length, torch.ones_like(length)).clamp(-1.0, 1.0)
    return torch.stack(
        [
            reward[:, None, :].expand_as(leg),
            leg,
            act[:, :, None].expand_as(leg),
            ret_change,
            length,
            others_fit,
            closer,
        ],
        dim=-1,
    )


class Construction:
    """The state of ``N`` constructions per instance of ``batch``; :meth:`logits` scores the
    moves, :meth:`apply` takes one per rollout, :meth:`finish` adds the closed routes' returns."""

    def __init__(self, model: NcoModel, batch: Batch, n_rollouts: int):
        bsz, n, m = batch.sizes
        self.model, self.bsz, self.n, self.m, self.N = model, bsz, n, m, n_rollouts
        dev = batch.task.device
        R = bsz * n_rollouts
        h_t, h_r = model.encoder(batch.task, batch.robot, None if bool(batch.real.all()) else ~batch.real)
        self.lay = model.decoder.prepare(model.decoder.precompute(h_t, h_r, batch.real))
        inst = torch.arange(bsz, device=dev).repeat_interleave(n_rollouts)
        self.demand, self.capacity = batch.demand[inst], batch.capacity[inst]
        self.reward, self.activation = batch.reward[inst], batch.activation[inst]
        self.legs, self.leg_rt, self.lens = batch.legs[inst], batch.leg_rt[inst], batch.lens[inst]
        self.closed, self.m_real = batch.closed[inst], batch.m_real[inst]
        self.served = torch.zeros(R, n, dtype=torch.bool, device=dev)
        self.remaining = self.capacity.clone()
        self.cur = (torch.arange(m, device=dev) + n).expand(R, m).clone()
        self.used = torch.zeros(R, m, dtype=torch.bool, device=dev)
        self.ended = torch.zeros(R, m, dtype=torch.bool, device=dev)
        self.value = torch.zeros(R, device=dev)
        self.rows = torch.arange(R, device=dev)
        self.done = torch.zeros(R, dtype=torch.bool, device=dev)
        self.fit = torch.zeros(R, m, n, dtype=torch.bool, device=dev)

    def update(self) -> bool:
        """Recompute the open moves and end robots with none; True when every rollout is done."""
        fit = (self.demand[:, None, :, :] <= self.remaining[:, :, None, :] + FIT_TOL).all(-1)
        self.fit = fit & ~self.served[:, None, :] & ~self.ended[:, :, None]
        self.ended = self.ended | ~self.fit.any(-1)  # (their rows of fit are empty already)
        self.done = self.ended.all(-1)
        return bool(self.done.all())

    def logits(self) -> torch.Tensor:
        """``[R, m·(n+1)]`` logits of every move (-inf where illegal; zeros on done rollouts)."""
        n, m, N, bsz = self.n, self.m, self.N, self.bsz
        R = bsz * N
        cur = self.cur
        leg = self.legs.gather(1, cur[:, :, None].expand(-1, -1, n))  # [R, m, n]
        length = self.lens.gather(1, cur[:, :, None].expand(-1, -1, n))
        at_task = cur < n
        ret_cur = torch.where(
            at_task, self.leg_rt.gather(2, cur.clamp(max=n - 1)[:, :, None])[..., 0], torch.zeros((), device=cur.device)
        )
        self._leg = leg
        self._act = self.activation * (~self.used).float()
        ret_change = self.closed.float()[:, None, None] * (self.leg_rt - ret_cur[:, :, None])
        terms = move_terms(self.reward, leg, self._act, ret_change, length, self.fit, self.m_real)
        state = fleet_state(self.remaining, self.used, self.ended, self.m_real)
        u = self.model.decoder.logits(
            self.lay,
            cur.view(bsz, N, m),
            state.view(bsz, N, m, -1),
            self.fit.view(bsz, N, m, n),
            terms.view(bsz, N, m, n, -1),
            (~self.ended).view(bsz, N, m),
        )
        flat = u.reshape(R, m * (n + 1))
        return torch.where(self.done[:, None], torch.zeros_like(flat), flat)  # dummy row for done rollouts

    def apply(self, a: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Take flat move ``a [R]`` in every live rollout (call :meth:`logits` first); returns
        the move's robot and task (``-1`` for rollouts already done; task ``n`` = end)."""
        n, m = self.n, self.m
        rows = self.rows
        r, j = a // (n + 1), a % (n + 1)
        live = ~self.done
        is_task = live & (j < n)
        is_end = live & (j == n)
        jj = j.clamp(max=n - 1)
        gain = self.reward[rows, jj] - self._leg[rows, r, jj] - self._act[rows, r]
        self.value = self.value + torch.where(is_task, gain, torch.zeros((), device=a.device))
        upd = is_task
        self.served[rows[upd], jj[upd]] = True
        self.remaining[rows[upd], r[upd]] -= self.demand[rows[upd], jj[upd]]
        self.used[rows[upd], r[upd]] = True
        moved = upd[:, None] & (torch.arange(m, device=a.device)[None, :] == r[:, None])
        self.cur = torch.where(moved, jj[:, None], self.cur)  # out of place: gathers saved for backward
        self.ended[rows[is_end], r[is_end]] = True
        return torch.where(live, r, torch.full_like(r, -1)), torch.where(live, j, torch.full_like(j, -1))

    def finish(self) -> torch.Tensor:
        """``[R]`` eq. 4 / V of the finished plans (closed routes drive back to their starts)."""
        last = self.cur.clamp(max=self.n - 1)
        back = self.leg_rt.gather(2, last[:, :, None])[..., 0] * self.used.float()
        return self.value - self.closed.float() * back.sum(-1)
