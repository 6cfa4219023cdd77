"""Individual Selection layer (paper §4.2, eq. 11–12): each robot picks tasks one at a time
from its candidate pool, its state updated after every pick (A^{t+1} = A^t − demand).

State of one selecting robot (a :class:`SelectionState`, batched over ``B`` robots):
``remaining [B, K]`` (normalised like :mod:`learned.three_layer.features`), ``cost [B]`` (normalised
activation cost), ``active [B]`` (already paid c_i: deployed, or has picked a task),
``pool [B, P, Ft]`` (task features of its pool, padded), ``available [B, P]`` (still in the
pool and not padding). Actions are ``0..P-1`` (a pool slot) and ``P`` = stop.
The robot stops when nothing left fits, the pool is empty, or it chooses "stop" (an
extension the paper leaves open: without it a robot would have to take a pool whose
rewards do not cover c_i). Reward (eq. 12): r_j per pick, minus c_i at the first pick.

Distance-aware variant (``selection_distance`` in the training config; NOT the paper, whose
eq. 12 has no distance term): the state also holds the robot's current position
``position [B, 2]`` (its start, then its last pick; map-normalised) and the weight
``dist_weight [B]`` (distance cost × map size / value scale), the pool carries each task's
map-normalised position in two extra columns, the task keys see the leg from the current
position (length and cost) instead of those coordinates, and each pick is charged its leg's
distance cost. The Sequence layer still orders the selected set afterwards.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import nn

from learned.kit.nets import Embedding, masked_logits

FIT_TOL = 1e-6


class SelectionState(NamedTuple):
    remaining: torch.Tensor  # [B, K]
    cost: torch.Tensor  # [B]
    active: torch.Tensor  # [B] bool
    pool: torch.Tensor  # [B, P, Ft]: demand [K], reward (+ x, y in the distance-aware variant)
    available: torch.Tensor  # [B, P] bool
    position: torch.Tensor | None = None  # [B, 2] current position (distance-aware variant)
    dist_weight: torch.Tensor | None = None  # [B] distance cost per map unit / value scale


def key_dim(k: int, distance: bool) -> int:
    """Input width of the task keys: demand [K], reward (+ leg length, leg cost)."""
    return k + 1 + (2 if distance else 0)


def legs(s: SelectionState) -> torch.Tensor:
    """``[B, P]`` map-normalised distance from each robot's current position to its pool tasks."""
    k = s.remaining.shape[-1]
    return torch.linalg.vector_norm(s.pool[..., k + 1 : k + 3] - s.position[:, None, :], dim=-1)


def key_inputs(s: SelectionState) -> torch.Tensor:
    """``[B, P, key_dim]``: the pool's attributes, plus (distance-aware) the leg from the
    current position and its cost (relative features, so they change after every pick)."""
    k = s.remaining.shape[-1]
    if s.position is None:
        return s.pool[..., : k + 1]
    leg = legs(s)
    return torch.cat([s.pool[..., : k + 1], leg.unsqueeze(-1), (leg * s.dist_weight[:, None]).unsqueeze(-1)], -1)


def state_vector(s: SelectionState) -> torch.Tensor:
    """Robot state A_i^t as a feature vector ``[B, K + 2]`` (same layout as robot features)."""
    act = s.active.float()
    return torch.cat([s.remaining, (s.cost * (1.0 - act)).unsqueeze(-1), act.unsqueeze(-1)], -1)


def fitting(s: SelectionState) -> torch.Tensor:
    """``[B, P]``: pool tasks still available whose demand fits the remaining resources."""
    k = s.remaining.shape[-1]
    return s.available & (s.pool[..., :k] <= s.remaining[:, None, :] + FIT_TOL).all(-1)


def selection_mask(s: SelectionState, allow_stop: bool) -> torch.Tensor:
    """``[B, P + 1]`` valid actions; stop is valid when allowed or when nothing fits."""
    fit = fitting(s)
    stop = ~fit.any(-1) if not allow_stop else torch.ones_like(fit[:, 0])
    return torch.cat([fit, stop.unsqueeze(-1)], -1)


def step(s: SelectionState, action: torch.Tensor) -> tuple[SelectionState, torch.Tensor, torch.Tensor]:
    """Apply ``action [B]`` -> ``(next state, reward [B], done [B])``; a pure function.

    Reward is eq. 12 in normalised units: the picked task's reward, minus the activation
    cost at the robot's first pick (distance-aware variant: minus the leg's distance cost
    too, and the robot moves to the picked task); stop earns 0 and ends the selection."""
    b, p = s.available.shape
    k = s.remaining.shape[-1]
    pick = action < p
    slot = action.clamp(max=p - 1)
    rows = torch.arange(b)
    task = s.pool[rows, slot]  # [B, Ft]
    pickf = pick.float()
    reward = pickf * (task[:, k] - s.cost * (1.0 - s.active.float()))
    position = s.position
    if position is not None:
        reward = reward - pickf * s.dist_weight * legs(s)[rows, slot]
        position = torch.where(pick[:, None], task[:, k + 1 : k + 3], position)
    available = s.available.clone()
    available[rows[pick], slot[pick]] = False
    nxt = SelectionState(
        remaining=s.remaining - pickf[:, None] * task[:, :k],
        cost=s.cost,
        active=s.active | pick,
        pool=s.pool,
        available=available,
        position=position,
        dist_weight=s.dist_weight,
    )
    done = ~pick | ~fitting(nxt).any(-1)
    return nxt, reward, done


class SelectionActor(nn.Module):
    """π(T^t | e_i^t) = softmax_j(g_jᵀ e_i^t / √d) (eq. 11) plus a learned stop key."""

    def __init__(self, state_dim: int, task_dim: int, hidden: int):
        super().__init__()
        self.f_e = Embedding(state_dim, hidden)
        self.f_g = Embedding(task_dim, hidden)
        self.stop = nn.Parameter(torch.zeros(hidden))
        self.scale = 1.0 / math.sqrt(hidden)

    def task_keys(self, s: SelectionState) -> torch.Tensor:
        """``g [B, P + 1, d]`` (pool keys then the stop key). Attribute keys do not change
        during a rollout and are computed once; distance-aware keys after every pick."""
        g = self.f_g(key_inputs(s))
        return torch.cat([g, self.stop.expand(g.shape[0], 1, -1)], 1)

    def logits(self, s: SelectionState, keys: torch.Tensor | None, allow_stop: bool) -> torch.Tensor:
        """Masked logits ``[B, P + 1]`` (``keys`` None: computed from ``s``)."""
        if keys is None:
            keys = self.task_keys(s)
        e = self.f_e(state_vector(s))
        score = torch.einsum("bpd,bd->bp", keys, e) * self.scale
        return masked_logits(score, selection_mask(s, allow_stop))

    def forward(self, s: SelectionState, allow_stop: bool) -> torch.Tensor:
        return self.logits(s, None, allow_stop)


class SelectionCritic(nn.Module):
    """Q(s, a) ``[B, P + 1]`` from its own embeddings. The robot embedding is combined with
    the mean embedding of the still-fitting pool tasks: what is left to pick changes the
    value of picking now, which eq. 11's dot product alone could not express."""

    def __init__(self, state_dim: int, task_dim: int, hidden: int):
        super().__init__()
        self.f_e = Embedding(state_dim, hidden)
        self.f_g = Embedding(task_dim, hidden)
        self.mix = Embedding(2 * hidden + 1, hidden)
        self.stop = nn.Linear(hidden, 1)
        self.scale = 1.0 / math.sqrt(hidden)

    def forward(self, s: SelectionState) -> torch.Tensor:
        g = self.f_g(key_inputs(s))  # [B, P, d]
        fit = fitting(s).float()
        count = fit.sum(-1, keepdim=True)
        pooled = (g * fit.unsqueeze(-1)).sum(1) / count.clamp(min=1.0)
        u = self.mix(torch.cat([self.f_e(state_vector(s)), pooled, count / 10.0], -1))
        q = torch.einsum("bpd,bd->bp", g, u) * self.scale
        return torch.cat([q, self.stop(u)], -1)


def run_selection(
    actor: SelectionActor,
    s: SelectionState,
    *,
    greedy: bool,
    allow_stop: bool,
    generator: torch.Generator | None = None,
    record: bool = False,
) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor] | None]:
    """Run every robot's selection to the end (robots are independent: pools are disjoint),
    all rows of ``s`` in one batch per step.

    Returns ``actions [T, B]`` (pool slot, ``P`` = stop), ``running [T, B]`` (the row was
    still selecting at step t; finished rows hold ``P``) and, if ``record``, the transitions
    as tensors: one row per (step, running robot), step-major then robot order, with ``row``
    (the batch row), the state fields, ``action`` (−1 = stop), ``reward``, the next state and
    ``done`` (the pool itself is ``s.pool[row]``)."""
    b, p = s.available.shape
    actions, runs = [], []
    parts: list[dict[str, torch.Tensor]] = []
    running = fitting(s).any(-1)
    spatial = s.position is not None
    keys = None if spatial else actor.task_keys(s)
    while bool(running.any()):
        logits = actor.logits(s, keys, allow_stop)
        if greedy:
            action = logits.argmax(-1)
        else:
            action = torch.multinomial(torch.softmax(logits, -1), 1, generator=generator).squeeze(-1)
        action = torch.where(running, action, torch.full_like(action, p))  # finished rows: stop
        nxt, reward, done = step(s, action)
        actions.append(action)
        runs.append(running)
        if record:
            rows = torch.nonzero(running).flatten()
            a = action[rows]
            part = {
                "row": rows,
                "remaining": s.remaining[rows],
                "cost": s.cost[rows],
                "active": s.active[rows],
                "available": s.available[rows],
                "action": torch.where(a < p, a, torch.full_like(a, -1)),
                "reward": reward[rows],
                "next_remaining": nxt.remaining[rows],
                "next_active": nxt.active[rows],
                "next_available": nxt.available[rows],
                "done": done[rows].float(),
            }
            if spatial:
                part.update(
                    position=s.position[rows], next_position=nxt.position[rows], dist_weight=s.dist_weight[rows]
                )
            parts.append(part)
        running = running & ~done
        s = nxt
    act_t = torch.stack(actions) if actions else torch.zeros(0, b, dtype=torch.long)
    run_t = torch.stack(runs) if runs else torch.zeros(0, b, dtype=torch.bool)
    trans = None
    if record:
        trans = {k: torch.cat([q[k] for q in parts]) for k in parts[0]} if parts else {}
    return act_t, run_t, trans


def picks_of(actions: torch.Tensor, running: torch.Tensor, p: int) -> list[list[int]]:
    """Picked pool slots per batch row, in pick order, from :func:`run_selection`'s output."""
    out: list[list[int]] = [[] for _ in range(running.shape[1])]
    picked = running & (actions < p)
    for i, t in torch.nonzero(picked.T).tolist():  # row-major: each row's picks in step order
        out[i].append(int(actions[t, i]))
    return out


def rollout(
    actor: SelectionActor,
    s: SelectionState,
    *,
    greedy: bool,
    allow_stop: bool,
    generator: torch.Generator | None = None,
    record: bool = False,
) -> tuple[list[list[int]], list[dict[str, torch.Tensor]]]:
    """:func:`run_selection` as lists: the picked pool slots per robot in pick order, and (if
    ``record``) one transition dict per step of every still-selecting robot (with its pool)."""
    p = s.available.shape[1]
    actions, running, trans = run_selection(
        actor, s, greedy=greedy, allow_stop=allow_stop, generator=generator, record=record
    )
    transitions: list[dict[str, torch.Tensor]] = []
    if trans:
        rows = trans.pop("row")
        trans["pool"] = s.pool[rows]
        transitions = [{k: v[r] for k, v in trans.items()} for r in range(len(rows))]
    return picks_of(actions, running, p), transitions
