"""Train the flat discrete SAC baseline (``mrta train`` with ``method = "sac-flat"``; entry
point ``sac-flat`` of ``mrta_opt.trainers``). The three-layer trainer's machinery and outputs:
the same instance stream (:func:`learned.three_layer.episodes.sample_instance`), held-out seeds,
replay (:class:`learned.kit.replay.TensorBuffer`), soft updates, CSV columns, curve and run.json.

Acting is batched as in the three-layer trainer: ``envs_per_step`` (E) episodes run side by
side (fewer where a step would cross a checkpoint or evaluation boundary, so a resumed run
takes the same steps as one never interrupted: :func:`learned.kit.loop.steps`) and every
decision step is one actor forward pass for all of them (static: one decision
per episode; dynamic: the episodes' simulators advance in lockstep, one round each per
step). Each training step then takes ``updates_per_episode × E`` gradient steps of
``batch_size`` each, so every episode is replayed as ``updates_per_episode × batch_size``
samples, as in the one-episode loop (the three-layer trainer's rule, ``envs_per_step``).

Outputs in ``out``: ``metrics.csv``, ``eval.csv``, ``curve.png``, ``checkpoint.pt`` (the
``sac-flat`` solver and policy load it), ``resume.pt``, ``run.json``.
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

import torch

from mrta_opt.evaluator import evaluate_indices
from learned.sac_flat import sac as fs
from learned.three_layer.episodes import episode_scale, eval_instances, sample_instance
from learned.kit import diagnostics, runfolder
from learned.kit.diagnostics import episode_means
from learned.kit.lockstep import Lockstep, Round
from learned.kit.loop import EVAL_METRICS, Loop, cli  # noqa: F401 (sac_flat.train.EVAL_METRICS: an old path)
from learned.kit.replay import TensorBuffer, soft_update
from learned.three_layer.sequencing import training_sequencer
from learned.three_layer.train import PANELS

METRICS = (
    "episode",
    "charts/episode_return",
    "charts/global_reward",
    "charts/dis_cost",
    "charts/tasks_done",
    "charts/robots_used",
    "charts/rounds",
    "charts/entropy",
    "losses/global_critic",
    "losses/global_actor",
    *diagnostics.COLUMNS,
    "charts/wall_s",
)


def make_buffer(cfg: fs.FlatConfig) -> TensorBuffer:
    n, a = cfg.n_max, cfg.m_max + 1
    spec = {
        "state": ((cfg.state_dim,), torch.float32),
        "valid": ((n, a), torch.bool),
        "action": ((n,), torch.long),
        "reward": ((), torch.float32),
        "done": ((), torch.float32),
    }
    if cfg.critic_mode == "td":
        spec.update({"next_state": ((cfg.state_dim,), torch.float32), "next_valid": ((n, a), torch.bool)})
    return TensorBuffer(cfg.buffer_size, spec, {})


def _stack(cfg, decisions):
    states, valid = zip(*(fs.flat_state(cfg, d) for d in decisions))
    return torch.stack(states), torch.stack(valid)


def static_batch(nets, cfg, rng, gen, buf, sequencer, count: int) -> list[dict[str, float]]:
    """``count`` static episodes (one decision each), acted in one forward pass."""
    insts = [sample_instance(cfg, rng) for _ in range(count)]
    decs = [fs.instance_decision(inst) for inst in insts]
    states, valid = _stack(cfg, decs)
    stats: list = []
    actions = fs.act(nets["actor"], states, valid, greedy=False, generator=gen, stats=stats)
    ratio, top, decided = stats[0]
    rows, rewards = [], []
    for b, (inst, d, a) in enumerate(zip(insts, decs, actions)):
        routes = fs.sequence(sequencer, d, fs.repair(d, a.tolist()))
        ev = evaluate_indices(inst, routes)
        r = fs.reward_of(cfg, d, routes)
        rewards.append(r)
        rows.append(
            {
                "charts/episode_return": ev.objective,
                "charts/global_reward": r * d.value_scale,
                "charts/dis_cost": ev.distance_cost,
                "charts/tasks_done": ev.tasks_served,
                "charts/robots_used": ev.robots_used,
                "charts/rounds": 1,
                **episode_means(float(ratio[b]), float(top[b]), int(decided[b])),
            }
        )
    item = {
        "state": states,
        "valid": valid,
        "action": actions,
        "reward": torch.tensor(rewards),
        "done": torch.ones(count),
    }
    if cfg.critic_mode == "td":
        item.update({"next_state": torch.zeros_like(states), "next_valid": torch.zeros_like(valid)})
    buf.add_batch(item, {})
    return rows


def dynamic_batch(nets, cfg, rng, gen, buf, sequencer, count: int) -> list[dict[str, float]]:
    """``count`` simulator episodes in lockstep (:class:`learned.kit.lockstep.Lockstep`): each
    step, one forward pass for every live episode's round; a round's transition is stored once
    its next round (or the end) is known, all of them at the end of the step (those completed
    by a next round in round order, then the last one of every episode in episode order)."""
    from mrta_opt.dynamic.simulator import Simulator

    sims = Lockstep([Simulator(sample_instance(cfg, rng), seed=int(rng.integers(0, 2**31))) for _ in range(count)])
    scales = [episode_scale(s, cfg) if s is not None else None for s in sims.first]
    totals = [0.0] * count
    sums = [[0.0, 0.0, 0] for _ in range(count)]  # the episode's policy statistics (diagnostics)
    done: list[dict[str, torch.Tensor]] = []
    last: dict[int, dict[str, torch.Tensor]] = {}  # episode -> its final transition

    def act_round(live: list[int], snaps: list) -> Round:
        decs = [fs.round_decision(snap, scales[e]) for e, snap in zip(live, snaps)]
        states, valid = _stack(cfg, decs)
        stats: list = []
        actions = fs.act(nets["actor"], states, valid, greedy=False, generator=gen, stats=stats)
        allocs, pending = [], []
        for x, (e, snap) in enumerate(zip(live, snaps)):
            for i, v in enumerate(stats[0]):
                sums[e][i] += v[x].item()
            d = decs[x]
            routes = fs.sequence(sequencer, d, fs.repair(d, actions[x].tolist()))
            r = fs.reward_of(cfg, d, routes)
            totals[e] += r * d.value_scale
            pending.append({"state": states[x], "valid": valid[x], "action": actions[x], "reward": torch.tensor(r)})
            allocs.append(
                {snap.robots[i].id: [snap.tasks[j].id for j in route] for i, route in enumerate(routes) if route}
            )
        return Round(allocs, pending, (states, valid))

    def complete(items: list, nxt: tuple[torch.Tensor, torch.Tensor], rows: list[int]) -> None:
        done.extend(
            {**p, "next_state": nxt[0][x], "next_valid": nxt[1][x], "done": torch.tensor(0.0)}
            for p, x in zip(items, rows)
        )

    metrics = sims.run(act_round, complete, lambda episodes, items: last.update(zip(episodes, items)))
    for e in sorted(last):
        p = last[e]
        done.append(
            {
                **p,
                "next_state": torch.zeros_like(p["state"]),
                "next_valid": torch.zeros_like(p["valid"]),
                "done": torch.tensor(1.0),
            }
        )
    if done:
        buf.add_batch({key: torch.stack([t[key] for t in done]) for key in buf.spec}, {})
    return [
        {
            "charts/episode_return": m["return"],
            "charts/global_reward": total,
            "charts/dis_cost": m["distance_cost"],
            "charts/tasks_done": m["tasks_completed"],
            "charts/robots_used": m["robots_deployed"],
            "charts/rounds": m["rounds"],
            **episode_means(ratio, top, int(n)),
        }
        for m, total, (ratio, top, n) in zip(metrics, totals, sums)
    ]


def update(nets, opts, buf, cfg, rng) -> dict[str, float]:
    """One critic and one actor step on a sampled batch (none before the buffer holds one)."""
    if len(buf) < cfg.batch_size:
        return {}
    batch = buf.sample(cfg.batch_size, rng)
    diag: dict[str, float] = {}
    loss = fs.critic_loss(nets, batch, cfg, diag)
    opts["critic"].zero_grad()
    loss.backward()
    opts["critic"].step()
    a_loss, h = fs.actor_loss(nets, batch, cfg)
    opts["actor"].zero_grad()
    a_loss.backward()
    opts["actor"].step()
    if cfg.critic_mode == "td":
        soft_update(nets["critic_target"], nets["critic"], cfg.tau)
        soft_update(nets["mixer_target"], nets["mixer"], cfg.tau)
    return {
        "losses/global_critic": loss.item(),
        "losses/global_actor": a_loss.item(),
        "charts/entropy": h.item(),
        **diag,
    }


def run_eval(nets, cfg, instances, sequencer) -> dict[str, float]:
    policy = fs.FlatPolicy(nets["actor"], cfg, sequencer)
    try:
        if cfg.env == "dynamic":
            from mrta_opt.dynamic.simulator import simulate

            recs = [simulate(inst, policy, seed=s) for s, inst in enumerate(instances)]
            vals = [(r.return_, r.distance_cost, r.tasks_completed) for r in recs]
        else:
            evs = [evaluate_indices(inst, policy.plan(inst)) for inst in instances]
            vals = [(e.objective, e.distance_cost, e.tasks_served) for e in evs]
    finally:
        nets["actor"].train()
    return {
        key: statistics.fmean(v[x] for v in vals)
        for x, key in enumerate(("eval/objective_greedy", "eval/dis_cost_greedy", "eval/tasks_done_greedy"))
    }


def held_out_instances(cfg: fs.FlatConfig) -> list:
    """The three-layer trainer's held-out instances (:func:`learned.three_layer.episodes.eval_instances`:
    the family's default sizes, seeds 0..eval_instances-1) where they fit the flat state;
    otherwise the same seeds at sizes cut to ``n_max`` / ``m_max``."""
    insts = eval_instances(cfg)
    if all(fs.too_large(cfg, i.n, i.m) is None for i in insts):
        return insts
    from mrta_opt.generate import generate

    return [
        generate(cfg.family, n=min(i.n, cfg.n_max), m=min(i.m, cfg.m_max), k=cfg.k, seed=s) for s, i in enumerate(insts)
    ]


class SacFlatLoop(Loop):
    """The sac-flat method on the kit's loop: one actor forward pass for ``count`` episodes
    (:func:`static_batch` / :func:`dynamic_batch`), :func:`update` trains actor and critic."""

    method = "sac-flat"
    label = "mrta train sac-flat"
    metrics = METRICS
    panels = PANELS

    def build(self) -> None:
        cfg = self.cfg
        self.nets = nets = fs.build_networks(cfg, seed=cfg.seed)
        self.opts = {
            "actor": torch.optim.Adam(nets["actor"].parameters(), lr=cfg.actor_lr),
            "critic": torch.optim.Adam(
                [
                    {"params": nets["critic"].parameters(), "lr": cfg.critic_lr},
                    {"params": nets["mixer"].parameters(), "lr": cfg.mixer_lr},
                ]
            ),
        }
        self.buffers = {"buffer": make_buffer(cfg)}
        self.held_out = held_out_instances(cfg) if cfg.eval_every else []
        self.sequencer = training_sequencer(cfg.sequencer)
        self.batch_fn = dynamic_batch if cfg.env == "dynamic" else static_batch

    def act(self, first: int, count: int) -> list[dict[str, Any]]:
        return self.batch_fn(self.nets, self.cfg, self.rng, self.gen, self.buffers["buffer"], self.sequencer, count)

    def update(self) -> dict[str, float]:
        return update(self.nets, self.opts, self.buffers["buffer"], self.cfg, self.rng)

    def evaluate(self) -> dict[str, Any]:
        return run_eval(self.nets, self.cfg, self.held_out, self.sequencer)

    def save_checkpoint(self, done: int) -> None:
        fs.save(self.out / "checkpoint.pt", self.cfg, self.nets, done)

    def summary_extra(self, res: dict[str, Any]) -> str:
        return diagnostics.summary(res["last_rows"])

    def curve_title(self, done: int) -> str:
        return f"sac-flat {self.cfg.env} ({self.cfg.family}), seed {self.cfg.seed}"


def train(
    cfg: fs.FlatConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress: bool = True,
    command: str = "",
    require_resume: bool = False,
    stop: runfolder.StopRequest | None = None,
) -> dict[str, Any]:
    """Train ``cfg`` into ``out`` (``resume``, ``require_resume``, ``stop``: as
    :func:`learned.three_layer.train.train`)."""
    return SacFlatLoop(
        cfg, out, resume=resume, progress=progress, command=command, require_resume=require_resume, stop=stop
    ).run()


def cli_train(
    *,
    config: str,
    out: str,
    resume: bool,
    steps: int | None,
    seed: int | None,
    progress: bool,
    command: str,
    overrides: dict[str, Any] | None = None,
    guard: bool = False,
) -> str | tuple[str, int]:
    """``mrta train`` for ``method = "sac-flat"`` configs (:func:`learned.kit.loop.cli`)."""
    return cli(
        SacFlatLoop,
        fs.FlatConfig,
        config=config,
        out=out,
        resume=resume,
        steps=steps,
        seed=seed,
        progress=progress,
        command=command,
        overrides=overrides,
        guard=guard,
        label="sac-flat ",
    )
