"""Train the flat discrete SAC baseline (``mrta train`` with ``method = "sac-flat"``; entry
point ``sac-flat`` of ``mrta_opt.trainers``). The three-layer trainer's machinery and outputs:
the same instance stream (:func:`learned.episodes.sample_instance`), held-out seeds,
replay (:class:`learned.sac.TensorBuffer`), soft updates, CSV columns, curve and run.json.

Acting is batched as in the three-layer trainer: ``envs_per_step`` (E) episodes run side by
side (fewer where a step would cross a checkpoint or evaluation boundary, so a resumed run
takes the same steps as one never interrupted: :func:`learned.train.steps`) and every
decision step is one actor forward pass for all of them (static: one decision
per episode; dynamic: the episodes' simulators advance in lockstep, one round each per
step). Each training step then takes ``updates_per_episode × E`` gradient steps of
``batch_size`` each, so every episode is replayed as ``updates_per_episode × batch_size``
samples, as in the one-episode loop (the three-layer trainer's rule, ``envs_per_step``).

Outputs in ``out``: ``metrics.csv``, ``eval.csv``, ``curve.png``, ``checkpoint.pt`` (the
``sac-flat`` solver and policy load it), ``resume.pt``, ``run.json``.
"""

from __future__ import annotations

import io
import json
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mrta_opt.evaluator import evaluate_indices
from mrta_opt.io import write_atomic
from learned import runfolder
from learned.baselines import flat_sac as fs
from learned.episodes import episode_scale, eval_instances, sample_instance
from learned.sac import TensorBuffer, soft_update
from learned.progress import Progress
from learned.sequencing import training_sequencer
from learned.train import plot, read_csv, steps, write_csv

METRICS = ("episode", "charts/episode_return", "charts/global_reward", "charts/dis_cost", "charts/tasks_done",
           "charts/robots_used", "charts/rounds", "charts/entropy", "losses/global_critic", "losses/global_actor",
           "charts/wall_s")
EVAL_METRICS = ("episode", "eval/objective_greedy", "eval/dis_cost_greedy", "eval/tasks_done_greedy")


def make_buffer(cfg: fs.FlatConfig) -> TensorBuffer:
    n, a = cfg.n_max, cfg.m_max + 1
    spec = {"state": ((cfg.state_dim,), torch.float32), "valid": ((n, a), torch.bool),
            "action": ((n,), torch.long), "reward": ((), torch.float32), "done": ((), torch.float32)}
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
    actions = fs.act(nets["actor"], states, valid, greedy=False, generator=gen)
    rows, rewards = [], []
    for inst, d, a in zip(insts, decs, actions):
        routes = fs.sequence(sequencer, d, fs.repair(d, a.tolist()))
        ev = evaluate_indices(inst, routes)
        r = fs.reward_of(cfg, d, routes)
        rewards.append(r)
        rows.append({"charts/episode_return": ev.objective, "charts/global_reward": r * d.value_scale,
                     "charts/dis_cost": ev.distance_cost, "charts/tasks_done": ev.tasks_served,
                     "charts/robots_used": ev.robots_used, "charts/rounds": 1})
    item = {"state": states, "valid": valid, "action": actions, "reward": torch.tensor(rewards),
            "done": torch.ones(count)}
    if cfg.critic_mode == "td":
        item.update({"next_state": torch.zeros_like(states), "next_valid": torch.zeros_like(valid)})
    buf.add_batch(item, {})
    return rows


def dynamic_batch(nets, cfg, rng, gen, buf, sequencer, count: int) -> list[dict[str, float]]:
    """``count`` simulator episodes in lockstep: each step, one forward pass for every live
    episode's round; a round's transition is stored once its next round (or the end) is known."""
    from mrta_opt.dynamic.simulator import Simulator

    sims = [Simulator(sample_instance(cfg, rng), seed=int(rng.integers(0, 2**31))) for _ in range(count)]
    snaps = [s.reset() for s in sims]
    scales = [episode_scale(s, cfg) if s is not None else None for s in snaps]
    pending: list[dict | None] = [None] * count
    totals = [0.0] * count
    done: list[dict[str, torch.Tensor]] = []
    while any(s is not None for s in snaps):
        live = [e for e in range(count) if snaps[e] is not None]
        decs = [fs.round_decision(snaps[e], scales[e]) for e in live]
        states, valid = _stack(cfg, decs)
        for x, e in enumerate(live):
            if pending[e] is not None:
                done.append({**pending[e], "next_state": states[x], "next_valid": valid[x], "done": torch.tensor(0.0)})
        actions = fs.act(nets["actor"], states, valid, greedy=False, generator=gen)
        for x, e in enumerate(live):
            d, snap = decs[x], snaps[e]
            routes = fs.sequence(sequencer, d, fs.repair(d, actions[x].tolist()))
            r = fs.reward_of(cfg, d, routes)
            totals[e] += r * d.value_scale
            pending[e] = {"state": states[x], "valid": valid[x], "action": actions[x], "reward": torch.tensor(r)}
            alloc = {snap.robots[i].id: [snap.tasks[j].id for j in route] for i, route in enumerate(routes) if route}
            snaps[e] = sims[e].step(alloc)
    for p in pending:
        if p is not None:
            done.append({**p, "next_state": torch.zeros_like(p["state"]), "next_valid": torch.zeros_like(p["valid"]),
                         "done": torch.tensor(1.0)})
    if done:
        buf.add_batch({key: torch.stack([t[key] for t in done]) for key in buf.spec}, {})
    rows = []
    for sim, total in zip(sims, totals):
        m = sim.metrics()
        rows.append({"charts/episode_return": m["return"], "charts/global_reward": total,
                     "charts/dis_cost": m["distance_cost"], "charts/tasks_done": m["tasks_completed"],
                     "charts/robots_used": m["robots_deployed"], "charts/rounds": m["rounds"]})
    return rows


def update(nets, opts, buf, cfg, rng) -> dict[str, float]:
    """One critic and one actor step on a sampled batch (none before the buffer holds one)."""
    if len(buf) < cfg.batch_size:
        return {}
    batch = buf.sample(cfg.batch_size, rng)
    loss = fs.critic_loss(nets, batch, cfg)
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
    return {"losses/global_critic": loss.item(), "losses/global_actor": a_loss.item(), "charts/entropy": h.item()}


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
    return {key: statistics.fmean(v[x] for v in vals)
            for x, key in enumerate(("eval/objective_greedy", "eval/dis_cost_greedy", "eval/tasks_done_greedy"))}


def held_out_instances(cfg: fs.FlatConfig) -> list:
    """The three-layer trainer's held-out instances (:func:`learned.episodes.eval_instances`:
    the family's default sizes, seeds 0..eval_instances-1) where they fit the flat state;
    otherwise the same seeds at sizes cut to ``n_max`` / ``m_max``."""
    insts = eval_instances(cfg)
    if all(fs.too_large(cfg, i.n, i.m) is None for i in insts):
        return insts
    from mrta_opt.generate import generate

    return [generate(cfg.family, n=min(i.n, cfg.n_max), m=min(i.m, cfg.m_max), k=cfg.k, seed=s)
            for s, i in enumerate(insts)]


RESUME_KEYS = ("config", "episode", "wall_s", "networks", "optimizers", "buffer", "rng", "torch_rng")


def _resume(path: Path, cfg, nets, opts, buf, rng, gen) -> tuple[int, float]:
    from learned.checkpoint import CheckpointError, _why, load_file

    state = load_file(path)
    if not isinstance(state, dict) or any(k not in state for k in RESUME_KEYS):
        raise CheckpointError(str(path), f"not a sac-flat resume state (keys {', '.join(RESUME_KEYS)})")
    try:
        saved = fs.FlatConfig.from_dict(json.loads(state["config"]), source=f"{path}:config")
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}:config", str(exc)[:300]) from None
    if saved.replace(episodes=cfg.episodes) != cfg:
        raise CheckpointError(str(path), "was written with a different config (only `episodes` may change on resume)")
    try:
        for name, sd in state["networks"].items():
            nets[name].load_state_dict(sd)
        for name, sd in state["optimizers"].items():
            opts[name].load_state_dict(sd)
        buf.load_state_dict(state["buffer"])
        rng.bit_generator.state = json.loads(state["rng"])
        gen.set_state(state["torch_rng"])
        episode, wall = int(state["episode"]), float(state["wall_s"])
    except Exception as exc:  # any state of the wrong form: one line, not a traceback
        raise CheckpointError(str(path), f"cannot resume from it ({_why(exc)})") from None
    return episode, wall


def _crossed(before: int, now: int, every: int, last: int) -> bool:
    """Whether a batch that took the episode count from ``before`` to ``now`` passed a multiple
    of ``every`` (or ended the run)."""
    return now // every > before // every or now == last


def train(cfg: fs.FlatConfig, out: str | Path, *, resume: bool = False, progress: bool = True,
          command: str = "", require_resume: bool = False, stop: runfolder.StopRequest | None = None
          ) -> dict[str, Any]:
    """Train ``cfg`` into ``out`` (``resume``, ``require_resume``, ``stop``: as
    :func:`learned.train.train`)."""
    out = Path(out)
    if not resume:
        runfolder.check_fresh(out)
    elif require_resume:
        runfolder.check_resumable(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    nets = fs.build_networks(cfg, seed=cfg.seed)
    opts = {"actor": torch.optim.Adam(nets["actor"].parameters(), lr=cfg.actor_lr),
            "critic": torch.optim.Adam([{"params": nets["critic"].parameters(), "lr": cfg.critic_lr},
                                        {"params": nets["mixer"].parameters(), "lr": cfg.mixer_lr}])}
    buf = make_buffer(cfg)
    start, wall = 0, 0.0
    if resume and (out / "resume.pt").is_file():
        start, wall = _resume(out / "resume.pt", cfg, nets, opts, buf, rng, gen)
    rows = read_csv(out / "metrics.csv", start) if start else []
    evals = read_csv(out / "eval.csv", start + 1) if start else []
    held_out = held_out_instances(cfg) if cfg.eval_every else []
    sequencer = training_sequencer(cfg.sequencer)
    batch_fn = dynamic_batch if cfg.env == "dynamic" else static_batch

    def save_all(episode: int) -> None:
        fs.save(out / "checkpoint.pt", cfg, nets, episode)
        b = io.BytesIO()
        torch.save({"config": json.dumps(cfg.to_dict()), "episode": episode, "wall_s": wall,
                    "networks": {k: v.state_dict() for k, v in nets.items()},
                    "optimizers": {k: v.state_dict() for k, v in opts.items()}, "buffer": buf.state_dict(),
                    "rng": json.dumps(rng.bit_generator.state), "torch_rng": gen.get_state()}, b)
        write_atomic(out / "resume.pt", b.getvalue())
        write_csv(out / "metrics.csv", METRICS, rows)
        write_csv(out / "eval.csv", EVAL_METRICS, evals)
        plot(out / "curve.png", rows, evals, f"sac-flat {cfg.env} ({cfg.family}), seed {cfg.seed}")
        meta = {"command": command, "method": "sac-flat", "episodes_done": episode, "wall_s": round(wall, 1),
                "config": cfg.to_dict()}
        write_atomic(out / "run.json", json.dumps(meta, indent=1) + "\n")

    t0, wall_start = time.perf_counter() - wall, wall
    bar = Progress(cfg.episodes, start, unit="episode", label="mrta train sac-flat", enabled=progress)
    episode, interrupted = start, None
    while episode < cfg.episodes:
        count = next(steps(episode, cfg))[1]  # never across a checkpoint or eval boundary: resume == one run
        batch_rows = batch_fn(nets, cfg, rng, gen, buf, sequencer, count)
        losses: dict[str, list[float]] = {}
        for _ in range(cfg.updates_per_episode * count):  # the replay of `count` one-episode steps
            for key, v in update(nets, opts, buf, cfg, rng).items():
                losses.setdefault(key, []).append(v)
        mean = {k: statistics.fmean(v) for k, v in losses.items()}
        wall = time.perf_counter() - t0
        for x, r in enumerate(batch_rows):
            rows.append({"episode": episode + x, **r, **mean, "charts/wall_s": round(wall, 2)})
        before, episode = episode, episode + count
        if cfg.eval_every and _crossed(before, episode, cfg.eval_every, cfg.episodes):
            evals.append({"episode": episode, **run_eval(nets, cfg, held_out, sequencer)})
        bar.update(count, **{"return": statistics.fmean(r["charts/episode_return"] for r in batch_rows),
                             "eval": evals[-1]["eval/objective_greedy"] if evals else None})
        saved = _crossed(before, episode, cfg.checkpoint_every, cfg.episodes)
        if saved:
            save_all(episode)
        if stop and episode < cfg.episodes:  # a signal: keep the work (resume state at this episode) and stop
            if not saved:
                save_all(episode)
            interrupted = stop.name
            break
    bar.close()
    if start >= cfg.episodes and not (out / "checkpoint.pt").is_file():
        save_all(start)
    return {"episodes": cfg.episodes, "started_at": start, "wall_s": wall, "run_s": wall - wall_start,
            "done": episode, "last_eval": evals[-1] if evals else None, "interrupted": interrupted}


def cli_train(*, config: str, out: str, resume: bool, steps: int | None, seed: int | None, progress: bool,
              command: str, overrides: dict[str, Any] | None = None, guard: bool = False) -> str | tuple[str, int]:
    """``mrta train`` for ``method = "sac-flat"`` configs; returns the summary line, or ``(line,
    exit status)`` when a signal stopped the run (``overrides``, ``guard``: as
    :func:`learned.train.cli_train`)."""
    from learned.config import read_toml

    data = read_toml(config)
    cfg = fs.FlatConfig.from_dict(data, source=Path(config).name)
    if overrides:
        cfg = fs.FlatConfig.from_dict({**cfg.to_dict(), **overrides}, source="--set")
    flags = {k: v for k, v in (("episodes", steps), ("seed", seed)) if v is not None}
    if flags:
        cfg = fs.FlatConfig.from_dict({**cfg.to_dict(), **flags}, source="--episodes/--seed")
    with runfolder.StopRequest(enabled=guard) as stop:
        res = train(cfg, out, resume=resume, progress=progress, command=command, require_resume=guard, stop=stop)
    if res["interrupted"]:
        return runfolder.interrupted_line(stop, "episode", res["done"], Path(out)), stop.exit_status
    ev = res["last_eval"]
    tail = f", held-out greedy objective {float(ev['eval/objective_greedy']):.2f}" if ev else ""  # (eval.csv: str)
    end = max(res["episodes"], res["started_at"])  # a resumed run already past --episodes trains none
    done = end - res["started_at"]
    rate = f", {done / res['run_s']:.2f} episodes/s" if done and res["run_s"] > 0 else ""
    return (f"trained sac-flat {done} episodes ({res['started_at']} -> {end}) in {res['wall_s']:.0f}s"
            f"{rate}{tail} -> {out}/checkpoint.pt")
