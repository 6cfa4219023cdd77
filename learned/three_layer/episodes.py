"""Environment side of training: where episodes come from, and one allocation round as
tensors (a "decision") for the replay buffer.

Static (Env A): an instance from the generator family (``paper-static``), sizes drawn from
the config's ranges, seeds from :data:`TRAIN_SEED_BASE` upwards so held-out seeds
``0..eval_instances-1`` (what evaluation and the lead's runner use) never appear in training.
Dynamic (Env B): the same, from ``paper-dynamic``, played through
:class:`mrta_opt.dynamic.simulator.Simulator`; each round is one decision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from mrta_opt.dynamic.snapshot import Snapshot
from mrta_opt.generate import generate
from mrta_opt.instance import Instance
from learned.three_layer.acting import Stacked, stack  # noqa: F401 (their old home: learned.three_layer.episodes)
from learned.three_layer.config import TrainConfig
from learned.three_layer.features import Scale, instance_features
from learned.three_layer.policy import Space, snapshot_features, snapshot_scale, snapshot_space

#: Training instances use seeds >= this; evaluation uses seeds 0, 1, ...
TRAIN_SEED_BASE = 1_000_000


def sample_instance(cfg: TrainConfig, rng: np.random.Generator) -> Instance:
    """A fresh training instance of ``cfg.family`` with n, m drawn uniformly from the ranges
    (``instance_seed`` >= 0: always that seed's instance)."""
    n = int(rng.integers(cfg.n_tasks[0], cfg.n_tasks[1] + 1))
    m = int(rng.integers(cfg.n_robots[0], cfg.n_robots[1] + 1))
    seed = TRAIN_SEED_BASE + int(rng.integers(0, 2**31))
    if cfg.instance_seed >= 0:  # per-instance training: the evaluated scenario, every episode
        seed = cfg.instance_seed
    return generate(cfg.family, n=n, m=m, k=cfg.k, seed=seed)


def eval_instances(cfg: TrainConfig, count: int | None = None) -> list[Instance]:
    """Held-out instances: the family's default sizes, seeds 0..count-1."""
    return [generate(cfg.family, k=cfg.k, seed=s) for s in range(count or cfg.eval_instances)]


@dataclass(frozen=True)
class Decision:
    """One Global Allocation round: ``robots [M, Fr]``, ``tasks [N, Ft]``, value scale, and
    (for the simulator) the ids behind the rows."""

    robots: torch.Tensor
    tasks: torch.Tensor
    value_scale: float
    robot_ids: tuple[str, ...] = ()
    task_ids: tuple[str, ...] = ()
    #: positions for a distance-aware Individual Selection (None otherwise; not stored in the
    #: replay buffer)
    space: Space | None = None

    def item(self, prefix: str = "") -> dict[str, torch.Tensor]:
        """Buffer fields: robots, robot_mask, tasks, task_mask (all rows real, all robots allocable)."""
        return {
            f"{prefix}robots": self.robots,
            f"{prefix}robot_mask": torch.ones(len(self.robots), dtype=torch.bool),
            f"{prefix}tasks": self.tasks,
            f"{prefix}task_mask": torch.ones(len(self.tasks), dtype=torch.bool),
        }


def static_decision(inst: Instance, cfg: TrainConfig) -> Decision:
    robots, tasks, scale = instance_features(inst, cfg.use_position)
    space = Space.of(inst.robot_pos, inst.task_pos, inst.distance_cost, scale) if cfg.selection_distance else None
    return Decision(torch.as_tensor(robots), torch.as_tensor(tasks), scale.value, inst.robot_ids, inst.task_ids, space)


def episode_scale(first: Snapshot, cfg: TrainConfig) -> Scale | None:
    """The normalisers of a dynamic episode, taken at its first round (``dynamic_scale =
    "episode"``), or None (``"round"``: every round its own, as originally)."""
    return snapshot_scale(first) if cfg.dynamic_scale == "episode" else None


def snapshot_decision(snap: Snapshot, cfg: TrainConfig, scale: Scale | None = None) -> Decision:
    """One dynamic round; features, value scale and positions normalised by ``scale`` (the
    episode's, :func:`episode_scale`) or, when None, by this round's own maxima."""
    robots, tasks = snapshot_features(snap, cfg.use_position, scale)
    if scale is None:
        value = max([t.reward for t in snap.tasks] + [r.activation_cost for r in snap.robots] + [1e-12])
    else:
        value = scale.value
    return Decision(
        torch.as_tensor(robots),
        torch.as_tensor(tasks),
        float(value),
        tuple(r.id for r in snap.robots),
        tuple(t.id for t in snap.tasks),
        snapshot_space(snap, scale) if cfg.selection_distance else None,
    )


def reward_unit(cfg: TrainConfig, value_scale: float) -> float:
    """Factor from normalised rewards (features' units) to the units the critics learn:
    1 for ``reward_scale = "max_reward"``, the value scale for ``"none"`` (raw rewards)."""
    return float(value_scale) if cfg.reward_scale == "none" else 1.0
