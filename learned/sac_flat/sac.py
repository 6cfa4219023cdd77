"""Flat discrete SAC, the paper's §5.3 (3) baseline ``sac-flat``: "the same basic reinforcement
learning model as ours. The state vector integrates robot resources, positions, task
requirements, locations, availability, and remaining resources. The action space has
dimension M + 1, representing allocation to a specific robot or no allocation. Basic
parameters match our method."

Reading (this module's choices where the paper is silent):

- **State**: one fixed-length vector for a fixed maximum of ``m_max`` robots and ``n_max``
  tasks (config), padded with zero slots. Robot slot ``[K + 5]``: remaining resources / fleet
  max capacity ``[K]``, activation cost still to pay / value scale, deployed flag, position /
  map size ``[2]``, availability (1 = a real, allocable robot). Task slot ``[K + 4]``: demand /
  fleet max capacity ``[K]``, reward / value scale, position / map size ``[2]``, availability
  (1 = a real open task). The same normalisers as the three-layer features
  (:mod:`learned.three_layer.features` with positions on).
- **Actor**: an MLP on the whole vector (eq. 5's embedding as the trunk, GELU, a linear head)
  giving per task logits over ``M + 1`` actions: 0 = no allocation, ``i + 1`` = robot ``i``.
  Masks: padding tasks can only take 0; a robot slot is valid for a task iff the robot is real
  and the task alone fits its remaining resources (eq. 2); 0 is always valid.
- **Critic**: an MLP on the same vector gives ``Q [n_max, M + 1]``; the per-task values of the
  chosen actions are combined by the same SATM mixer as the three-layer Global layer
  (:class:`learned.three_layer.global_allocation.SATM`, its context an embedding of each task's slot),
  since the paper says "the same basic RL model". Losses are eq. 9–10 with the exact
  discrete-SAC expectation over π (:func:`critic_loss`, :func:`actor_loss`); "bandit"
  (y = r, static: one decision per episode) or "td" (y = r + γ·V'(s'), target critic and
  mixer with soft updates τ: dynamic rounds).
- **Plan (repair rule)**: each robot takes the tasks allocated to it in decreasing reward
  order (ties: task order) while they fit its remaining resources; the rest stay unallocated.
  Each robot's kept tasks are then ordered by a Sequence layer (config ``sequencer``; the
  configs use cheapest insertion + 2-opt, what the three-layer policy falls back to).
- **Reward**: eq. 13 in normalised units (Σ kept r_j − c_i over the robots that keep a task,
  divided by the value scale), as the three-layer ``paper-static``/``paper-dynamic``
  configs; ``global_reward = "eq4"`` subtracts the sequenced routes' distance cost too.

Inference (the ``sac-flat`` solver and policy) takes the argmax action per task.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import torch
from torch import nn

from mrta_opt.errors import InputError
from learned.three_layer.config import TrainConfig
from learned.three_layer.global_allocation import SATM
from learned.kit import checkpoint as kit_checkpoint
from learned.kit.nets import Embedding, entropy, masked_logits

Batch = dict[str, torch.Tensor]

FORMAT = "mrta-sac-flat/1"
NETWORKS = ("actor", "critic", "mixer", "critic_target", "mixer_target")
#: A kept task must fit by at least this margin (stricter than the evaluator's tolerance).
FIT_TOL = 1e-9
#: Largest ``hidden × max(state_dim, n_max × (m_max + 1))`` a config may ask for: the weights of
#: one trunk or head layer (2**26 floats = 256 MiB; actor, critic and target each hold two).
MAX_LAYER_WEIGHTS = 2**26


@dataclass(frozen=True)
class FlatConfig(TrainConfig):
    """The three-layer :class:`~learned.three_layer.config.TrainConfig` (same fields, same meanings, same
    Table 1 defaults; ``envs_per_step`` episodes acted together, ``reward_scale``) plus the
    flat state's maxima. Fields of the
    Individual Selection and the three-layer variants (``selection_*``, ``allow_stop``,
    ``use_position``, ``selection_distance``, ``global_layer``, ``global_decode``,
    ``n_samples``) are not used: the flat state always carries positions."""

    #: ``mrta train`` dispatches on this (entry point ``sac-flat`` of ``mrta_opt.trainers``).
    method: str = "sac-flat"
    #: The flat state's fixed maxima: instances (rounds) with more tasks / robots are refused.
    n_max: int = 50
    m_max: int = 10
    #: The flat configs score plans with cheapest insertion (training and inference alike).
    sequencer: str = "insertion"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.method != "sac-flat":
            raise InputError("method", f"expected 'sac-flat', got {self.method!r}")
        for name in ("n_max", "m_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InputError(name, f"expected an integer >= 1, got {v!r}")
        size = self.hidden * max(self.state_dim, self.n_max * (self.m_max + 1))
        if size > MAX_LAYER_WEIGHTS:
            raise InputError(
                "n_max",
                f"n_max = {self.n_max} tasks x m_max = {self.m_max} robots at hidden = "
                f"{self.hidden} needs {size:,} weights per layer (at most {MAX_LAYER_WEIGHTS:,})",
            )
        if self.n_tasks[1] > self.n_max or self.n_robots[1] > self.m_max:
            raise InputError(
                "n_max",
                f"training sizes n <= {self.n_tasks[1]}, m <= {self.n_robots[1]} exceed "
                f"n_max = {self.n_max}, m_max = {self.m_max}",
            )

    @property
    def robot_slot(self) -> int:
        return self.k + 5

    @property
    def task_slot(self) -> int:
        return self.k + 4

    @property
    def state_dim(self) -> int:
        return self.m_max * self.robot_slot + self.n_max * self.task_slot


# ------------------------------------------------------------------------- decisions
@dataclass(frozen=True)
class FlatDecision:
    """One allocation decision in raw units plus the normalised features (from
    :mod:`learned.three_layer.features` with positions): ``robot_feat [m, K + 4]``, ``task_feat
    [n, K + 3]``, ``remaining [m, K]``, ``demand [n, K]``, ``reward [n]``, ``start [m, 2]``,
    ``task_xy [n, 2]``; ``value_scale`` (what rewards are divided by), ``distance_cost``."""

    robot_feat: np.ndarray
    task_feat: np.ndarray
    remaining: np.ndarray
    demand: np.ndarray
    reward: np.ndarray
    start: np.ndarray
    task_xy: np.ndarray
    value_scale: float
    distance_cost: float
    rounding: str = "none"

    @property
    def m(self) -> int:
        return len(self.robot_feat)

    @property
    def n(self) -> int:
        return len(self.task_feat)


def instance_decision(inst) -> FlatDecision:
    """The decision of a static instance at t = 0."""
    from learned.three_layer.features import instance_features

    rf, tf, scale = instance_features(inst, True)
    return FlatDecision(
        rf,
        tf,
        np.asarray(inst.capacity, float),
        np.asarray(inst.demand, float),
        np.asarray(inst.reward, float),
        np.asarray(inst.robot_pos, float),
        np.asarray(inst.task_pos, float),
        scale.value,
        float(inst.distance_cost),
        inst.distance_rounding,
    )


def snapshot_decision(snap, robot_feat: np.ndarray, task_feat: np.ndarray, value_scale: float) -> FlatDecision:
    """The decision of one dynamic round, from the features the three-layer policy computes
    for it (:func:`learned.three_layer.policy.snapshot_features` with positions)."""
    k = len(snap.resources)
    return FlatDecision(
        robot_feat,
        task_feat,
        np.array([r.remaining for r in snap.robots], float).reshape(-1, k),
        np.array([t.demand for t in snap.tasks], float).reshape(-1, k),
        np.array([t.reward for t in snap.tasks], float),
        np.array([r.position for r in snap.robots], float).reshape(-1, 2),
        snap.task_positions(),
        float(value_scale),
        float(snap.distance_cost),
        snap.distance_rounding,
    )


def too_large(cfg: FlatConfig, n: int, m: int) -> str | None:
    """Why a decision of ``n`` tasks and ``m`` robots does not fit the flat state, or None."""
    if n > cfg.n_max or m > cfg.m_max:
        return (
            f"sac-flat's state holds at most n_max = {cfg.n_max} tasks and m_max = {cfg.m_max} robots "
            f"(checkpoint config); got n = {n}, m = {m}"
        )
    return None


def flat_state(cfg: FlatConfig, d: FlatDecision) -> tuple[torch.Tensor, torch.Tensor]:
    """``(state [state_dim], valid [n_max, m_max + 1])`` of one decision (must fit the maxima)."""
    reason = too_large(cfg, d.n, d.m)
    if reason is not None:
        raise InputError("instance", reason)
    if d.demand.shape[1] != cfg.k:
        raise InputError("instance", f"K = {d.demand.shape[1]} resources, the checkpoint expects {cfg.k}")
    robots = np.zeros((cfg.m_max, cfg.robot_slot), np.float32)
    tasks = np.zeros((cfg.n_max, cfg.task_slot), np.float32)
    robots[: d.m, :-1], robots[: d.m, -1] = d.robot_feat, 1.0
    tasks[: d.n, :-1], tasks[: d.n, -1] = d.task_feat, 1.0
    valid = np.zeros((cfg.n_max, cfg.m_max + 1), bool)
    valid[:, 0] = True
    if d.n and d.m:
        valid[: d.n, 1 : d.m + 1] = (d.demand[:, None, :] <= d.remaining[None, :, :] + FIT_TOL).all(-1)
    return torch.as_tensor(np.concatenate([robots.ravel(), tasks.ravel()])), torch.as_tensor(valid)


def repair(d: FlatDecision, action: Sequence[int]) -> list[list[int]]:
    """Per robot, the tasks it keeps: those allocated to it (``action[j] = i + 1``), in
    decreasing reward order (ties: task order), each kept while it still fits."""
    kept: list[list[int]] = [[] for _ in range(d.m)]
    load = np.zeros_like(d.remaining)
    order = sorted(range(d.n), key=lambda j: (-d.reward[j], j))
    for j in order:
        i = int(action[j]) - 1
        if 0 <= i < d.m and (load[i] + d.demand[j] <= d.remaining[i] + FIT_TOL).all():
            load[i] += d.demand[j]
            kept[i].append(j)
    return kept


def sequence(sequencer, d: FlatDecision, kept: list[list[int]]) -> list[list[int]]:
    """Each robot's kept tasks in the Sequence layer's order, from its start."""
    kw = {"rounding": d.rounding} if getattr(sequencer, "uses_rounding", False) else {}
    return [
        sel if len(sel) <= 1 else [sel[x] for x in sequencer.order(d.start[i], d.task_xy[sel], **kw)]
        for i, sel in enumerate(kept)
    ]


def path_length(d: FlatDecision, routes: list[list[int]]) -> float:
    """Summed open-path length of ``routes`` from the robots' starts (Euclidean, unrounded)."""
    total = 0.0
    for i, r in enumerate(routes):
        if r:
            pts = np.vstack([d.start[i][None], d.task_xy[r]])
            total += float(np.sqrt(((pts[1:] - pts[:-1]) ** 2).sum(-1)).sum())
    return total


def reward_of(cfg: FlatConfig, d: FlatDecision, routes: list[list[int]]) -> float:
    """Eq. 13 (or eq. 4) of one decision in the critic's units: divided by the value scale
    (``reward_scale = "max_reward"``) or raw (``"none"``)."""
    k = cfg.k
    r = float(sum(float(d.task_feat[sel, k].sum()) - float(d.robot_feat[i, k]) for i, sel in enumerate(routes) if sel))
    if cfg.global_reward == "eq4":
        r -= d.distance_cost * path_length(d, routes) / d.value_scale
    return r if cfg.reward_scale == "max_reward" else r * d.value_scale


# -------------------------------------------------------------------------- networks
class FlatActor(nn.Module):
    """``state [B, D]``, ``valid [B, N, M + 1]`` -> masked logits ``[B, N, M + 1]``."""

    def __init__(self, cfg: FlatConfig):
        super().__init__()
        self.n, self.a = cfg.n_max, cfg.m_max + 1
        self.trunk = Embedding(cfg.state_dim, cfg.hidden)
        self.head = nn.Linear(cfg.hidden, self.n * self.a)

    def forward(self, state: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        x = self.head(nn.functional.gelu(self.trunk(state))).view(-1, self.n, self.a)
        return masked_logits(x, valid)


class FlatCritic(nn.Module):
    """``state [B, D]`` -> ``(Q [B, N, M + 1], task context [B, N, d])`` for the SATM mixer."""

    def __init__(self, cfg: FlatConfig):
        super().__init__()
        self.n, self.a = cfg.n_max, cfg.m_max + 1
        self.task_start, self.task_slot = cfg.m_max * cfg.robot_slot, cfg.task_slot
        self.trunk = Embedding(cfg.state_dim, cfg.hidden)
        self.head = nn.Linear(cfg.hidden, self.n * self.a)
        self.context = Embedding(cfg.task_slot, cfg.hidden)

    def forward(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        q = self.head(nn.functional.gelu(self.trunk(state))).view(-1, self.n, self.a)
        return q, self.context(task_slots(state, self.task_start, self.task_slot))


def task_slots(state: torch.Tensor, start: int, width: int) -> torch.Tensor:
    """The task part of flat states ``[B, D]`` as ``[B, N, width]``."""
    return state[:, start:].reshape(state.shape[0], -1, width)


def task_mask(state: torch.Tensor, cfg: FlatConfig) -> torch.Tensor:
    """``[B, N]``: real task slots (their availability flag)."""
    return task_slots(state, cfg.m_max * cfg.robot_slot, cfg.task_slot)[..., -1] > 0.5


def build_networks(cfg: FlatConfig, seed: int | None = None) -> dict[str, nn.Module]:
    with torch.random.fork_rng():
        if seed is not None:
            torch.manual_seed(seed)
        nets: dict[str, nn.Module] = {"actor": FlatActor(cfg), "critic": FlatCritic(cfg), "mixer": SATM(cfg.hidden)}
    for name in ("critic", "mixer"):
        target = type(nets[name])(cfg) if name == "critic" else SATM(cfg.hidden)
        target.load_state_dict(nets[name].state_dict())
        nets[f"{name}_target"] = target.requires_grad_(False)
    return nets


# ---------------------------------------------------------------------------- losses
def soft_value(
    actor: FlatActor, critic: FlatCritic, mixer: SATM, state, valid, cfg: FlatConfig, alpha: float
) -> torch.Tensor:
    """SATM(Σ_a π(a|s)·(Q(s, a) − α log π(a|s))) ``[B]``."""
    logp = torch.log_softmax(actor(state, valid), -1)
    q, ctx = critic(state)
    v = (logp.exp() * (q - alpha * logp)).masked_fill(~valid, 0.0).sum(-1)
    return mixer(v, ctx, task_mask(state, cfg))


def critic_loss(
    nets: Mapping[str, nn.Module], batch: Batch, cfg: FlatConfig, diag: dict[str, float] | None = None
) -> torch.Tensor:
    """Eq. 10: ½·mean (y − SATM(Q(s, a)))²; "td" mode bootstraps from the target networks.
    ``diag`` (a dict) receives the critic's R² on the batch (:mod:`learned.kit.diagnostics`)."""
    q, ctx = nets["critic"](batch["state"])
    pred = nets["mixer"](q.gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1), ctx, task_mask(batch["state"], cfg))
    y = batch["reward"]
    if cfg.critic_mode == "td":
        with torch.no_grad():
            v = soft_value(
                nets["actor"],
                nets["critic_target"],
                nets["mixer_target"],
                batch["next_state"],
                batch["next_valid"],
                cfg,
                cfg.alpha,
            )
            y = y + cfg.gamma * (1.0 - batch["done"]) * v
    if diag is not None:
        from learned.kit.diagnostics import R2, explained_variance

        r2 = explained_variance(y, pred)
        if r2 is not None:
            diag[R2] = r2
    return 0.5 * ((y - pred) ** 2).mean()


def actor_loss(nets: Mapping[str, nn.Module], batch: Batch, cfg: FlatConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 9 (SAC sign): mean(−α·Σ_j H(π_j) − SATM(Σ_a π·Q)) -> (loss, mean entropy per real task).
    The critic is held fixed; gradients reach the actor through π."""
    state, valid = batch["state"], batch["valid"]
    tm = task_mask(state, cfg)
    logp = torch.log_softmax(nets["actor"](state, valid), -1)
    with torch.no_grad():
        q, ctx = nets["critic"](state)
    expected = (logp.exp() * q).masked_fill(~valid, 0.0).sum(-1)
    h = entropy(logp, valid).masked_fill(~tm, 0.0)
    loss = (-cfg.alpha * h.sum(-1) - nets["mixer"](expected, ctx, tm)).mean()
    return loss, h.sum() / tm.sum().clamp(min=1)


# ------------------------------------------------------------------------ checkpoints
def save(path: str | Path, cfg: FlatConfig, nets: Mapping[str, nn.Module], episode: int) -> None:
    kit_checkpoint.save(
        path,
        {
            "format": FORMAT,
            "config": cfg.to_dict(),
            "episode": int(episode),
            "networks": {n: nets[n].state_dict() for n in NETWORKS},
        },
    )


def load(path: str | Path) -> tuple[FlatConfig, dict[str, nn.Module], int]:
    """``(config, networks, episode)``; a file that is not a sac-flat checkpoint, or whose
    tensors do not match its config, is one CheckpointError line."""
    data = kit_checkpoint.read(
        path, FORMAT, {"config": dict, "networks": dict, "episode": int}, what="a sac-flat checkpoint"
    )
    cfg = kit_checkpoint.parse_config(
        lambda: FlatConfig.from_dict(data["config"], source=f"{path}:config"), f"{path}:config"
    )
    nets = kit_checkpoint.load_networks(lambda: build_networks(cfg), data["networks"], NETWORKS, f"{path}:networks")
    return cfg, nets, int(data["episode"])


# -------------------------------------------------------------------------- inference
def round_decision(snap, scale=None) -> FlatDecision:
    """A dynamic round as a decision, features as the three-layer policy computes them:
    normalised by ``scale`` (the episode's, :func:`learned.three_layer.episodes.episode_scale`, with
    ``dynamic_scale = "episode"``) or, when None, by the round's own maxima."""
    from learned.three_layer.policy import snapshot_features, snapshot_scale

    rf, tf = snapshot_features(snap, True, scale)
    return snapshot_decision(snap, rf, tf, (scale or snapshot_scale(snap)).value)


@torch.no_grad()
def act(
    actor: FlatActor,
    states: torch.Tensor,
    valid: torch.Tensor,
    *,
    greedy: bool,
    generator: torch.Generator | None = None,
    stats: list | None = None,
) -> torch.Tensor:
    """Actions ``[B, N]`` for flat states ``[B, D]``: argmax per task, or sampled from π.
    ``stats`` (a list) receives :func:`learned.kit.diagnostics.policy_stats` of π per state."""
    logits = actor(states, valid)
    if stats is not None:
        from learned.kit.diagnostics import policy_stats

        stats.append(policy_stats(torch.softmax(logits, -1), valid))
    if greedy:
        return logits.argmax(-1)
    b, n, a = logits.shape
    probs = torch.softmax(logits, -1).view(b * n, a)
    return torch.multinomial(probs, 1, generator=generator).view(b, n)


class FlatPolicy:
    """The trained flat actor at inference: argmax action per task, the repair rule, then
    the Sequence layer. ``plan`` serves static instances (the ``sac-flat`` solver),
    ``allocate`` dynamic rounds (the ``sac-flat`` simulator policy)."""

    name = "sac-flat"

    def __init__(self, actor: FlatActor, cfg: FlatConfig, sequencer=None):
        from learned.three_layer.sequencing import training_sequencer

        self.actor = actor.eval()
        self.cfg = cfg
        self.k = cfg.k
        self.sequencer = sequencer if sequencer is not None else training_sequencer(cfg.sequencer)
        self.scale = None  # the episode's normalisers (dynamic_scale = "episode"), set at its first round

    def routes(self, d: FlatDecision) -> list[list[int]]:
        state, valid = flat_state(self.cfg, d)
        action = act(self.actor, state[None], valid[None], greedy=True)[0]
        return sequence(self.sequencer, d, repair(d, action.tolist()))

    def plan(self, inst) -> list[list[int]]:
        return self.routes(instance_decision(inst))

    def reset(self, seed: int) -> None:
        """A new episode: its normalisers are taken again at its first round."""
        self.scale = None

    def allocate(self, snapshot):
        """One dynamic round. A round with more open tasks or allocable robots than the flat
        state holds is cut to the ``n_max`` highest-reward tasks and the first ``m_max`` robots
        (the rest wait for a later round)."""
        from learned.three_layer.policy import torch_threads

        if not snapshot.robots or not snapshot.tasks:
            return {}
        from learned.three_layer.episodes import episode_scale

        snap = _fit(snapshot, self.cfg)
        if self.scale is None:
            self.scale = episode_scale(snap, self.cfg)  # None with dynamic_scale = "round"
        with torch_threads(1):
            routes = self.routes(round_decision(snap, self.scale))
        return {snap.robots[i].id: [snap.tasks[j].id for j in r] for i, r in enumerate(routes) if r}


def _fit(snapshot, cfg: FlatConfig):
    if len(snapshot.tasks) <= cfg.n_max and len(snapshot.robots) <= cfg.m_max:
        return snapshot
    tasks = sorted(snapshot.tasks, key=lambda t: -t.reward)[: cfg.n_max]
    return dataclasses.replace(snapshot, robots=snapshot.robots[: cfg.m_max], tasks=tuple(tasks))
