"""Train the Global Allocation and Individual Selection layers with discrete SAC (CleanRL
style: read top to bottom — config, seeding, networks, loop, logging).

Static (Env A, ``env = "static"``): each episode is one allocation round on a fresh
``paper-static`` instance — one global decision with reward eq. 13 (bandit critic), plus
the Individual Selection transitions of every robot (reward eq. 12 per robot).
Dynamic (Env B, ``env = "dynamic"``): each episode is a simulator run on a fresh
``paper-dynamic`` instance; every round is one global decision, stored with its next
round's state for the "td" critic (r + γ·V(next), target networks, τ).

Batched: each step acts on ``envs_per_step`` episodes at once (one padded forward pass of the
Global actor, one Individual Selection batch over all their robots, Env B simulators in
lockstep), stores the transitions as tensors in preallocated buffers (:class:`TensorBuffer`),
then takes ``updates_per_episode`` gradient steps per layer and episode (batch ``batch_size``).
The update is compute-bound, so replayed samples per episode set the speed
(benchmarks/bench_train.py, reports/learned/README.md).

The loop itself (steps, evaluation, checkpoints, resume, the summary) is the kit's
(:class:`learned.kit.loop.Loop`); this module is the method's part (:class:`ThreeLayerLoop`).

Outputs in ``out``: ``metrics.csv`` (``charts/…`` and ``losses/…`` per episode),
``eval.csv`` (held-out greedy return), ``curve.png``, ``checkpoint.pt`` (networks + config:
what the plugin loads), ``resume.pt`` (optimisers, replay buffers, RNG states).
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mrta_opt.dynamic.simulator import Simulator
from mrta_opt.evaluator import evaluate_indices
from learned.three_layer import checkpoint
from learned.kit import diagnostics, runfolder
from learned.kit.diagnostics import episode_means
from learned.kit.curve import Panel
from learned.kit.lockstep import Lockstep, Round
from learned.kit.loop import EVAL_METRICS, Loop, cli, steps  # noqa: F401 (learned.three_layer.train.steps: the old path)
from learned.three_layer.config import TrainConfig
from learned.three_layer.acting import Acted, Stacked, forward, stack
from learned.three_layer.episodes import (
    Decision,
    episode_scale,
    eval_instances,
    sample_instance,
    snapshot_decision,
    static_decision,
)
from learned.three_layer.evaluate import evaluate_static
from learned.three_layer.features import robot_dim, task_dim
from learned.three_layer.policy import ThreeLayerPolicy
from learned.kit.replay import TensorBuffer, soft_update
from learned.three_layer.sac import (
    global_actor_loss,
    global_critic_loss,
    selection_actor_loss,
    selection_critic_loss,
    temperature_loss,
)
from learned.three_layer.sequencing import training_sequencer

METRICS = (
    "episode",
    "charts/episode_return",
    "charts/global_reward",
    "charts/dis_cost",
    "charts/tasks_done",
    "charts/robots_used",
    "charts/rounds",
    "charts/entropy",
    "charts/selection_entropy",
    "losses/global_critic",
    "losses/global_actor",
    "losses/selection_critic",
    "losses/selection_actor",
    *diagnostics.COLUMNS,
    "charts/global_alpha",
    "charts/wall_s",
)


def buffers(cfg: TrainConfig) -> tuple[TensorBuffer, TensorBuffer]:
    """The two replay buffers, preallocated at the config's largest sizes: N tasks, M robots
    (``n_tasks[1]``, ``n_robots[1]``; next-state axes ``nN``, ``nM``) and pool length P (≤ N)."""
    fr, ft = robot_dim(cfg.k, cfg.use_position), task_dim(cfg.k, cfg.use_position)
    f32, b8, i64 = torch.float32, torch.bool, torch.long
    g = {
        "robots": (("M", fr), f32),
        "robot_mask": (("M",), b8),
        "tasks": (("N", ft), f32),
        "task_mask": (("N",), b8),
        "action": (("N",), i64),
        "reward": ((), f32),
        "next_robots": (("nM", fr), f32),
        "next_robot_mask": (("nM",), b8),
        "next_tasks": (("nN", ft), f32),
        "next_task_mask": (("nN",), b8),
        "done": ((), f32),
    }
    n, m = cfg.n_tasks[1], cfg.n_robots[1]
    width = cfg.k + 1 + (2 if cfg.selection_distance else 0)
    sel = {
        "remaining": ((cfg.k,), f32),
        "cost": ((), f32),
        "active": ((), b8),
        "pool": (("P", width), f32),
        "available": (("P",), b8),
        "action": ((), i64),
        "reward": ((), f32),
        "next_remaining": ((cfg.k,), f32),
        "next_active": ((), b8),
        "next_available": (("P",), b8),
        "done": ((), f32),
    }
    if cfg.selection_distance:
        sel.update({"position": ((2,), f32), "next_position": ((2,), f32), "dist_weight": ((), f32)})
    return (
        TensorBuffer(cfg.buffer_size, g, {"M": m, "N": n, "nM": m, "nN": n}),
        TensorBuffer(cfg.selection_buffer_size, sel, {"P": n}),
    )


def act(nets, decisions: list[Decision], cfg: TrainConfig, gen: torch.Generator) -> tuple[Stacked, Acted]:
    """Both allocation layers on ``E`` decisions: stack them, then the one three-layer forward
    (:func:`learned.three_layer.acting.forward`) with one drawn candidate each, transitions
    recorded (the Global decode ``global_decode``: k ~ π per task, or sampled packing with
    "pack"; without the Global layer the robots select in turn from the shared pool, and
    ``assign`` is all zeros and never stored)."""
    st = stack(decisions)
    return st, forward(
        nets["actor"],
        nets["selector"],
        st,
        k=cfg.k,
        allow_stop=cfg.allow_stop,
        global_layer=cfg.global_layer,
        global_decode=cfg.global_decode,
        decode="sample",
        generator=gen,
        record=True,
    )


def add_selection(sbuf: TensorBuffer, acted: Acted, st: Stacked, cfg: TrainConfig) -> None:
    """The Individual Selection transitions of one :func:`act` into the buffer (rewards in the
    critics' units, see ``reward_scale``)."""
    tr = dict(acted.transitions)
    if not tr:
        return
    rows = tr.pop("row")
    if cfg.reward_scale == "none":
        tr["reward"] = tr["reward"] * st.value_scale[rows // st.robots.shape[1]]
    tr["pool"] = acted.pool[rows]
    sbuf.add_batch(tr, {"P": acted.pool_size[rows]})


def update(
    nets, opts, gbuf: TensorBuffer, sbuf: TensorBuffer, cfg: TrainConfig, rng: np.random.Generator
) -> dict[str, float]:
    """One gradient step per layer on ``batch_size`` replayed samples (when its buffer holds a
    batch); returns the losses."""
    out: dict[str, float] = {}
    if len(gbuf) >= cfg.batch_size:
        batch = gbuf.sample(cfg.batch_size, rng)
        targets = (nets["actor"], nets["critic_target"], nets["mixer_target"]) if cfg.critic_mode == "td" else None
        diag: dict[str, float] = {}
        tokens = cfg.mixer_robot_tokens
        alpha = float(nets["temperature"]().item()) if "temperature" in nets else cfg.alpha
        loss = global_critic_loss(
            nets["critic"],
            nets["mixer"],
            batch,
            gamma=cfg.gamma,
            alpha=alpha,
            targets=targets,
            diag=diag,
            robot_tokens=tokens,
        )
        opts["critic"].zero_grad()
        loss.backward()
        opts["critic"].step()
        out["losses/global_critic"] = loss.item()
        out.update(diag)  # the critic's R² on the batch
        a_loss, h = global_actor_loss(
            nets["actor"], nets["critic"], nets["mixer"], batch, alpha=alpha, robot_tokens=tokens
        )
        opts["actor"].zero_grad()
        a_loss.backward()
        opts["actor"].step()
        out["losses/global_actor"], out["charts/entropy"] = a_loss.item(), h.item()
        if "temperature" in nets:  # α toward the target entropy (learned.three_layer.sac.temperature_loss)
            t_loss = temperature_loss(nets["temperature"].log_alpha, h, batch, cfg.target_entropy)
            opts["temperature"].zero_grad()
            t_loss.backward()
            opts["temperature"].step()
        out["charts/global_alpha"] = alpha
        if cfg.critic_mode == "td":
            soft_update(nets["critic_target"], nets["critic"], cfg.tau)
            soft_update(nets["mixer_target"], nets["mixer"], cfg.tau)
    if len(sbuf) >= cfg.batch_size:
        batch = sbuf.sample(cfg.batch_size, rng)
        loss = selection_critic_loss(
            nets["selection_critic"],
            nets["selection_target"],
            nets["selector"],
            batch,
            gamma=cfg.gamma,
            alpha=cfg.alpha,
            allow_stop=cfg.allow_stop,
        )
        opts["selection_critic"].zero_grad()
        loss.backward()
        opts["selection_critic"].step()
        a_loss, h = selection_actor_loss(
            nets["selector"], nets["selection_critic"], batch, alpha=cfg.alpha, allow_stop=cfg.allow_stop
        )
        opts["selector"].zero_grad()
        a_loss.backward()
        opts["selector"].step()
        soft_update(nets["selection_target"], nets["selection_critic"], cfg.tau)
        out.update(
            {
                "losses/selection_critic": loss.item(),
                "losses/selection_actor": a_loss.item(),
                "charts/selection_entropy": h.item(),
            }
        )
    return out


def round_reward(d: Decision, selected: list[list[int]], k: int) -> float:
    """Eq. 13 in normalised units for one decision, as a plain sum (the reference for
    :func:`act`'s tensor expression): Σ over robots that selected tasks of (Σ r_j − c_i) (c_i
    is 0 in the features of a robot already deployed)."""
    return float(sum(float(d.tasks[sel, k].sum()) - float(d.robots[i, k]) for i, sel in enumerate(selected) if sel))


def _terminal(count: int, cfg: TrainConfig) -> dict[str, torch.Tensor]:
    fr, ft = robot_dim(cfg.k, cfg.use_position), task_dim(cfg.k, cfg.use_position)
    return {
        "next_robots": torch.zeros(count, 1, fr),
        "next_robot_mask": torch.zeros(count, 1, dtype=torch.bool),
        "next_tasks": torch.zeros(count, 1, ft),
        "next_task_mask": torch.zeros(count, 1, dtype=torch.bool),
    }


def critic_reward(raw: torch.Tensor, value_scale: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    """Rewards in the critics' units from raw (instance-unit) rewards (``reward_scale``)."""
    return raw if cfg.reward_scale == "none" else raw / value_scale


def static_step(
    nets, cfg: TrainConfig, rng, gen, gbuf: TensorBuffer, sbuf: TensorBuffer, sequencer, count: int
) -> list[dict[str, float]]:
    """``count`` static episodes acted on together; returns one metrics row each."""
    insts = [sample_instance(cfg, rng) for _ in range(count)]
    ds = [static_decision(inst, cfg) for inst in insts]
    st, acted = act(nets, ds, cfg, gen)
    raw = acted.reward.double() * st.value_scale.double()
    out = []
    for b, inst in enumerate(insts):
        routes = [
            sequencer_order(sequencer, inst.robot_pos[i], inst.task_pos, sel) for i, sel in enumerate(acted.selected[b])
        ]
        ev = evaluate_indices(inst, routes)
        if cfg.global_reward == "eq4":
            raw[b] -= ev.distance_cost
        out.append(
            {
                "charts/episode_return": ev.objective,
                "charts/global_reward": float(raw[b]),
                "charts/dis_cost": ev.distance_cost,
                "charts/tasks_done": ev.tasks_served,
                "charts/robots_used": ev.robots_used,
                "charts/rounds": 1,
                **(
                    episode_means(*(float(v[b]) for v in acted.policy[:2]), int(acted.policy[2][b]))
                    if acted.policy is not None
                    else {}
                ),
            }
        )
    if cfg.global_layer:  # (selection only: no Global transitions)
        gbuf.add_batch(
            {
                "robots": st.robots,
                "robot_mask": st.robot_mask,
                "tasks": st.tasks,
                "task_mask": st.task_mask,
                "action": acted.assign,
                "reward": critic_reward(raw, st.value_scale.double(), cfg).float(),
                **_terminal(count, cfg),
                "done": torch.ones(count),
            },
            {"M": st.m, "N": st.n, "nM": 1, "nN": 1},
        )
    add_selection(sbuf, acted, st, cfg)
    return out


def dynamic_step(
    nets, cfg: TrainConfig, rng, gen, gbuf: TensorBuffer, sbuf: TensorBuffer, sequencer, count: int
) -> list[dict[str, float]]:
    """``count`` simulator episodes in lockstep (:class:`learned.kit.lockstep.Lockstep`): each
    round, one :func:`act` for every episode still running; a round's global transition is
    stored once its next state is known (the next round's stacked decision, or terminal)."""
    insts = [sample_instance(cfg, rng) for _ in range(count)]
    sims = Lockstep([Simulator(inst, seed=int(rng.integers(0, 2**31))) for inst in insts])
    scales = [episode_scale(s, cfg) if s is not None else None for s in sims.first]
    totals = [0.0] * count
    sums = [[0.0, 0.0, 0] for _ in range(count)]  # the episode's Global π statistics (diagnostics)

    def act_round(live: list[int], snaps: list) -> Round:
        st, acted = act(nets, [snapshot_decision(snap, cfg, scales[b]) for b, snap in zip(live, snaps)], cfg, gen)
        if acted.policy is not None:
            for x, b in enumerate(live):
                for i, v in enumerate(acted.policy):
                    sums[b][i] += v[x].item()
        raw = acted.reward.double() * st.value_scale.double()
        allocs = []
        for x, (b, snap) in enumerate(zip(live, snaps)):
            txy = snap.task_positions()
            alloc, dist = {}, 0.0
            for i, sel in enumerate(acted.selected[x]):
                if sel:
                    start = np.asarray(snap.robots[i].position, float)
                    order = sequencer_order(sequencer, start, txy, sel)
                    alloc[snap.robots[i].id] = [snap.tasks[j].id for j in order]
                    pts = np.vstack([start[None], txy[order]])
                    dist += float(np.sqrt(((pts[1:] - pts[:-1]) ** 2).sum(-1)).sum())
            if cfg.global_reward == "eq4":
                raw[x] -= snap.distance_cost * dist
            totals[b] += float(raw[x])
            allocs.append(alloc)
        rewards = critic_reward(raw, st.value_scale.double(), cfg).float()
        pending = None
        if cfg.global_layer:  # (selection only: no Global transitions)
            pending = [
                {
                    "robots": st.robots[x, : int(st.m[x])],
                    "tasks": st.tasks[x, : int(st.n[x])],
                    "action": acted.assign[x, : int(st.n[x])],
                    "reward": rewards[x],
                }
                for x in range(len(live))
            ]
        add_selection(sbuf, acted, st, cfg)
        return Round(allocs, pending, st)

    metrics = sims.run(
        act_round,
        complete=lambda items, st, rows: _add_global(gbuf, items, st, rows, cfg),
        terminal=lambda _episodes, items: _add_global(gbuf, items, None, [], cfg),
    )
    return [
        {
            "charts/episode_return": m["return"],
            "charts/global_reward": totals[b],
            "charts/dis_cost": m["distance_cost"],
            "charts/tasks_done": m["tasks_completed"],
            "charts/robots_used": m["robots_deployed"],
            "charts/rounds": m["rounds"],
            **episode_means(sums[b][0], sums[b][1], int(sums[b][2])),
        }
        for b, m in enumerate(metrics)
    ]


def _add_global(
    gbuf: TensorBuffer, items: list[dict[str, torch.Tensor]], nxt: Stacked | None, rows: list[int], cfg: TrainConfig
) -> None:
    """Global transitions ``items`` (unpadded robots, tasks, action, reward) with next states
    ``nxt`` rows ``rows`` (None: terminal)."""
    pad = torch.nn.utils.rnn.pad_sequence
    m = torch.tensor([len(it["robots"]) for it in items])
    n = torch.tensor([len(it["tasks"]) for it in items])
    data = {
        "robots": pad([it["robots"] for it in items], batch_first=True),
        "robot_mask": torch.arange(int(m.max()))[None] < m[:, None],
        "tasks": pad([it["tasks"] for it in items], batch_first=True),
        "task_mask": torch.arange(int(n.max()))[None] < n[:, None],
        "action": pad([it["action"] for it in items], batch_first=True),
        "reward": torch.stack([it["reward"] for it in items]),
    }
    if nxt is None:
        data.update(_terminal(len(items), cfg), done=torch.ones(len(items)))
        lengths = {"M": m, "N": n, "nM": 1, "nN": 1}
    else:
        r = torch.tensor(rows)
        data.update(
            next_robots=nxt.robots[r],
            next_robot_mask=nxt.robot_mask[r],
            next_tasks=nxt.tasks[r],
            next_task_mask=nxt.task_mask[r],
            done=torch.zeros(len(items)),
        )
        lengths = {"M": m, "N": n, "nM": nxt.m[r], "nN": nxt.n[r]}
    gbuf.add_batch(data, lengths)


def sequencer_order(sequencer, start, task_xy, sel: list[int]) -> list[int]:
    return sel if len(sel) <= 1 else [sel[x] for x in sequencer.order(start, task_xy[sel])]


def make_policy(nets, cfg: TrainConfig) -> ThreeLayerPolicy:
    return ThreeLayerPolicy(
        nets["actor"],
        nets["selector"],
        k=cfg.k,
        use_position=cfg.use_position,
        allow_stop=cfg.allow_stop,
        sequencer=training_sequencer(cfg.sequencer),
        selection_distance=cfg.selection_distance,
        global_decode=cfg.global_decode,
        dynamic_scale=cfg.dynamic_scale,
        global_layer=cfg.global_layer,
    )


def run_eval(nets, cfg: TrainConfig, instances) -> dict[str, float]:
    if cfg.env == "dynamic":
        from mrta_opt.dynamic.simulator import simulate

        recs = [simulate(inst, make_policy(nets, cfg), seed=s) for s, inst in enumerate(instances)]
        res = {
            "eval/objective_greedy": statistics.fmean(r.return_ for r in recs),
            "eval/dis_cost_greedy": statistics.fmean(r.distance_cost for r in recs),
            "eval/tasks_done_greedy": statistics.fmean(r.tasks_completed for r in recs),
        }
    else:
        r = evaluate_static(make_policy(nets, cfg), instances, mode="greedy")
        res = {
            "eval/objective_greedy": r["objective_mean"],
            "eval/dis_cost_greedy": r["dis_cost_mean"],
            "eval/tasks_done_greedy": r["tasks_done_mean"],
        }
    for name in ("actor", "selector"):
        nets[name].train()
    return res


PANELS = (
    Panel(
        "episode return (eq. 4)",
        "charts/episode_return",
        evals="eval/objective_greedy",
        eval_label="held-out greedy (eq. 4)",
    ),
    Panel("global reward (eq. 13, or eq. 4 if so configured)", "charts/global_reward"),
    Panel("global critic loss", "losses/global_critic"),
    Panel(
        "diagnostics: global entropy / log M, top-π, critic R² (axis cut at -1)", diagnostics.COLUMNS, ylim=(-1.0, 1.05)
    ),
)


class ThreeLayerLoop(Loop):
    """The three-layer method on the kit's loop: both allocation layers act on ``count``
    episodes (:func:`static_step` / :func:`dynamic_step`), :func:`update` trains them."""

    method = "three-layer"
    metrics = METRICS
    panels = PANELS

    def build(self) -> None:
        cfg = self.cfg
        # --- networks and optimisers (Adam; Table 1 learning rates)
        self.nets = nets = checkpoint.build_networks(cfg, seed=cfg.seed)
        self.opts = {
            "actor": torch.optim.Adam(nets["actor"].parameters(), lr=cfg.actor_lr),
            "critic": torch.optim.Adam(
                [
                    {"params": nets["critic"].parameters(), "lr": cfg.critic_lr},
                    {"params": nets["mixer"].parameters(), "lr": cfg.mixer_lr},
                ]
            ),
            "selector": torch.optim.Adam(nets["selector"].parameters(), lr=cfg.selection_actor_lr),
            "selection_critic": torch.optim.Adam(nets["selection_critic"].parameters(), lr=cfg.selection_critic_lr),
        }
        if "temperature" in nets:
            self.opts["temperature"] = torch.optim.Adam(nets["temperature"].parameters(), lr=cfg.alpha_lr)
        gbuf, sbuf = buffers(cfg)
        self.buffers = {"global_buffer": gbuf, "selection_buffer": sbuf}
        self.held_out = eval_instances(cfg) if cfg.eval_every else []
        # the Sequence layer scores eq. 4 (logged; the Global reward with global_reward = "eq4"):
        # cheapest insertion, or pick order with sequencer = "none"
        self.sequencer = training_sequencer(cfg.sequencer)
        self.step_fn = dynamic_step if cfg.env == "dynamic" else static_step

    def saved_config(self, data: dict[str, Any], where: str) -> TrainConfig:
        # fields a state written before them lacks: what that run's training did (checkpoint.LEGACY,
        # but its acting sampled k ~ π, the "argmax" decode's training; only its evaluation packed)
        return TrainConfig.from_dict({**checkpoint.LEGACY, "global_decode": "argmax", **data}, source=where)

    def warm_start(self, init: str | Path) -> None:
        """The networks of another run (shapes checked against the config); optimisers and
        buffers start empty (few-shot fine-tuning, paper.generalization)."""
        for name, net in checkpoint.load(init, expected=self.cfg)[1].items():
            if name in self.nets:  # (a tuned α of the init run is not carried into a fixed-α run)
                self.nets[name].load_state_dict(net.state_dict())

    def act(self, first: int, count: int) -> list[dict[str, Any]]:
        gbuf, sbuf = self.buffers["global_buffer"], self.buffers["selection_buffer"]
        return self.step_fn(self.nets, self.cfg, self.rng, self.gen, gbuf, sbuf, self.sequencer, count)

    def update(self) -> dict[str, float]:
        return update(
            self.nets, self.opts, self.buffers["global_buffer"], self.buffers["selection_buffer"], self.cfg, self.rng
        )

    def evaluate(self) -> dict[str, Any]:
        return run_eval(self.nets, self.cfg, self.held_out)

    def save_checkpoint(self, done: int) -> None:
        checkpoint.save(self.out / "checkpoint.pt", self.cfg, self.nets, done)

    def summary_extra(self, res: dict[str, Any]) -> str:
        return diagnostics.summary(res["last_rows"])

    def curve_title(self, done: int) -> str:
        cfg = self.cfg
        return (
            f"{cfg.env} ({cfg.family}), seed {cfg.seed}: {done} episodes in {self.wall:.0f} s (metrics.csv "
            f"charts/wall_s); decode {cfg.global_decode}, rewards {cfg.reward_scale}"
        )


def train(
    cfg: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    init: str | Path | None = None,
    require_resume: bool = False,
    stop: runfolder.StopRequest | None = None,
) -> dict[str, Any]:
    """Train ``cfg`` into ``out`` (:class:`ThreeLayerLoop` on :class:`learned.kit.loop.Loop`).
    ``init``: a checkpoint whose networks a fresh run starts from (few-shot fine-tuning,
    paper.generalization; optimisers and buffers start empty; ignored when the run resumes).

    A fresh run (``resume`` false) refuses a folder that already holds a run. ``resume``
    continues from ``out/resume.pt`` when there is one, else starts at episode 0 (what the
    experiment harness's first chunk relies on) unless ``require_resume`` (``mrta train
    --resume``: then a missing resume.pt is refused). ``stop`` (entered): a signal it caught
    ends the run at the next step, after writing the resume state; the result's
    ``interrupted`` then names the signal."""
    return ThreeLayerLoop(
        cfg, out, resume=resume, progress=progress, command=command, init=init, require_resume=require_resume, stop=stop
    ).run()


def cli_train(
    *,
    config: str,
    out: str,
    resume: bool,
    steps: int | None,  # noqa: F811
    seed: int | None,
    progress: bool,
    command: str,
    overrides: dict[str, Any] | None = None,
    guard: bool = False,
) -> str | tuple[str, int]:
    """``mrta train`` for the three-layer configs (entry point ``three-layer`` of the
    ``mrta_opt.trainers`` group; :func:`learned.kit.loop.cli`)."""
    return cli(
        ThreeLayerLoop,
        TrainConfig,
        config=config,
        out=out,
        resume=resume,
        steps=steps,
        seed=seed,
        progress=progress,
        command=command,
        overrides=overrides,
        guard=guard,
    )
