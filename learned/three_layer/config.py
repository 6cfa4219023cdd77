"""Training configuration: one frozen dataclass, loadable from TOML; paper Table 1 values are
the defaults (marked "Table 1"). Other fields are this implementation's choices."""

from __future__ import annotations

import math
from dataclasses import dataclass

from mrta_opt.errors import InputError
from mrta_opt.generate.common import MAP_SIZE
from mrta_opt.io import read_toml  # noqa: F401  (learned.three_layer.config.read_toml: the trainers' reader)
from mrta_opt.limits import MAX_RESOURCES, MAX_ROBOTS, MAX_TASKS
from learned.kit.config import ConfigBase

ENVS = ("static", "dynamic")
CRITIC_MODES = ("bandit", "td")
GLOBAL_REWARDS = ("eq13", "eq4")
SEQUENCERS = ("auto", "pointer", "insertion", "none")
GLOBAL_DECODES = ("argmax", "sample", "pack")  # learned.three_layer.global_allocation.DECODES
REWARD_SCALES = ("max_reward", "none")
DYNAMIC_SCALES = ("episode", "round")
#: Largest ``hidden`` (its square, 2**26 weights, is one layer of 256 MiB).
MAX_HIDDEN = 8192
#: Largest replay buffers (both layers together, at capacity, with the config's largest
#: instance): 8 GiB. ``n_tasks = [8, 10**9]`` asked for 256 GB before the first episode.
MAX_REPLAY_BYTES = 8 * 2**30
#: Upper bounds of the integer settings (checked before anything is built); the size ranges
#: are mrta_opt.limits' instance limits.
BOUNDS = {
    "k": MAX_RESOURCES,
    "batch_size": 2**20,
    "buffer_size": 10**8,
    "hidden": MAX_HIDDEN,
    "episodes": 10**9,
    "selection_buffer_size": 10**9,
    "updates_per_episode": 10**6,
    "envs_per_step": 4096,
    "n_samples": 10**5,
    "seed": 2**63 - 1,
    "instance_seed": 2**63 - 1,
    "threads": 256,
    "checkpoint_every": 10**9,
    "eval_every": 10**9,
    "eval_instances": 1000,
}


@dataclass(frozen=True)
class TrainConfig(ConfigBase):
    """Everything a three-layer training run depends on (and what a checkpoint records);
    ``to_dict`` / ``from_dict`` / ``from_toml`` / ``replace`` from :class:`learned.kit.config.ConfigBase`."""

    #: "static" (Env A: one allocation round per episode) or "dynamic" (Env B: simulator rounds).
    env: str = "static"
    #: Generator family episodes are drawn from (mrta_opt.generate).
    family: str = "paper-static"
    #: Table 1: map_size 20 x 20. A record, not a setting: the generator families draw on their
    #: own 20 x 20 map (mrta_opt.generate), so any other value is refused.
    map_size: float = MAP_SIZE
    #: Inclusive ranges of task / robot counts per training episode; K resources.
    n_tasks: tuple[int, int] = (30, 50)
    n_robots: tuple[int, int] = (8, 10)
    k: int = 3
    #: Table 1: actor_lr, critic_lr, mix-T_lr (the SATM mixer); Adam.
    actor_lr: float = 1e-4
    critic_lr: float = 1e-4
    mixer_lr: float = 1e-4
    #: Individual Selection's own actor / critic learning rates (paper: same values).
    selection_actor_lr: float = 1e-4
    selection_critic_lr: float = 1e-4
    optimizer: str = "adam"
    #: Table 1: entropy coefficient α, soft update rate τ, batch size, buffer size, γ, hidden h.
    alpha: float = 0.05
    tau: float = 0.005
    batch_size: int = 64
    buffer_size: int = 1000
    activation: str = "gelu"
    gamma: float = 0.98
    hidden: int = 128
    #: Table 1: episode 1000 (maximum iteration number).
    episodes: int = 1000
    #: Replay size (transitions) of the Individual Selection layer (the paper gives none).
    selection_buffer_size: int = 20000
    #: Gradient steps per episode for each layer (the paper gives none).
    updates_per_episode: int = 4
    #: Episodes (instances) collected per training step, acted on together (one padded forward
    #: pass of each layer; Env B: that many simulators in lockstep). The step then takes
    #: ``updates_per_episode × E`` gradient steps per layer of ``batch_size`` each (E = the
    #: step's episodes): every episode is replayed as ``updates_per_episode × batch_size``
    #: samples, as in the one-episode loop (fewer, larger batches were measured no cheaper per
    #: sample on CPU: the update is compute-bound; see reports/learned/bench_train.json).
    #: 1 = the original loop. Replayed samples per episode, not this, set the update cost.
    envs_per_step: int = 1
    #: Global critic target: "bandit" (r, one-round episodes) or "td" (r + γ·V(next), targets).
    critic_mode: str = "bandit"
    #: Global layer reward: "eq13" (Σ r_j − c_i, the paper) or "eq4" (also minus distance cost).
    global_reward: str = "eq13"
    #: Units of every reward the critics learn (and α = 0.05 weighs entropy against):
    #: "max_reward" divides them by the episode's value scale (the largest task reward or
    #: robot activation cost, whichever is larger; features use it either way), "none" keeps
    #: them unscaled (the paper's α on raw eq. 12/13 rewards).
    reward_scale: str = "max_reward"
    #: Global layer decode (learned.three_layer.global_allocation.DECODES): "argmax" (the paper: sample
    #: k ~ π in training, argmax of π at greedy inference), "sample" (greedy inference draws
    #: from π too), "pack" (capacity-aware packing in training and inference; a variant).
    #: Checkpoints written before this field load as "pack" (what they were evaluated with).
    global_decode: str = "argmax"
    #: Env B normalisers: "episode" (fixed for the episode at its first round: that round's
    #: max capacity, max reward / activation cost, map size; what the policy can see) or
    #: "round" (re-taken every round, the original; checkpoints without the field load so).
    dynamic_scale: str = "episode"
    #: Global layer features include positions (off: the paper matches on attributes).
    use_position: bool = False
    #: Individual Selection may choose "stop" before its pool runs out (an extension; the
    #: paper's robot picks until nothing fits or its pool is empty, §4.2).
    allow_stop: bool = False
    #: Individual Selection sees the leg from the robot's current position to each pool task
    #: and each pick is charged that leg's distance cost (an extension: eq. 12 has no
    #: distance term; see learned.three_layer.individual_selection).
    selection_distance: bool = False
    #: Sequence layer at evaluation: pointer network, cheapest insertion, pointer if present
    #: ("auto"), or "none" (no Sequence layer: routes in pick order; training scores its eq.-4
    #: reward in pick order too; the two-stage baseline and the Fig. 9 ablation).
    sequencer: str = "auto"
    #: Global Allocation on (the paper). False: the Individual Selection alone, robots one after
    #: another over the shared pool (ablation Fig. 6-8; learned.three_layer.selection_only); only the
    #: selection networks train. Checkpoints written before this field load as True.
    global_layer: bool = True
    #: Best-of-N sample count for sampling inference.
    n_samples: int = 16
    #: SATM's task tokens also carry the robot each task went to (the critic's embedding of the
    #: assigned robot added to the task's: the replayed action in the critic's and the actor's
    #: loss, π's most probable robot in a next state's soft value). Off: the tokens are the task
    #: context alone (the paper's text). Issue 21's "strongest reading".
    mixer_robot_tokens: bool = False
    #: The Global layer's α tuned to a target entropy (SAC's automatic temperature, in its
    #: discrete form): the mean per-task entropy of π is driven to ``target_entropy`` × log M
    #: (M: the decision's allocable robots); α starts at ``alpha``. 0: α fixed (Table 1).
    #: Individual Selection keeps the fixed ``alpha``.
    target_entropy: float = 0.0
    #: Learning rate of log α when it is tuned (``target_entropy`` > 0): far above the actors'
    #: so α can move within a 1000-episode run (about 4 000 updates).
    alpha_lr: float = 3e-3
    #: -1: every episode a fresh instance (seeds >= 1e6). >= 0: every episode is the family's
    #: instance of this seed (at the sizes drawn from the ranges: the held-out instance when
    #: they are the family's own), i.e. training on the evaluated scenario, as the paper's
    #: training curves do (per-instance training).
    instance_seed: int = -1
    seed: int = 0
    #: torch CPU threads for training (1 avoids oversubscription on small shared machines).
    threads: int = 1
    checkpoint_every: int = 100
    #: Held-out evaluation every this many episodes (0: never) on eval_instances seeds.
    eval_every: int = 100
    eval_instances: int = 5

    def __post_init__(self) -> None:
        for name, hi in (("n_tasks", MAX_TASKS), ("n_robots", MAX_ROBOTS)):
            v = getattr(self, name)
            ints = isinstance(v, (list, tuple)) and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            if not ints or len(v) != 2 or not 1 <= v[0] <= v[1] <= hi:
                raise InputError(name, f"expected [low, high] integers with 1 <= low <= high <= {hi}, got {v!r}"[:200])
            object.__setattr__(self, name, tuple(v))
        checks = {
            "env": ENVS,
            "critic_mode": CRITIC_MODES,
            "global_reward": GLOBAL_REWARDS,
            "sequencer": SEQUENCERS,
            "reward_scale": REWARD_SCALES,
            "global_decode": GLOBAL_DECODES,
            "dynamic_scale": DYNAMIC_SCALES,
            "optimizer": ("adam",),
            "activation": ("gelu",),
        }
        for name, allowed in checks.items():
            if getattr(self, name) not in allowed:
                raise InputError(name, f"expected one of {list(allowed)}, got {getattr(self, name)!r}"[:200])
        if not isinstance(self.family, str):
            raise InputError("family", f"expected a generator family name, got {self.family!r}"[:200])
        for name in (
            "actor_lr",
            "critic_lr",
            "mixer_lr",
            "selection_actor_lr",
            "selection_critic_lr",
            "alpha_lr",
            "map_size",
        ):
            v = getattr(self, name)  # (a bool is an int to Python: actor_lr = true was a learning rate of 1)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(name, f"expected a positive number, got {v!r}"[:200])
        if self.map_size != MAP_SIZE:
            raise InputError(
                "map_size",
                f"the training families' map is {MAP_SIZE:g} x {MAP_SIZE:g} "
                f"(mrta_opt.generate); map_size only records it, got {self.map_size!r}",
            )
        for name in ("use_position", "allow_stop", "selection_distance", "global_layer", "mixer_robot_tokens"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, f"expected true or false, got {getattr(self, name)!r}"[:200])
        for name, low, high in (
            ("alpha", 0.0, math.inf),
            ("tau", 0.0, 1.0),
            ("gamma", 0.0, 1.0),
            ("target_entropy", 0.0, 1.0),
        ):
            v = getattr(self, name)  # finite: alpha = inf made the first sampled action a traceback
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and low <= v <= high):
                where = f"in [{low}, {high}]" if math.isfinite(high) else f">= {low}"
                raise InputError(name, f"expected a finite number {where}, got {v!r}"[:200])
        for name, lo in (
            ("k", 1),
            ("batch_size", 1),
            ("buffer_size", 1),
            ("hidden", 2),
            ("episodes", 0),
            ("selection_buffer_size", 1),
            ("updates_per_episode", 0),
            ("envs_per_step", 1),
            ("n_samples", 1),
            ("seed", 0),
            ("instance_seed", -1),
            ("threads", 1),
            ("checkpoint_every", 1),
            ("eval_every", 0),
            ("eval_instances", 1),
        ):
            v, hi = getattr(self, name), BOUNDS[name]
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(name, f"expected an integer in [{lo}, {hi}], got {v!r}"[:200])
        if self.target_entropy > 0 and self.alpha <= 0:
            raise InputError(
                "alpha", f"a tuned α (target_entropy > 0) starts at alpha, which must be > 0, got {self.alpha!r}"
            )
        need = replay_bytes(self)
        if need > MAX_REPLAY_BYTES:
            raise InputError(
                "buffer_size",
                f"the replay buffers would take {need / 2**30:.1f} GiB at capacity "
                f"(buffer_size = {self.buffer_size}, selection_buffer_size = {self.selection_buffer_size}"
                f", n_tasks up to {self.n_tasks[1]}, n_robots up to {self.n_robots[1]}); "
                f"at most {MAX_REPLAY_BYTES / 2**30:.0f} GiB",
            )


def replay_bytes(cfg: TrainConfig) -> int:
    """Bytes of both replay buffers at capacity (learned.three_layer.train.buffers' layout: float32, int64
    and bool fields padded to the largest instance)."""
    from learned.three_layer.features import robot_dim, task_dim

    n, m, k = cfg.n_tasks[1], cfg.n_robots[1], cfg.k
    fr, ft = robot_dim(k, cfg.use_position), task_dim(k, cfg.use_position)
    global_row = 2 * (4 * m * fr + m + 4 * n * ft + n) + 8 * n + 4 + 4
    width = k + 1 + (2 if cfg.selection_distance else 0)
    selection_row = 4 * (2 * k + 2 + n * width) + 2 * n + 8 + 3 + (20 if cfg.selection_distance else 0)
    lengths = 8 * 4  # one int64 length per padded axis and row
    return cfg.buffer_size * (global_row + lengths) + cfg.selection_buffer_size * (selection_row + 8)
