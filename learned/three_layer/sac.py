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
- temperature (``target_entropy`` > 0): J(α) = α·(H(π) − H̄), H̄ = target × log M per task,
  minimised over log α (SAC's automatic α, Haarnoja et al. 2018b; discrete form).
Individual Selection: a per-robot MDP (one pick per step), ordinary discrete SAC with a
target critic: y = r + γ(1−done)·Σ_a π(a|s')(Q'(s', a) − α log π(a|s')).

The replay buffer and the soft update are the kit's (:mod:`learned.kit.replay`).
"""

from __future__ import annotations


import torch

from learned.three_layer.global_allocation import (
    SATM,
    AllocationActor,
    AllocationCritic,
    allocation_mask,
    robot_context,
)
from learned.three_layer.individual_selection import SelectionActor, SelectionCritic, SelectionState, selection_mask
from learned.kit.replay import Batch, TensorBuffer, collate, soft_update  # noqa: F401 (learned.three_layer.sac.*: old paths)
from learned.kit.nets import entropy


# --------------------------------------------------------------------------- replay
def global_soft_value(
    actor: AllocationActor,
    critic: AllocationCritic,
    mixer: SATM,
    robots,
    tasks,
    robot_mask,
    task_mask,
    alpha: float,
    robot_tokens: bool = False,
) -> torch.Tensor:
    """SATM(Σ_a π(a|s)·(Q(s, a) − α log π(a|s))) ``[B]`` (the soft state value); with
    ``robot_tokens`` SATM's tokens carry each task's most probable robot under π (a one-hot
    token, like the taken actions the mixer is trained on; :func:`robot_context`)."""
    logits = actor(robots, tasks, robot_mask, task_mask)
    logp = torch.log_softmax(logits, -1)
    q, ctx, e_o = critic.embed(robots, tasks)
    valid = allocation_mask(robot_mask, task_mask)
    p = logp.exp().masked_fill(~valid, 0.0)
    v = (p * (q - alpha * logp)).masked_fill(~valid, 0.0).sum(-1)
    if robot_tokens:
        ctx = robot_context(ctx, e_o, action=logits.argmax(-1))
    return mixer(v, ctx, task_mask)


def global_critic_loss(
    critic: AllocationCritic,
    mixer: SATM,
    batch: Batch,
    *,
    gamma: float = 0.98,
    alpha: float = 0.05,
    targets: tuple[AllocationActor, AllocationCritic, SATM] | None = None,
    diag: dict[str, float] | None = None,
    robot_tokens: bool = False,
) -> torch.Tensor:
    """Eq. 10. ``targets`` = (actor, target critic, target mixer) switches on "td" mode.
    ``diag`` (a dict) receives the critic's R² on the batch (:mod:`learned.kit.diagnostics`).
    ``robot_tokens``: SATM's tokens carry the robot each task went to (:func:`robot_context`)."""
    q, ctx, e_o = critic.embed(batch["robots"], batch["tasks"])
    q_k = q.gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)  # [B, N]
    if robot_tokens:
        ctx = robot_context(ctx, e_o, action=batch["action"])
    pred = mixer(q_k, ctx, batch["task_mask"])
    y = batch["reward"]
    if targets is not None:
        actor, t_critic, t_mixer = targets
        with torch.no_grad():
            v = global_soft_value(
                actor,
                t_critic,
                t_mixer,
                batch["next_robots"],
                batch["next_tasks"],
                batch["next_robot_mask"],
                batch["next_task_mask"],
                alpha,
                robot_tokens,
            )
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


def global_actor_loss(
    actor: AllocationActor,
    critic: AllocationCritic,
    mixer: SATM,
    batch: Batch,
    *,
    alpha: float,
    robot_tokens: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 9 -> (loss, mean entropy per task). Critic values are held fixed; gradients
    reach the actor through π (and SATM's input), never the critic's parameters. With
    ``robot_tokens`` SATM's weights see the robot each task went to in the replayed
    transition (the tokens the critic loss trains the mixer on)."""
    logits = actor(batch["robots"], batch["tasks"], batch["robot_mask"], batch["task_mask"])
    logp = torch.log_softmax(logits, -1)
    valid = allocation_mask(batch["robot_mask"], batch["task_mask"])
    with torch.no_grad():  # SATM's weights depend on the (fixed) context only: no gradient through them
        q, ctx, e_o = critic.embed(batch["robots"], batch["tasks"])
        if robot_tokens:
            ctx = robot_context(ctx, e_o, action=batch["action"])
        w, b = mixer.weights(ctx, batch["task_mask"])
    expected_q = (logp.exp() * q).masked_fill(~valid, 0.0).sum(-1)  # [B, N]
    h = entropy(logp, valid).masked_fill(~batch["task_mask"], 0.0)  # [B, N]
    loss = (-alpha * h.sum(-1) - mixer.mix(expected_q, w, b, batch["task_mask"])).mean()
    return loss, h.sum() / batch["task_mask"].sum().clamp(min=1)


# --------------------------------------------------------------- selection layer
def _states(batch: Batch) -> tuple[SelectionState, SelectionState]:
    w = batch.get("dist_weight")  # distance-aware variant only
    now = SelectionState(
        batch["remaining"], batch["cost"], batch["active"], batch["pool"], batch["available"], batch.get("position"), w
    )
    nxt = SelectionState(
        batch["next_remaining"],
        batch["cost"],
        batch["next_active"],
        batch["pool"],
        batch["next_available"],
        batch.get("next_position"),
        w,
    )
    return now, nxt


def _actions(batch: Batch) -> torch.Tensor:
    p = batch["available"].shape[1]
    a = batch["action"]
    return torch.where(a < 0, torch.full_like(a, p), a)  # -1 (stop) -> column P


def selection_critic_loss(
    critic: SelectionCritic,
    target: SelectionCritic,
    actor: SelectionActor,
    batch: Batch,
    *,
    gamma: float,
    alpha: float,
    allow_stop: bool,
) -> torch.Tensor:
    s, s2 = _states(batch)
    q = critic(s).gather(-1, _actions(batch).unsqueeze(-1)).squeeze(-1)
    with torch.no_grad():
        mask2 = selection_mask(s2, allow_stop)
        logp2 = torch.log_softmax(actor(s2, allow_stop), -1)
        v2 = (logp2.exp() * (target(s2) - alpha * logp2)).masked_fill(~mask2, 0.0).sum(-1)
        y = batch["reward"] + gamma * (1.0 - batch["done"]) * v2
    return 0.5 * ((q - y) ** 2).mean()


def selection_actor_loss(
    actor: SelectionActor, critic: SelectionCritic, batch: Batch, *, alpha: float, allow_stop: bool
) -> tuple[torch.Tensor, torch.Tensor]:
    s, _ = _states(batch)
    mask = selection_mask(s, allow_stop)
    logp = torch.log_softmax(actor(s, allow_stop), -1)
    with torch.no_grad():
        q = critic(s)
    p = logp.exp()
    loss = (p * (alpha * logp - q)).masked_fill(~mask, 0.0).sum(-1).mean()
    return loss, entropy(logp, mask).mean()


def temperature_loss(
    log_alpha: torch.Tensor, entropy_per_task: torch.Tensor, batch: Batch, target: float
) -> torch.Tensor:
    """J(α) = α·(H − H̄) with H the batch's mean per-task entropy of π (held fixed) and H̄ =
    ``target`` × the mean over real tasks of log M (M: the decision's allocable robots): α
    grows while π is below the target entropy and shrinks above it."""
    m = batch["robot_mask"].sum(-1).clamp(min=1).float()  # [B]
    n = batch["task_mask"].sum(-1).float()
    goal = target * (torch.log(m) * n).sum() / n.sum().clamp(min=1)
    return log_alpha.exp() * (entropy_per_task.detach() - goal)
